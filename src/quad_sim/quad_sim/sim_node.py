"""Simulator node ``sim``: the planar quadrotor of Eqs. (7)-(9) on the graph at 1 kHz.

Publishes the state (nav_msgs/Odometry, mapping in :mod:`quad_sim.interface`) and /clock at
every step, subscribes the rotor thrusts (sensor_msgs/JointState). Flights are started and
aborted with std_srvs/Trigger services and announced with FLIGHT_START / FLIGHT_END markers.
The stepping rules (lockstep, realtime) and the command authority (one commanding publisher
per flight) live in :mod:`quad_sim.flight`; this node only tells them which publisher sent
each command. Invalid start-up parameters end the process with exit code 2 and one line on
stderr; repeated identical errors are logged at most once per ``error_log_period`` (default
:data:`ERROR_LOG_PERIOD`).
"""
import sys
import time

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (
    FloatingPointRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import QoSSubscriptionEventType
from rclpy.exceptions import ParameterException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from quad_sim import flight as flight_core
from quad_sim import interface, log_throttle, plant
from quad_sim.node_main import spin_node

#: Wall-clock period of the lockstep watchdog that enforces command_timeout [s].
WATCHDOG_PERIOD = 0.05
#: Lockstep: wall seconds after which an unanswered state t_0 is published again [s].
RESEND_AFTER = 0.25
#: At most one ERROR line per kind (malformed, non-finite command) in this many seconds [s].
ERROR_LOG_PERIOD = 2.0


def gid_text(gid) -> str:
    """A publisher GID as ``ros2 topic info -v`` prints it (dotted hex bytes)."""
    return '.'.join(format(b, '02x') for b in gid)


class MatchedTotal:
    """How many publishers a subscription has matched since it was created, read on demand.

    rclpy 7.1.6 (Jazzy) gives no publisher GID with a message (its MessageInfo has time
    stamps and sequence numbers only; EventsExecutor also fails on two-argument callbacks),
    and a matched-event callback can run after the first message of the publisher it
    announces. The subscription's matched status, taken synchronously here through rclpy's
    own event handle (rclpy has no public synchronous getter), is current when a message is
    handled: its total count grows whenever a publisher was matched since the last look,
    even if it left in between. :class:`quad_sim.flight.CommandSources` turns it into a
    message's source.
    """

    def __init__(self, subscription: Subscription) -> None:
        self._total = 0
        try:
            with subscription.handle:
                self._event = _rclpy.EventHandle(
                    subscription.handle, QoSSubscriptionEventType.RCL_SUBSCRIPTION_MATCHED)
        except (_rclpy.UnsupportedEventTypeError, AttributeError, TypeError):
            self._event = None

    def read(self) -> int | None:
        """Publishers ever matched (None when the middleware cannot tell)."""
        if self._event is None:
            return None
        with self._event:
            info = self._event.take_event()
        if info is not None:
            self._total = int(info.total_count)
        return self._total

    def destroy(self) -> None:
        """Release the event handle (before its subscription goes)."""
        if self._event is not None:
            self._event.destroy_when_not_in_use()
            self._event = None


class StartupRefused(ValueError):
    """The node cannot start with the parameters it was given (one line, exit code 2)."""


def _range(low: float, high: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=low, to_value=high, step=0.0)]


class SimNode(Node):
    """Simulator node: plant core stepped in lockstep with the controller or in real time."""

    def __init__(self) -> None:
        super().__init__('sim')
        self.declare_parameter('mode', 'lockstep', ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING,
            description="'lockstep': step k+1 only after the command stamped t_k arrived "
                        "(deterministic, as fast as DDS allows); 'realtime': 1 kHz wall-clock "
                        'loop holding the last command'))
        self.declare_parameter('dt', plant.DT, ParameterDescriptor(
            description='zero-order-hold step length [s] (the controller period)',
            floating_point_range=_range(1e-5, 0.1)))
        self.declare_parameter('flight_duration', 1.0, ParameterDescriptor(
            description='simulated duration of one flight [s]; round(duration/dt) steps',
            floating_point_range=_range(1e-3, 3600.0)))
        self.declare_parameter('error_log_period', ERROR_LOG_PERIOD, ParameterDescriptor(
            description='at most one ERROR line per kind of refused command in this many '
                        'seconds (the next one says how many were held back)',
            floating_point_range=_range(0.0, 86400.0), read_only=True))
        self.declare_parameter('command_timeout', 2.0, ParameterDescriptor(
            description='lockstep: wall seconds a step may wait for its command before the '
                        "flight ends with status 'timeout'",
            floating_point_range=_range(1e-3, 600.0)))
        self.declare_parameter('mass', plant.MASS, ParameterDescriptor(
            description='vehicle mass M [kg], Eqs. (7)-(9)',
            floating_point_range=_range(1e-3, 1e3)))
        self.declare_parameter('arm', plant.ARM, ParameterDescriptor(
            description='rotor arm d [m]; M*d is the rotational inertia of Eq. (9)',
            floating_point_range=_range(1e-4, 10.0)))
        self.declare_parameter('gravity', plant.GRAVITY, ParameterDescriptor(
            description='gravity g [m/s^2], Eq. (8)', floating_point_range=_range(1e-3, 100.0)))
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._config = self._read_config({})

        self._state_pub = self.create_publisher(Odometry, interface.STATE_TOPIC,
                                                interface.STREAM_QOS)
        self._clock_pub = self.create_publisher(ClockMsg, interface.CLOCK_TOPIC,
                                                interface.CLOCK_QOS)
        self._events_pub = self.create_publisher(DiagnosticStatus, interface.FLIGHT_EVENTS_TOPIC,
                                                 interface.EVENTS_QOS)
        self._thrust_sub = self.create_subscription(JointState, interface.THRUST_TOPIC,
                                                    self._on_thrust, interface.STREAM_QOS)
        self._matched_total = MatchedTotal(self._thrust_sub)
        self._sources = flight_core.CommandSources()
        self._throttle = log_throttle.LogThrottle(
            self.get_parameter('error_log_period').value)
        self.create_service(Trigger, interface.START_FLIGHT_SERVICE, self._on_start)
        self.create_service(Trigger, interface.STOP_FLIGHT_SERVICE, self._on_stop)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._watchdog = self.create_timer(WATCHDOG_PERIOD, self._on_watchdog, clock=steady)
        self._ticker = self.create_timer(self._config.dt, self._on_tick, clock=steady,
                                         autostart=False)
        self._odom = interface.state_to_odometry(plant.initial_state(), 0)
        self._clock_msg = ClockMsg()
        self._flight: flight_core.Flight | None = None
        self._flight_count = 0
        self._wall_start = 0.0
        self._last_step_wall = 0.0
        self._last_publish_wall = 0.0
        self._resent = 0
        self.get_logger().info('sim ready (mode %s, dt %g s, %d steps per flight)'
                               % (self._config.mode, self._config.dt, self._config.steps))

    # -- parameters ---------------------------------------------------------------------------
    def _read_config(self, override: dict) -> flight_core.FlightConfig:
        def value(name):
            return override[name] if name in override else self.get_parameter(name).value
        params = plant.PlantParams(mass=value('mass'), arm=value('arm'), gravity=value('gravity'))
        return flight_core.FlightConfig(mode=value('mode'), dt=value('dt'),
                                        duration=value('flight_duration'), params=params)

    def _validate_parameters(self, parameters) -> SetParametersResult:
        refusal = flight_core.parameter_change_refusal(self._flight,
                                                       [p.name for p in parameters])
        if refusal is not None:
            return SetParametersResult(successful=False, reason=refusal)
        try:
            self._read_config({p.name: p.value for p in parameters})
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters) -> None:
        # after rclpy accepted the set (ranges included): the next flight uses it
        self._config = self._read_config({})

    # -- flights ------------------------------------------------------------------------------
    def _publish_state(self) -> None:
        self._last_publish_wall = time.monotonic()
        fl = self._flight
        stamp = fl.stamp_ns
        self._state_pub.publish(interface.state_to_odometry(fl.state, stamp, self._odom))
        clk = self._clock_msg.clock
        clk.sec, clk.nanosec = stamp // 1_000_000_000, stamp % 1_000_000_000
        self._clock_pub.publish(self._clock_msg)

    def _on_start(self, request, response):
        if self._flight is not None and self._flight.running:
            response.success = False
            response.message = (f'flight {self._flight.flight_id} is running; call '
                                f'{interface.STOP_FLIGHT_SERVICE} first')
            return response
        self._flight_count += 1
        config = self._config
        fl = flight_core.Flight(self._flight_count, config)
        self._flight = fl
        self._sources.restart(*self._matched(), self._thrust_publisher_gids)
        self._events_pub.publish(interface.status_message(interface.FLIGHT_START, {
            'flight_id': fl.flight_id, 'mode': config.mode, 'steps': fl.steps,
            'dt': float(config.dt), 'duration': float(config.duration),
            'mass': float(config.params.mass), 'arm': float(config.params.arm),
            'gravity': float(config.params.gravity),
            'state_subscribers': self._state_pub.get_subscription_count()}))
        self._wall_start = self._last_step_wall = time.monotonic()
        self._resent = 0
        self._publish_state()
        if config.mode == flight_core.REALTIME:
            fl.start_tick(time.monotonic())
            if self._ticker.timer_period_ns != int(round(config.dt * 1e9)):
                self._ticker.timer_period_ns = int(round(config.dt * 1e9))
            self._ticker.reset()
        response.success = True
        response.message = f'flight_id={fl.flight_id}'
        return response

    def _on_stop(self, request, response):
        fl = self._flight
        if fl is None or not fl.running:
            response.success = False
            response.message = 'no flight is running'
            return response
        fl.end('stopped')
        self._finish()
        response.success = True
        response.message = f'flight_id={fl.flight_id} stopped at step {fl.k}'
        return response

    def _finish(self) -> None:
        fl = self._flight
        self._ticker.cancel()
        values = fl.summary(time.monotonic() - self._wall_start)
        values['resent_initial_states'] = self._resent
        text = ('flight %d ended: %s after %d steps (%d commands used, %d stale, %d rejected, '
                '%d ignored, %d foreign)' % (fl.flight_id, fl.status, fl.k, fl.commands_used,
                                             fl.stale_commands, fl.rejected_commands,
                                             fl.ignored_commands, fl.foreign_commands))
        if fl.status == flight_core.COMMAND_CONFLICT:
            text += (f': a command from {fl.foreign_source} while commanded by '
                     f'{fl.commander or "(no command used yet)"}; nothing of it was integrated')
        # (rclpy refuses one call site logging at two severities: two call sites)
        if fl.status == 'ok':
            self.get_logger().info(text)
        else:
            self.get_logger().error(text)
        # logged before the marker goes out: whoever saw flight_end can read the line
        level = DiagnosticStatus.OK if fl.status == 'ok' else DiagnosticStatus.ERROR
        self._events_pub.publish(interface.status_message(
            interface.FLIGHT_END, values, message=fl.status, level=level))

    def _matched(self) -> tuple[int, int | None]:
        """Thrust publishers matched now and ever (a few us: read at every message)."""
        return self._thrust_sub.get_publisher_count(), self._matched_total.read()

    def _thrust_publisher_gids(self) -> list[str]:
        """GIDs of the thrust topic's publishers, from the graph (~80 us: on changes only)."""
        return [gid_text(info.endpoint_gid)
                for info in self.get_publishers_info_by_topic(interface.THRUST_TOPIC)]

    def _log_throttled(self, kind: str, text: str) -> None:
        suppressed = self._throttle.admit(kind, time.monotonic())
        if suppressed is not None:
            self.get_logger().error(log_throttle.with_suppressed(text, suppressed))

    def _on_thrust(self, msg: JointState) -> None:
        fl = self._flight
        if fl is None:
            return
        source = (self._sources.attribute(*self._matched(), self._thrust_publisher_gids)
                  if fl.running else None)
        try:
            u1, u2 = interface.joint_state_to_thrust(msg)
        except ValueError as exc:
            if fl.malformed(source) is flight_core.CONFLICT:
                self._finish()
            else:
                self._log_throttled('malformed', f'malformed thrust command rejected: {exc}')
            return
        stamp = msg.header.stamp
        outcome = fl.command(interface.ns_from_time(stamp), u1, u2, source)
        if outcome is flight_core.STEPPED:
            self._last_step_wall = time.monotonic()
            self._publish_state()
            if not fl.running:
                self._finish()
        elif outcome is flight_core.CONFLICT:
            self._finish()
        elif outcome is flight_core.REJECTED:
            self._log_throttled(
                'non-finite',
                f'thrust command with non-finite values rejected (u1={u1!r}, u2={u2!r}, '
                f'stamp {stamp.sec}.{stamp.nanosec:09d}): never integrated')

    def _on_tick(self) -> None:
        fl = self._flight
        if fl is None or not fl.running:
            self._ticker.cancel()
            return
        fl.tick(time.monotonic())
        self._publish_state()
        if not fl.running:
            self._finish()

    def _on_watchdog(self) -> None:
        fl = self._flight
        if fl is None or not fl.running or fl.config.mode != flight_core.LOCKSTEP:
            return
        now = time.monotonic()
        waited = now - self._last_step_wall
        if fl.k == 0 and now - self._last_publish_wall > RESEND_AFTER:
            # the state t_0 may have gone out before the controller's subscription was matched
            # (discovery race right after start-up): send it again; once a step was taken the
            # reliable stream is matched and nothing is resent
            self._resent += 1
            self._publish_state()
        if waited > self.get_parameter('command_timeout').value:
            self.get_logger().error(
                f'flight {fl.flight_id}: no command for step {fl.k} within {waited:.3f} s '
                '(command_timeout): ending the flight')
            fl.end('timeout')
            self._finish()

    def destroy_node(self) -> None:
        """Release the matched-status handle, then the node."""
        self._matched_total.destroy()
        super().destroy_node()


def _make_node() -> SimNode:
    try:
        return SimNode()
    except (ValueError, ParameterException) as exc:  # FlightConfig, declare_parameter
        raise StartupRefused(str(exc)) from None


def main(args=None) -> int:
    """Run the simulator node until Ctrl-C or SIGTERM; exit code 2 on invalid parameters."""
    return spin_node(_make_node, args, 'sim')


if __name__ == '__main__':
    sys.exit(main())
