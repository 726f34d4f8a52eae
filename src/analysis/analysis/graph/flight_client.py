"""The one client that flies flights on the graph: start a flight, collect it, end marker.

Used by the study driver (:class:`analysis.study.study_driver.StudyDriver`, which adds the planner
and controller parameters and the recorder), the system tests, ``scripts/ramp_flight.py`` and
the benchmarks. It can publish a reference Path (latched, with its knots) itself, waits until
the controller reports tracking it, calls ``start_flight`` and collects the states, thrusts
and the FLIGHT_END marker of that flight. The node is spun by its own EventsExecutor, always
with a timeout (see rclpy notes).
"""
from dataclasses import dataclass
import re
import time

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from quad_sim import interface

#: How often spin_until calls the watchdog while it waits [s].
WATCHDOG_PERIOD = 0.5


@dataclass
class RecordedFlight:
    """One flight as seen on the graph: stamps [ns], states, thrusts and the end marker."""

    flight_id: int
    state_ns: np.ndarray   # (S,) int64
    state: np.ndarray      # (S, 6) paper state
    thrust_ns: np.ndarray  # (C,) int64
    thrust: np.ndarray     # (C, 2) u1, u2
    end: dict[str, str]    # FLIGHT_END values
    start: dict[str, str]  # FLIGHT_START values


class FlightClient(Node):
    """Reference publisher, flight starter and recorder of state and thrust."""

    def __init__(self, name: str = 'flight_client', record: bool = True) -> None:
        super().__init__(name)
        self.record = record
        self.executor_ = EventsExecutor()
        self.executor_.add_node(self)
        self._ref_pub = self._knots_pub = None     # made on first use: no idle publisher
        self._states: list[Odometry] = []
        self._thrusts: list[JointState] = []
        self._thrust_stamps: set[int] = set()
        self._events: list[DiagnosticStatus] = []
        self.flight_ends = 0                   # flight_end markers heard since start-up
        #: called every WATCHDOG_PERIOD while waiting; raises to end the wait (None: off)
        self.watchdog = None
        self.controller_status: dict[str, str] | None = None
        if record:
            self.create_subscription(Odometry, interface.STATE_TOPIC, self._states.append,
                                     interface.STREAM_QOS)
            self.create_subscription(JointState, interface.THRUST_TOPIC, self._on_thrust,
                                     interface.STREAM_QOS)
        self.create_subscription(DiagnosticStatus, interface.FLIGHT_EVENTS_TOPIC,
                                 self._on_event, interface.EVENTS_QOS)
        self.create_subscription(DiagnosticStatus, interface.CONTROLLER_STATUS_TOPIC,
                                 self._on_status, interface.LATCHED_QOS)
        self._start = self.create_client(Trigger, interface.START_FLIGHT_SERVICE)
        self._stop = self.create_client(Trigger, interface.STOP_FLIGHT_SERVICE)

    def _on_thrust(self, msg: JointState) -> None:
        self._thrusts.append(msg)
        self._thrust_stamps.add(interface.ns_from_time(msg.header.stamp))

    def _on_status(self, msg: DiagnosticStatus) -> None:
        self.controller_status = interface.key_values(msg)

    def _on_event(self, msg: DiagnosticStatus) -> None:
        self._events.append(msg)
        if msg.name == interface.FLIGHT_END:
            self.flight_ends += 1

    @property
    def status(self) -> dict | None:
        """The latest controller_status, parsed (:func:`quad_sim.interface.parse_status`)."""
        st = self.controller_status
        return None if st is None else interface.parse_status(st)

    def spin_until(self, predicate, timeout: float, what: str) -> None:
        """Spin until ``predicate()`` holds; TimeoutError naming ``what`` after ``timeout`` s.

        While waiting, :attr:`watchdog` (if set, e.g. the launcher's ``check_alive``) is
        called every :data:`WATCHDOG_PERIOD`: a dead sim or controller is named at once,
        not after the timeout.
        """
        deadline = time.monotonic() + timeout
        next_check = time.monotonic() + WATCHDOG_PERIOD
        while not predicate():
            now = time.monotonic()
            if self.watchdog is not None and now > next_check:
                self.watchdog()
                next_check = now + WATCHDOG_PERIOD
            if now > deadline:
                raise TimeoutError(f'timed out after {timeout:g} s waiting for {what}')
            self.executor_.spin_once(timeout_sec=0.05)

    def publish_reference(self, t: np.ndarray, z: np.ndarray, issued_ns: int | None = None,
                          knots: tuple | None = None) -> str:
        """Publish the reference (latched; issued now by default) and return its digest.

        ``knots`` (t, y, v, a) of the plan go out first on the knots topic, with the Path's
        issue stamp, as the planner publishes them.
        """
        msg = interface.reference_to_path(t, z, issued_ns)
        self._ensure_publishers()
        if knots is not None:
            self._knots_pub.publish(interface.knots_to_trajectory(
                *knots, interface.path_issued_ns(msg)))
        self._ref_pub.publish(msg)
        return interface.path_digest(msg)

    def publish_path(self, msg: Path) -> None:
        """Publish a ready-made Path on the reference topic (tests of hostile input)."""
        self._ensure_publishers()
        self._ref_pub.publish(msg)

    def _ensure_publishers(self) -> None:
        if self._ref_pub is None:
            self._ref_pub = self.create_publisher(Path, interface.REFERENCE_TOPIC,
                                                  interface.LATCHED_QOS)
            self._knots_pub = self.create_publisher(
                JointTrajectory, interface.REFERENCE_KNOTS_TOPIC, interface.LATCHED_QOS)

    def wait_for_graph(self, timeout: float = 20.0, controller: bool = True) -> None:
        """Wait until the sim's services (and the controller's topics) are matched."""
        self.spin_until(lambda: self._start.service_is_ready() and self._stop.service_is_ready(),
                        timeout, 'the sim services')
        self.spin_until(lambda: self.count_publishers(interface.STATE_TOPIC) >= 1,
                        timeout, 'the sim state publisher')
        if controller:
            readers = 2 if self.record else 1
            self.spin_until(
                lambda: (self.count_publishers(interface.THRUST_TOPIC) >= 1
                         and self.count_subscribers(interface.STATE_TOPIC) >= readers
                         and self.count_subscribers(interface.THRUST_TOPIC) >= readers),
                            timeout, 'the controller to join the state and thrust topics')

    def wait_controller(self, digest: str, timeout: float = 20.0,
                        values: dict | None = None, **params: float) -> dict:
        """Wait until controller_status names ``digest`` and has the given values.

        ``values`` are status keys (``'param.p1'``, ``'gain.k1'``, ``'law'``); keyword
        arguments name law parameters (``p1=-20.0`` is ``'param.p1'``).
        """
        wanted = dict(values or {})
        wanted.update({f'param.{k}': float(v) for k, v in params.items()})

        def ok():
            st = self.controller_status
            if st is None or st.get('reference_digest') != digest:
                return False
            parsed = interface.parse_status(st)
            return all(parsed.get(k) == v for k, v in wanted.items())
        self.spin_until(ok, timeout, f'controller_status with reference {digest} {values}')
        return dict(self.controller_status)

    def call(self, client, request=None, timeout: float = 10.0):
        """Call a service (default: a Trigger request) and return its response."""
        future = client.call_async(Trigger.Request() if request is None else request)
        self.spin_until(future.done, timeout, f'service {client.srv_name}')
        return future.result()

    def start_flight(self) -> int:
        """Start a flight; return its flight id (RuntimeError if the sim refused)."""
        response = self.call(self._start)
        match = re.search(r'flight_id=(\d+)', response.message)
        if not response.success or match is None:
            raise RuntimeError(f'start_flight refused: {response.message}')
        return int(match.group(1))

    def stop_flight(self) -> Trigger.Response:
        """Abort the running flight."""
        return self.call(self._stop)

    def _event(self, name: str, flight_id: int) -> dict | None:
        for ev in self._events:
            values = interface.key_values(ev)
            if ev.name == name and values.get('flight_id') == str(flight_id):
                return values
        return None

    def fly(self, timeout: float = 60.0) -> RecordedFlight:
        """Start a flight, wait for its FLIGHT_END and return what was recorded of it.

        Without recording (``record=False``) the states and thrusts are empty.
        """
        self._states.clear()
        self._thrusts.clear()
        self._thrust_stamps.clear()
        self._events.clear()
        flight_id = self.start_flight()
        self.spin_until(lambda: self._event(interface.FLIGHT_END, flight_id) is not None,
                        timeout, f'flight_end of flight {flight_id}')
        end = self._event(interface.FLIGHT_END, flight_id)
        start = self._event(interface.FLIGHT_START, flight_id)
        if not self.record:
            return self._recorded(flight_id, start, end)
        # the final state goes out before flight_end; drain what is already queued
        steps = int(end['steps'])
        self.spin_until(lambda: len(self._states) >= steps + 1, 5.0,
                        f'{steps + 1} states of flight {flight_id}')
        if end.get('mode') == 'lockstep' and int(end['commands_used']) > 0 and steps > 0:
            # and the last used command, which the sim had before it sent the final state
            last_ns = interface.step_ns(steps - 1, float(end['dt']))
            self.spin_until(lambda: last_ns in self._thrust_stamps, 5.0,
                            f'the command stamped {last_ns} ns (last of flight {flight_id}; '
                            f'{len(self._thrusts)} commands recorded)')
        return self._recorded(flight_id, start, end)

    def _recorded(self, flight_id: int, start: dict, end: dict) -> RecordedFlight:
        states = list(self._states)
        thrusts = list(self._thrusts)
        # a reply to the previous flight's final state may arrive after this flight started:
        # this flight's first command is stamped like its first state
        first_ns = interface.ns_from_time(states[0].header.stamp) if states else 0
        while thrusts and interface.ns_from_time(thrusts[0].header.stamp) != first_ns:
            thrusts.pop(0)
        # the sim may resend the state t_0 (discovery race at start-up): keep each stamp once
        states = _first_per_stamp(states)
        thrusts = _first_per_stamp(thrusts)
        state_ns = np.array([interface.ns_from_time(m.header.stamp) for m in states],
                            dtype=np.int64)
        state = np.array([interface.odometry_to_state(m) for m in states]).reshape(-1, 6)
        thrust_ns = np.array([interface.ns_from_time(m.header.stamp) for m in thrusts],
                             dtype=np.int64)
        thrust = np.array([m.effort for m in thrusts], dtype=float).reshape(-1, 2)
        return RecordedFlight(flight_id, state_ns, state, thrust_ns, thrust, end, start or {})

    def close(self) -> None:
        """Destroy the node and its endpoints (the caller shuts rclpy down).

        Publishers and subscriptions are destroyed one by one first: destroy_node alone left
        them visible on the DDS graph in this rclpy build.
        """
        self.executor_.remove_node(self)
        for pub in list(self.publishers):
            self.destroy_publisher(pub)
        for sub in list(self.subscriptions):
            self.destroy_subscription(sub)
        self.destroy_node()



def _first_per_stamp(messages: list) -> list:
    seen, kept = set(), []
    for m in messages:
        ns = interface.ns_from_time(m.header.stamp)
        if ns not in seen:
            seen.add(ns)
            kept.append(m)
    return kept
