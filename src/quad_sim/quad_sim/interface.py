"""The graph's interface, written down once: topic names, QoS, frames and message mapping.

Axes follow REP-103 (x forward, y left, z up). The paper's vertical plane (x, y) is the ROS
x-z plane, so the paper's altitude y is ROS z. The paper's attitude q rotates the body from the
earth frame with Eq. (7) ``xddot = -sin(q)*T/M``; the body z axis is then
``(-sin q, 0, cos q)`` in ROS axes, a rotation about ROS +y by the pitch ``theta = -q``.

=================  ==========================================================
paper              ROS message field
=================  ==========================================================
x, y, q            Odometry pose.position.x, pose.position.z, pitch = -q
xdot, ydot         Odometry twist.linear (body frame ``base_link``, REP-105)
qdot               Odometry twist.angular.y = -qdot
u1, u2             JointState effort [N] of joints ``rotor_left``, ``rotor_right``
reference(t)       Path poses: pose.position.z at header.stamp = sample time
=================  ==========================================================

Times in messages are simulation time (the simulator's /clock), starting at 0 each flight.
This module imports message types and rclpy's QoS only; it holds no node.
"""
import hashlib
import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from quad_sim import plant

WORLD_FRAME = 'map'
BODY_FRAME = 'base_link'
ROTOR_JOINTS = ('rotor_left', 'rotor_right')

STATE_TOPIC = '/quad/state'
THRUST_TOPIC = '/quad/thrust'
CLOCK_TOPIC = '/clock'
REFERENCE_TOPIC = '/planner/reference'
DESIGN_METRICS_TOPIC = '/planner/design_metrics'
FLIGHT_EVENTS_TOPIC = '/sim/flight_events'
CONTROLLER_STATUS_TOPIC = '/controller/status'
START_FLIGHT_SERVICE = '/sim/start_flight'
STOP_FLIGHT_SERVICE = '/sim/stop_flight'

FLIGHT_START = 'flight_start'
FLIGHT_END = 'flight_end'

#: 1 kHz state and command: reliable, a small queue, nothing kept for late joiners.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: Latched data (reference, design metrics, controller status): the last one for late joiners.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Flight start/end markers: reliable, none dropped.
EVENTS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)


def time_from_ns(ns: int) -> Time:
    """Return a builtin_interfaces/Time for integer nanoseconds."""
    ns = int(ns)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def ns_from_time(stamp: Time) -> int:
    """Return integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def step_ns(k: int, dt: float = plant.DT) -> int:
    """Simulation time of step k in integer nanoseconds (k*dt, rounded to the ns)."""
    return int(round(k * dt * 1e9))


def state_to_odometry(state: np.ndarray, stamp_ns: int) -> Odometry:
    """Map the paper's state ``[x, y, q, xdot, ydot, qdot]`` to nav_msgs/Odometry."""
    x, y, q, xd, yd, qd = (float(v) for v in state)
    msg = Odometry()
    msg.header.stamp = time_from_ns(stamp_ns)
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = BODY_FRAME
    msg.pose.pose.position.x = x
    msg.pose.pose.position.z = y
    pitch = -q
    msg.pose.pose.orientation.y = math.sin(0.5 * pitch)
    msg.pose.pose.orientation.w = math.cos(0.5 * pitch)
    c, s = math.cos(pitch), math.sin(pitch)
    # world velocity (xd, 0, yd) in the body frame: R_y(pitch)^T v
    msg.twist.twist.linear.x = c * xd - s * yd
    msg.twist.twist.linear.z = s * xd + c * yd
    msg.twist.twist.angular.y = -qd
    return msg


def odometry_to_state(msg: Odometry) -> np.ndarray:
    """Inverse of :func:`state_to_odometry`."""
    o = msg.pose.pose.orientation
    pitch = 2.0 * math.atan2(o.y, o.w)
    c, s = math.cos(pitch), math.sin(pitch)
    bx, bz = msg.twist.twist.linear.x, msg.twist.twist.linear.z
    return np.array([msg.pose.pose.position.x, msg.pose.pose.position.z, -pitch,
                     c * bx + s * bz, -s * bx + c * bz, -msg.twist.twist.angular.y])


def thrust_to_joint_state(u1: float, u2: float, stamp_ns: int) -> JointState:
    """Rotor thrusts (u1 left, u2 right) [N] as sensor_msgs/JointState efforts."""
    msg = JointState()
    msg.header.stamp = time_from_ns(stamp_ns)
    msg.header.frame_id = BODY_FRAME
    msg.name = list(ROTOR_JOINTS)
    msg.effort = [float(u1), float(u2)]
    return msg


def joint_state_to_thrust(msg: JointState) -> tuple[float, float]:
    """Return (u1, u2) from a thrust JointState; ValueError if it is malformed."""
    if list(msg.name) != list(ROTOR_JOINTS) or len(msg.effort) != 2:
        raise ValueError(f'thrust message must name {ROTOR_JOINTS} with two efforts, '
                         f'got names {list(msg.name)} and {len(msg.effort)} efforts')
    return float(msg.effort[0]), float(msg.effort[1])


def reference_to_path(t: np.ndarray, z: np.ndarray) -> Path:
    """The reference altitude samples z(t) as nav_msgs/Path (stamps: sample times)."""
    msg = Path()
    msg.header.frame_id = WORLD_FRAME
    msg.header.stamp = time_from_ns(0)
    poses = []
    for ti, zi in zip(np.asarray(t, dtype=float), np.asarray(z, dtype=float)):
        pose = PoseStamped()
        pose.header.frame_id = WORLD_FRAME
        pose.header.stamp = time_from_ns(int(round(ti * 1e9)))
        pose.pose.position.z = float(zi)
        pose.pose.orientation.w = 1.0
        poses.append(pose)
    msg.poses = poses
    return msg


def path_to_reference(msg: Path) -> tuple[np.ndarray, np.ndarray]:
    """Return (times in integer ns, altitudes) of a reference Path; ValueError if unusable."""
    if len(msg.poses) < 2:
        raise ValueError(f'reference path needs at least two poses, got {len(msg.poses)}')
    t_ns = np.array([ns_from_time(p.header.stamp) for p in msg.poses], dtype=np.int64)
    z = np.array([p.pose.position.z for p in msg.poses], dtype=float)
    if np.any(np.diff(t_ns) <= 0):
        raise ValueError('reference path stamps are not strictly increasing')
    if not np.all(np.isfinite(z)):
        raise ValueError('reference path contains NaN or infinite altitudes')
    return t_ns, z


def path_digest(msg: Path) -> str:
    """Short digest of a reference Path (stamps and altitudes), to confirm who tracks what."""
    t_ns, z = path_to_reference(msg)
    return hashlib.sha1(t_ns.tobytes() + z.tobytes()).hexdigest()[:16]


def key_values(msg: DiagnosticStatus) -> dict[str, str]:
    """Return the key/value pairs of a DiagnosticStatus as a dict."""
    return {kv.key: kv.value for kv in msg.values}


def status_message(name: str, values: dict, message: str = '',
                   level: bytes = DiagnosticStatus.OK, hardware_id: str = '') -> DiagnosticStatus:
    """Build a DiagnosticStatus with named fields (floats written with repr: lossless)."""
    return DiagnosticStatus(
        level=level, name=name, message=message, hardware_id=hardware_id,
        values=[KeyValue(key=str(k), value=repr(v) if isinstance(v, float) else str(v))
                for k, v in values.items()])
