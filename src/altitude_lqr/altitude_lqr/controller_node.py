"""Controller node ``controller``: altitude LQR Eq. (13) with N1 = k1 (Eq. 14), PD Eqs. (15)-(16).

Subscribes the state (nav_msgs/Odometry) and the reference (nav_msgs/Path, latched); for each
state publishes the rotor thrusts (sensor_msgs/JointState efforts of ``rotor_left``,
``rotor_right``, mapping in :mod:`quad_sim.interface`) stamped with the state's stamp.
Before any reference arrives the reference is the current altitude (hold). The latched
``controller_status`` tells a driver which poles, gains and reference are in use.
"""
import math

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry, Path
from quad_sim.node_main import spin_1khz_node
from rcl_interfaces.msg import (
    FloatingPointRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node
from sensor_msgs.msg import JointState

from altitude_lqr import control_laws, gains
from altitude_lqr.reference import ReferenceSamples
from quad_sim import interface, plant

STATUS_NAME = 'controller_status'
_PD_DEFAULTS = control_laws.PDGains()
_PD_DOC = {'kp_x': 'position stiffness of Eq. (15) [1/s^2]',
           'kd_x': 'position damping of Eq. (15) [1/s]',
           'kp_q': 'attitude stiffness of Eq. (16) [1/s^2]',
           'kd_q': 'attitude damping of Eq. (16) [1/s]'}


def _range(low: float, high: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=low, to_value=high, step=0.0)]


class ControllerNode(Node):
    """Altitude LQR and attitude/position PD controller, one command per state."""

    def __init__(self) -> None:
        super().__init__('controller')
        self.declare_parameter('poles', [-20.0, -200.0], ParameterDescriptor(
            type=ParameterType.PARAMETER_DOUBLE_ARRAY,
            description='closed-loop eigenvalue pair [p1, p2] of the altitude loop, Eqs. '
                        '(12)-(13): real, finite, negative; k1 = M*p1*p2, k2 = -M*(p1 + p2)'))
        self.declare_parameter('mass', plant.MASS, ParameterDescriptor(
            description='vehicle mass M [kg]', floating_point_range=_range(1e-3, 1e3)))
        self.declare_parameter('arm', plant.ARM, ParameterDescriptor(
            description='rotor arm d [m] of Eq. (9)', floating_point_range=_range(1e-4, 10.0)))
        self.declare_parameter('gravity', plant.GRAVITY, ParameterDescriptor(
            description='gravity g [m/s^2]', floating_point_range=_range(1e-3, 100.0)))
        for name, doc in _PD_DOC.items():
            self.declare_parameter(name, float(getattr(_PD_DEFAULTS, name)), ParameterDescriptor(
                description=doc, floating_point_range=_range(0.0, 1e6)))
        self._gains, self._pd, self._params = self._read_law({})
        self._reference: ReferenceSamples | None = None
        self._digest = 'none'
        self._issued_ns = -1
        self._thrust = interface.thrust_to_joint_state(0.0, 0.0, 0)

        self._thrust_pub = self.create_publisher(JointState, interface.THRUST_TOPIC,
                                                 interface.STREAM_QOS)
        self._status_pub = self.create_publisher(DiagnosticStatus,
                                                 interface.CONTROLLER_STATUS_TOPIC,
                                                 interface.LATCHED_QOS)
        self.create_subscription(Odometry, interface.STATE_TOPIC, self._on_state,
                                 interface.STREAM_QOS)
        self.create_subscription(Path, interface.REFERENCE_TOPIC, self._on_reference,
                                 interface.LATCHED_QOS)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._publish_status()

    # -- parameters ---------------------------------------------------------------------------
    def _read_law(self, override: dict):
        def value(name):
            return override[name] if name in override else self.get_parameter(name).value
        poles = list(value('poles'))
        if len(poles) != 2:
            raise ValueError(f'poles must be a pair [p1, p2], got {len(poles)} values')
        params = plant.PlantParams(mass=value('mass'), arm=value('arm'), gravity=value('gravity'))
        law_gains = gains.gains_from_poles(poles[0], poles[1], params.mass)
        pd = control_laws.PDGains(**{name: float(value(name)) for name in _PD_DOC})
        return law_gains, pd, params

    def _validate_parameters(self, parameters) -> SetParametersResult:
        try:
            self._read_law({p.name: p.value for p in parameters})
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters) -> None:
        # after rclpy accepted the set (ranges included): recompute the gains, announce them
        self._gains, self._pd, self._params = self._read_law({})
        self._publish_status()

    def _publish_status(self) -> None:
        g = self._gains
        self._status_pub.publish(interface.status_message(STATUS_NAME, {
            'p1': g.p1, 'p2': g.p2, 'k1': g.k1, 'k2': g.k2, 'lambda': g.equivalent_eigenvalue,
            'reference_digest': self._digest,
            'reference_poses': 0 if self._reference is None else len(self._reference)}))

    # -- callbacks ----------------------------------------------------------------------------
    def _on_reference(self, msg: Path) -> None:
        issued = interface.path_issued_ns(msg)
        if self._reference is not None and issued <= self._issued_ns:
            digest = interface.path_digest(msg)
            if digest != self._digest:
                self.get_logger().warning(
                    f'reference {digest} issued before the one tracked ({self._digest}) '
                    'arrived late: ignored')
            return
        try:
            t_ns, z = interface.path_to_reference(msg)
            self._reference = ReferenceSamples(t_ns, z)
            self._digest = interface.path_digest(msg)
            self._issued_ns = issued
        except ValueError as exc:
            self.get_logger().error(f'reference rejected, keeping the previous one: {exc}')
            return
        self.get_logger().info(f'tracking reference {self._digest} ({len(t_ns)} poses)')
        self._publish_status()

    def _on_state(self, msg: Odometry) -> None:
        state = interface.odometry_to_state(msg)
        stamp = msg.header.stamp
        stamp_ns = interface.ns_from_time(stamp)
        if not math.isfinite(state.sum()):  # NaN and inf both propagate into the sum
            self.get_logger().error(f'state with NaN or infinite values at stamp '
                                    f'{stamp.sec}.{stamp.nanosec:09d} rejected: no command sent')
            return
        ref = (float(state[plant.Y]) if self._reference is None
               else self._reference.sample(stamp_ns))
        u1, u2 = control_laws.rotor_thrusts(state, ref, self._gains, self._pd, self._params)
        self._thrust_pub.publish(interface.thrust_to_joint_state(u1, u2, stamp_ns, self._thrust))


def main(args=None) -> None:
    """Run the controller node until Ctrl-C or SIGTERM."""
    spin_1khz_node(ControllerNode, args)


if __name__ == '__main__':
    main()
