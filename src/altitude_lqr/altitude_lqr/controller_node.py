"""Controller node ``controller``: an altitude law (default Eq. 13) and the PD Eqs. (15)-(16).

Subscribes the state (nav_msgs/Odometry), the reference (nav_msgs/Path, latched) and, for
laws with feed-forward, the planner's knots (trajectory_msgs/JointTrajectory, latched); for
each state it publishes the rotor thrusts (sensor_msgs/JointState efforts of ``rotor_left``,
``rotor_right``, mapping in :mod:`quad_sim.interface`) stamped with the state's stamp.
Before any reference arrives the reference is the current altitude (hold).

The law is the parameter ``law`` (any name of :func:`altitude_lqr.law_registry.available_laws`)
with its parameters under its prefix (``pid.kp``, ``lqr_poles.p1``, ...). Law, gains and the
controller model are refused while a flight runs (between the sim's flight_start and
flight_end markers): they change between flights only. The law's per-flight memory restarts
when the state stamps restart (each flight's clock starts at 0); a state stamp seen twice (the
sim resends the state t_0 until it hears a command) is answered with the same command. The
latched ``controller_status`` names the law, every parameter, the gains in force, lambda, the
controller id and the reference tracked.
"""
import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry, Path
from quad_sim.node_main import spin_node
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from altitude_lqr import control_laws, law_registry
from altitude_lqr.altitude_law import AltitudeLaw, status_values
from altitude_lqr.reference import ReferenceSamples, reference_with_rates
from quad_sim import interface, plant

STATUS_NAME = 'controller_status'
_PD_DEFAULTS = control_laws.PDGains()
_PD_DOC = {'kp_x': 'position stiffness of Eq. (15) [1/s^2]',
           'kd_x': 'position damping of Eq. (15) [1/s]',
           'kp_q': 'attitude stiffness of Eq. (16) [1/s^2]',
           'kd_q': 'attitude damping of Eq. (16) [1/s]'}
_MODEL = ('mass', 'arm', 'gravity')
#: A flight counts as running until its flight_end, or this long without a state [s].
_STALE_FLIGHT_S = 2.0
#: A state this recent that is not a flight's final state: a flight runs whose flight_start
#: marker has not arrived yet (markers and states travel on different topics) [s].
_RECENT_STATE_S = 0.1


def _range(low: float, high: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=low, to_value=high, step=0.0)]


class ControllerNode(Node):
    """Altitude law and attitude/position PD controller, one command per state."""

    def __init__(self) -> None:
        super().__init__('controller')
        self._law_names = []
        for name in law_registry.available_laws():
            try:
                cls = law_registry.law_class(name)
            except ValueError as exc:      # a broken user package must not stop the node
                self.get_logger().error(f'law {name} not available: {exc}')
                continue
            self._law_names.append(name)
            for p in cls.parameters:
                ranges = (_range(p.low, p.high)
                          if math.isfinite(p.low) and math.isfinite(p.high) else [])
                self.declare_parameter(f'{name}.{p.name}', float(p.default), ParameterDescriptor(
                    type=ParameterType.PARAMETER_DOUBLE, description=p.description,
                    floating_point_range=ranges))
        self.declare_parameter('law', law_registry.DEFAULT_LAW, ParameterDescriptor(
            description='altitude law: ' + ' | '.join(self._law_names) + '; its parameters '
                        'are <law>.<name>. Changes are refused while a flight runs.'))
        self.declare_parameter('rate', 1.0 / plant.DT, ParameterDescriptor(
            description='controller rate [Hz]: the period laws with memory integrate over',
            floating_point_range=_range(1.0, 1e5)))
        self.declare_parameter('mass', plant.MASS, ParameterDescriptor(
            description='model mass M [kg]', floating_point_range=_range(1e-3, 1e3)))
        self.declare_parameter('arm', plant.ARM, ParameterDescriptor(
            description='rotor arm d [m] of Eq. (9)', floating_point_range=_range(1e-4, 10.0)))
        self.declare_parameter('gravity', plant.GRAVITY, ParameterDescriptor(
            description='gravity g [m/s^2]', floating_point_range=_range(1e-3, 100.0)))
        for name, doc in _PD_DOC.items():
            self.declare_parameter(name, float(getattr(_PD_DEFAULTS, name)), ParameterDescriptor(
                description=doc, floating_point_range=_range(0.0, 1e6)))
        self.declare_parameter('max_reference_poses', 100_000, ParameterDescriptor(
            description='largest reference Path accepted [poses]',
            integer_range=[IntegerRange(from_value=2, to_value=10_000_000, step=1)]))
        self.declare_parameter('frame_id', interface.WORLD_FRAME, ParameterDescriptor(
            description='frame a reference Path must be in (the planner\'s frame_id)'))
        self._law, self._pd, self._params, self._dt = self._read_law({})
        self._reference: ReferenceSamples | None = None
        self._path: tuple | None = None        # (issued ns, digest, t_ns, z) of the Path tracked
        self._pending: tuple | None = None     # a Path that arrived during a flight
        self._rejected = 0                     # reference Paths refused, and the last reason
        self._rejection = 'none'
        self._knots: dict[int, tuple] = {}     # issued ns -> (t, y, v, a) of recent plans
        self._digest = 'none'
        self._issued_ns = -1
        self._last_ns = -1
        self._last_command: tuple[float, float] | None = None
        self._flight: str | None = None
        self._final_ns = -1                    # stamp of the final state of the last flight
        self._last_state_wall = 0.0
        self._end_wall = 0.0                   # when the last flight_end arrived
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
        self.create_subscription(JointTrajectory, interface.REFERENCE_KNOTS_TOPIC,
                                 self._on_knots, interface.LATCHED_QOS)
        self.create_subscription(DiagnosticStatus, interface.FLIGHT_EVENTS_TOPIC,
                                 self._on_flight_event, interface.EVENTS_QOS)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.get_logger().info(f'law {self._law.spec} ({self._law.controller_id})')
        self._publish_status()

    # -- parameters ---------------------------------------------------------------------------
    def _read_law(self, override: dict) -> tuple[AltitudeLaw, control_laws.PDGains,
                                                 plant.PlantParams, float]:
        def value(name):
            return override[name] if name in override else self.get_parameter(name).value
        name = str(value('law'))
        if name not in self._law_names:
            raise ValueError(f'unknown law {name!r}; available: {", ".join(self._law_names)}')
        model = plant.PlantParams(**{k: value(k) for k in _MODEL})
        dt = 1.0 / float(value('rate'))
        cls = law_registry.law_class(name)
        law = cls({p.name: value(f'{name}.{p.name}') for p in cls.parameters}, model, dt)
        pd = control_laws.PDGains(**{k: float(value(k)) for k in _PD_DOC})
        return law, pd, model, dt

    def _law_parameter(self, name: str) -> bool:
        return (name in ('law', 'rate') or name in _MODEL or name in _PD_DOC
                or name.split('.', 1)[0] in self._law_names)

    def _validate_parameters(self, parameters) -> SetParametersResult:
        changed = [p.name for p in parameters if self._law_parameter(p.name)]
        if changed and self._flight_running():
            return SetParametersResult(successful=False, reason=(
                f'flight {self._flight or "(starting)"} is running: {", ".join(changed)} '
                f'change between '
                f'flights only (kept {self._law.spec})'))
        try:
            self._read_law({p.name: p.value for p in parameters})
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters) -> None:
        # after rclpy accepted the set (ranges included): rebuild the law, announce it
        if not any(self._law_parameter(p.name) for p in parameters):
            return
        self._law, self._pd, self._params, self._dt = self._read_law({})
        self._last_command = None          # a state seen again gets the new law's command
        self._rebuild_reference()
        self.get_logger().info(f'law {self._law.spec} ({self._law.controller_id})')
        self._publish_status()

    def _flight_running(self) -> bool:
        quiet = time.monotonic() - self._last_state_wall
        if self._flight is not None and quiet < _STALE_FLIGHT_S:
            return True
        return (quiet < _RECENT_STATE_S and self._last_state_wall > self._end_wall
                and self._last_ns != self._final_ns)

    def _publish_status(self) -> None:
        values = status_values(self._law)
        values.update({'reference_digest': self._digest,
                       'reference_poses': 0 if self._reference is None else len(self._reference),
                       'reference_rates': self._rates_state(), 'rate': 1.0 / self._dt,
                       'reference_pending': self._pending[1] if self._pending else 'none',
                       'references_rejected': self._rejected,
                       'reference_rejection': self._rejection})
        self._status_pub.publish(interface.status_message(STATUS_NAME, values))

    def _rates_state(self) -> str:
        if not self._law.uses_reference_rates:
            return 'unused'
        return 'yes' if self._reference is not None and self._reference.has_rates else 'missing'

    # -- callbacks ----------------------------------------------------------------------------
    def _on_flight_event(self, msg: DiagnosticStatus) -> None:
        values = interface.parse_status(msg)
        flight_id = str(values.get('flight_id', '?'))
        if msg.name == interface.FLIGHT_START:
            self._flight = flight_id
            self._last_state_wall = time.monotonic()
            steps, dt = values.get('steps'), values.get('dt')
            if isinstance(steps, int) and isinstance(dt, float):
                self._final_ns = interface.step_ns(steps, dt)
        elif msg.name == interface.FLIGHT_END:
            self._end_wall = time.monotonic()
            if self._flight == flight_id:
                self._flight = None
            if self._pending is not None:
                self._adopt(self._pending)

    def _on_knots(self, msg: JointTrajectory) -> None:
        try:
            knots = interface.trajectory_to_knots(msg)
        except ValueError as exc:
            self.get_logger().error(f'reference knots rejected: {exc}')
            return
        issued = interface.ns_from_time(msg.header.stamp)
        self._knots[issued] = knots
        for old in sorted(self._knots)[:-4]:
            del self._knots[old]
        if self._path is not None and self._path[0] == issued:
            self._rebuild_reference()
            self._publish_status()

    def _on_reference(self, msg: Path) -> None:
        limit = self.get_parameter('max_reference_poses').value
        try:
            if len(msg.poses) > limit:
                raise ValueError(f'{len(msg.poses)} poses exceed max_reference_poses={limit}')
            interface.check_reference_contract(msg, self.get_parameter('frame_id').value)
            t_ns, z = interface.path_to_reference(msg)
            digest = interface.path_digest(msg)
        except ValueError as exc:
            self.get_logger().error(f'reference rejected, keeping {self._digest}: {exc}',
                                    throttle_duration_sec=2.0)
            self._rejected += 1
            self._rejection = str(exc)
            self._publish_status()
            return
        issued = interface.path_issued_ns(msg)
        newest = max(self._issued_ns, self._pending[0] if self._pending else -1)
        if self._path is not None and issued <= newest:
            if digest != self._digest:
                self.get_logger().warning(
                    f'reference {digest} issued before the one tracked ({self._digest}) '
                    'arrived late: ignored')
            return
        if self._flight_running():        # never switch references inside a flight
            self._pending = (issued, digest, t_ns, z)
            self.get_logger().info(f'reference {digest} arrived during flight '
                                   f'{self._flight or "(starting)"}: used from the next one')
            self._publish_status()
            return
        self._adopt((issued, digest, t_ns, z))

    def _adopt(self, path: tuple) -> None:
        self._path, self._pending = path, None
        self._issued_ns = path[0]
        self._rebuild_reference()
        self.get_logger().info(f'tracking reference {self._digest} ({path[2].size} poses, '
                               f'rates {self._rates_state()})')
        self._publish_status()

    def _rebuild_reference(self) -> None:
        """The reference samples of the Path tracked, with its knots' rates where known."""
        if self._path is None:
            return
        issued, digest, t_ns, z = self._path
        knots = self._knots.get(issued)
        try:
            self._reference = (ReferenceSamples(t_ns, z) if knots is None
                               else reference_with_rates(t_ns, z, knots[0], knots[2]))
        except ValueError as exc:
            self.get_logger().error(f'reference knots of {digest} unusable, rates dropped: '
                                    f'{exc}')
            self._reference = ReferenceSamples(t_ns, z)
        self._digest = digest

    def _on_state(self, msg: Odometry) -> None:
        state = interface.odometry_to_state(msg)
        stamp = msg.header.stamp
        stamp_ns = interface.ns_from_time(stamp)
        self._last_state_wall = time.monotonic()
        if not math.isfinite(state.sum()):  # NaN and inf both propagate into the sum
            self.get_logger().error(f'state with NaN or infinite values at stamp '
                                    f'{stamp.sec}.{stamp.nanosec:09d} rejected: no command sent',
                                    throttle_duration_sec=2.0)
            return
        if stamp_ns == self._last_ns and self._last_command is not None:
            u1, u2 = self._last_command          # the same state again: the same command
        else:
            if stamp_ns < self._last_ns:        # the clock restarted: a new flight
                if self._pending is not None:
                    self._adopt(self._pending)
                self._law.reset(None, self._dt)
            self._last_ns = stamp_ns
            y, v = float(state[plant.Y]), float(state[plant.YDOT])
            r, v_ref, a_ref = ((y, 0.0, 0.0) if self._reference is None
                               else self._reference.sample_all(stamp_ns))
            total = float(self._law.thrust_sum(y, v, r, v_ref, a_ref))
            u1, u2 = control_laws.thrusts_from_sum(state, total, self._pd, self._params)
            if not (math.isfinite(u1) and math.isfinite(u2)):
                self._last_command = None
                self.get_logger().error(f'law {self._law.name} gave a non-finite thrust at '
                                        f'stamp {stamp_ns} ns: no command sent',
                                        throttle_duration_sec=2.0)
                return
            self._last_command = (u1, u2)
        self._thrust_pub.publish(interface.thrust_to_joint_state(u1, u2, stamp_ns, self._thrust))


def main(args=None) -> int:
    """Run the controller node until Ctrl-C or SIGTERM (exit code 2: refused parameters)."""
    return spin_node(ControllerNode, args, 'controller')


if __name__ == '__main__':
    sys.exit(main())
