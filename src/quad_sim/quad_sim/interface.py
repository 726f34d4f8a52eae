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
plan issue time    Path header.stamp (wall clock): orders plans
knots y, v, a      JointTrajectory (joint ``altitude``) points at time_from_start
                   t_k; header.stamp = the Path's issue time (the same plan)
=================  ==========================================================

Times in messages are simulation time (the simulator's /clock), starting at 0 each flight.
This module imports message types and rclpy's QoS only; it holds no node.
"""
import hashlib
import math
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from quad_sim.flight import step_ns  # noqa: F401  (re-exported: the one rule for stamps)

WORLD_FRAME = 'map'
BODY_FRAME = 'base_link'
ROTOR_JOINTS = ('rotor_left', 'rotor_right')
ALTITUDE_JOINT = 'altitude'

STATE_TOPIC = '/quad/state'
THRUST_TOPIC = '/quad/thrust'
CLOCK_TOPIC = '/clock'
REFERENCE_TOPIC = '/planner/reference'
REFERENCE_KNOTS_TOPIC = '/planner/reference_knots'
DESIGN_METRICS_TOPIC = '/planner/design_metrics'
FLIGHT_EVENTS_TOPIC = '/sim/flight_events'
CONTROLLER_STATUS_TOPIC = '/controller/status'
START_FLIGHT_SERVICE = '/sim/start_flight'
STOP_FLIGHT_SERVICE = '/sim/stop_flight'

FLIGHT_START = 'flight_start'
FLIGHT_END = 'flight_end'

#: 1 kHz state and command: reliable, nothing kept for late joiners. The queue holds a whole
#: 1 s flight, so a recorder that lags behind the lockstep pace loses nothing.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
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
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)


def time_from_ns(ns: int) -> Time:
    """Return a builtin_interfaces/Time for integer nanoseconds."""
    ns = int(ns)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def ns_from_time(stamp: Time) -> int:
    """Return integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def state_to_odometry(state: np.ndarray, stamp_ns: int, msg: Odometry | None = None) -> Odometry:
    """Map the paper's state ``[x, y, q, xdot, ydot, qdot]`` to nav_msgs/Odometry.

    Pass ``msg`` to fill an existing message in place (the simulator reuses one per step).
    """
    x, y, q, xd, yd, qd = state.tolist() if isinstance(state, np.ndarray) else state
    if msg is None:
        msg = Odometry()
        msg.header.frame_id = WORLD_FRAME
        msg.child_frame_id = BODY_FRAME
    ns = int(stamp_ns)
    stamp = msg.header.stamp
    stamp.sec, stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
    pose = msg.pose.pose
    pose.position.x = float(x)
    pose.position.z = float(y)
    pitch = -float(q)
    pose.orientation.y = math.sin(0.5 * pitch)
    pose.orientation.w = math.cos(0.5 * pitch)
    c, s = math.cos(pitch), math.sin(pitch)
    twist = msg.twist.twist
    # world velocity (xd, 0, yd) in the body frame: R_y(pitch)^T v
    twist.linear.x = c * xd - s * yd
    twist.linear.z = s * xd + c * yd
    twist.angular.y = -float(qd)
    return msg


def odometry_to_state(msg: Odometry) -> np.ndarray:
    """Inverse of :func:`state_to_odometry`."""
    pose = msg.pose.pose
    o = pose.orientation
    position = pose.position
    twist = msg.twist.twist
    linear = twist.linear
    pitch = 2.0 * math.atan2(o.y, o.w)
    c, s = math.cos(pitch), math.sin(pitch)
    bx, bz = linear.x, linear.z
    return np.array([position.x, position.z, -pitch,
                     c * bx + s * bz, -s * bx + c * bz, -twist.angular.y])


def thrust_to_joint_state(u1: float, u2: float, stamp_ns: int,
                          msg: JointState | None = None) -> JointState:
    """Rotor thrusts (u1 left, u2 right) [N] as sensor_msgs/JointState efforts.

    Pass ``msg`` (made by this function) to refill it in place (the controller reuses one).
    """
    if msg is None:
        msg = JointState()
        msg.header.frame_id = BODY_FRAME
        msg.name = list(ROTOR_JOINTS)
    ns = int(stamp_ns)
    stamp = msg.header.stamp
    stamp.sec, stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
    msg.effort = [float(u1), float(u2)]
    return msg


def joint_state_to_thrust(msg: JointState) -> tuple[float, float]:
    """Return (u1, u2) from a thrust JointState; ValueError if it is malformed."""
    if list(msg.name) != list(ROTOR_JOINTS) or len(msg.effort) != 2:
        raise ValueError(f'thrust message must name {ROTOR_JOINTS} with two efforts, '
                         f'got names {list(msg.name)} and {len(msg.effort)} efforts')
    return float(msg.effort[0]), float(msg.effort[1])


def reference_to_path(t: np.ndarray, z: np.ndarray, issued_ns: int | None = None) -> Path:
    """The reference altitude samples z(t) as nav_msgs/Path.

    Pose stamps are the sample times on the simulation clock. The Path's own header stamp is
    the plan's issue time (wall clock, ns; default now): it orders plans, so a receiver can
    refuse an older plan that DDS delivers again after a newer one (seen with transient_local
    under load).
    """
    msg = Path()
    msg.header.frame_id = WORLD_FRAME
    msg.header.stamp = time_from_ns(time.time_ns() if issued_ns is None else issued_ns)
    poses = []
    for ti, zi in zip(np.asarray(t, dtype=float), np.asarray(z, dtype=float), strict=True):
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


#: How far in the future a Path's issue stamp may be (clock skew between hosts) [ns].
FUTURE_ISSUE_TOLERANCE_NS = 5_000_000_000


def check_reference_contract(msg: Path, frame_id: str = WORLD_FRAME,
                             now_ns: int | None = None,
                             future_tolerance_ns: int = FUTURE_ISSUE_TOLERANCE_NS) -> None:
    """Refuse (ValueError naming why) a Path that breaks the planner's contract.

    The contract: frame ``frame_id`` for the Path and its poses, pose stamps on the
    simulation clock starting at 0, an issue stamp (header) not in the future beyond the
    tolerance (a plan "issued in 2036" would make every later plan look late).
    """
    if msg.header.frame_id != frame_id:
        raise ValueError(f'reference frame {msg.header.frame_id!r} is not {frame_id!r}')
    if any(p.header.frame_id not in ('', frame_id) for p in msg.poses):
        raise ValueError(f'reference poses not all in frame {frame_id!r}')
    if msg.poses and ns_from_time(msg.poses[0].header.stamp) != 0:
        first = ns_from_time(msg.poses[0].header.stamp) * 1e-9
        raise ValueError(f'reference pose stamps must be on the simulation clock from 0; the '
                         f'first is at {first:.9g} s')
    now = time.time_ns() if now_ns is None else int(now_ns)
    ahead = path_issued_ns(msg) - now
    if ahead > future_tolerance_ns:
        raise ValueError(f'reference issued {ahead * 1e-9:.6g} s in the future')


def path_issued_ns(msg: Path) -> int:
    """Issue time of a reference Path (its header stamp), see :func:`reference_to_path`."""
    return ns_from_time(msg.header.stamp)


def path_digest(msg: Path) -> str:
    """Short digest of a reference Path (stamps and altitudes), to confirm who tracks what."""
    t_ns, z = path_to_reference(msg)
    return hashlib.sha1(t_ns.tobytes() + z.tobytes()).hexdigest()[:16]


def knots_to_trajectory(t: np.ndarray, y: np.ndarray, v: np.ndarray, a: np.ndarray,
                        issued_ns: int) -> JointTrajectory:
    """The collocation knots (Eq. 27) as trajectory_msgs/JointTrajectory of joint ``altitude``.

    ``issued_ns`` is the issue stamp of the Path of the same plan (its header stamp).
    """
    msg = JointTrajectory()
    msg.header.frame_id = WORLD_FRAME
    msg.header.stamp = time_from_ns(issued_ns)
    msg.joint_names = [ALTITUDE_JOINT]
    points = []
    for tk, yk, vk, ak in zip(*(np.asarray(c, dtype=float).tolist() for c in (t, y, v, a)),
                              strict=True):
        point = JointTrajectoryPoint(positions=[yk], velocities=[vk], accelerations=[ak])
        ns = int(round(tk * 1e9))
        point.time_from_start.sec, point.time_from_start.nanosec = divmod(ns, 1_000_000_000)
        points.append(point)
    msg.points = points
    return msg


def trajectory_to_knots(msg: JointTrajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                        np.ndarray]:
    """Return (knot times [s], y, v, a) of a knot trajectory; ValueError if unusable."""
    if list(msg.joint_names) != [ALTITUDE_JOINT]:
        raise ValueError(f'knot trajectory must name the joint {ALTITUDE_JOINT!r}, got '
                         f'{list(msg.joint_names)}')
    if len(msg.points) < 3:
        raise ValueError(f'knot trajectory needs at least 3 knots, got {len(msg.points)}')
    rows = []
    for p in msg.points:
        if len(p.positions) != 1 or len(p.velocities) != 1 or len(p.accelerations) != 1:
            raise ValueError('every knot needs one position, velocity and acceleration')
        rows.append((ns_from_time(p.time_from_start) * 1e-9, p.positions[0], p.velocities[0],
                     p.accelerations[0]))
    t, y, v, a = (np.array(c, dtype=float) for c in zip(*rows, strict=True))
    if not np.all(np.isfinite(np.stack([y, v, a]))):
        raise ValueError('knot trajectory contains NaN or infinite values')
    step = np.diff(t)
    if t[0] != 0.0 or np.any(step <= 0.0) or np.ptp(step) > 2.5e-9:  # stamps rounded to ns
        raise ValueError('knot times must start at 0 and be equally spaced')
    return t, y, v, a


#: Status values that are text whatever they look like (digests, ids, names, outcomes).
TEXT_KEYS = frozenset({'reference_digest', 'status', 'design', 'estimator', 'solver_path',
                       'law', 'controller_id', 'controller', 'mode', 'reference_rates',
                       'reference_pending', 'reference_rejection', 'spec'})


def parse_status(values: dict[str, str] | DiagnosticStatus) -> dict:
    """The one parser of the graph's status values: numbers parsed, text keys kept as text.

    Values are written by :func:`status_message` (floats with repr: lossless). Integers come
    back as int, other numbers as float; keys in :data:`TEXT_KEYS` stay text, so a digest or
    id that happens to look like a number is never converted.
    """
    if isinstance(values, DiagnosticStatus):
        values = key_values(values)
    out: dict = {}
    for key, text in values.items():
        out[key] = text if key in TEXT_KEYS else _number(text)
    return out


def _number(text: str):
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    return text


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
