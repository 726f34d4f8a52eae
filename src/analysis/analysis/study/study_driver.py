"""Driver node of the live study: sets parameters, waits for the graph, flies, measures.

A :class:`~analysis.graph.flight_client.FlightClient` (the one client that flies flights)
that talks to the graph only through its public interface (:mod:`quad_sim.interface`): it sets the
controller's law and the planner's controller/mu/design through the ROS parameter services
(rcl_interfaces/srv/SetParametersAtomically: the combination is validated), waits for the
planner's new ``design_metrics`` (new plan_id, status ok, the requested values) and for the
controller's ``controller_status`` to name the same controller id and reference digest (with
the reference rates where the law uses them), flies, and waits for the recorder. The actual
cost and error it hands back are computed by :func:`analysis.paper.frontier.flight_metrics` on
what it received, the same function the bag analysis uses.
"""
from dataclasses import dataclass

from altitude_lqr.altitude_law import AltitudeLaw, law_from_status
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Path
import numpy as np
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory

from analysis.bags.flight_record import FlightRecord, rates_from_knots
from analysis.graph.flight_client import FlightClient, RecordedFlight
from analysis.paper.frontier import FlightMetrics, flight_metrics
from quad_sim import interface

#: The recorder's latched status (values: messages, flight_end count, ...).
RECORDER_STATUS_TOPIC = '/recorder/status'
PLANNER = '/planner'
CONTROLLER = '/controller'


@dataclass
class LiveFlight:
    """One flight flown by the driver: the record it saw and its metrics."""

    record: FlightRecord
    metrics: FlightMetrics
    end: dict


class StudyDriver(FlightClient):
    """Sets the study's parameters over ROS, flies flights and measures them."""

    def __init__(self, name: str = 'study_driver', timeout: float = 30.0,
                 recorder: bool = False) -> None:
        super().__init__(name, record=True)
        self.timeout = float(timeout)
        self.metrics: dict | None = None
        self.path: Path | None = None
        self.knots: dict[int, tuple] = {}
        #: latched messages received per topic (the recorder must have at least as many)
        self.latched_counts = {interface.DESIGN_METRICS_TOPIC: 0, interface.REFERENCE_TOPIC: 0,
                               interface.CONTROLLER_STATUS_TOPIC: 0}
        self.recorder = recorder
        self.recorder_status: dict | None = None
        self._ends_before = 0           # flight_end markers seen before the recorder started
        self._latched_before = {}       # latched messages seen before the recorder started
        self.create_subscription(DiagnosticStatus, RECORDER_STATUS_TOPIC, self._on_recorder,
                                 interface.LATCHED_QOS)
        self.create_subscription(DiagnosticStatus, interface.DESIGN_METRICS_TOPIC,
                                 self._on_metrics, interface.LATCHED_QOS)
        self.create_subscription(Path, interface.REFERENCE_TOPIC, self._on_path,
                                 interface.LATCHED_QOS)
        self.create_subscription(JointTrajectory, interface.REFERENCE_KNOTS_TOPIC,
                                 self._on_knots, interface.LATCHED_QOS)
        self._set = {node: self.create_client(SetParametersAtomically,
                                              f'{node}/set_parameters_atomically')
                     for node in (PLANNER, CONTROLLER)}

    # -- callbacks (no math: store what arrived) -------------------------------------------
    def _on_metrics(self, msg: DiagnosticStatus) -> None:
        self.metrics = interface.parse_status(msg)
        self.latched_counts[interface.DESIGN_METRICS_TOPIC] += 1

    def _on_status(self, msg: DiagnosticStatus) -> None:
        super()._on_status(msg)
        self.latched_counts[interface.CONTROLLER_STATUS_TOPIC] += 1

    def _on_path(self, msg: Path) -> None:
        self.path = msg
        self.latched_counts[interface.REFERENCE_TOPIC] += 1

    def _on_knots(self, msg: JointTrajectory) -> None:
        try:
            self.knots[interface.ns_from_time(msg.header.stamp)] = interface.trajectory_to_knots(
                msg)
        except ValueError:
            return
        for old in sorted(self.knots)[:-4]:
            del self.knots[old]

    def _on_recorder(self, msg: DiagnosticStatus) -> None:
        self.recorder_status = interface.parse_status(msg)

    # -- graph ------------------------------------------------------------------------------
    def wait_for_graph(self) -> None:
        """Wait for the parameter services, the sim, the controller and the latched data."""
        for node, client in self._set.items():
            self.spin_until(client.service_is_ready, self.timeout,
                            f'{node}/set_parameters_atomically')
        super().wait_for_graph(self.timeout)
        self.spin_until(lambda: self.metrics is not None and self.status is not None,
                        self.timeout, 'the latched design_metrics and controller_status')

    def set_parameters(self, node: str, values: dict) -> None:
        """Set parameters of ``node`` atomically; RuntimeError with the refusal reason.

        Atomic: the node validates the combination (a law and its gains together), never an
        intermediate one.
        """
        request = SetParametersAtomically.Request()
        request.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        result = self.call(self._set[node], request, self.timeout).result
        if not result.successful:
            raise RuntimeError(f'{node} refused {values}: {result.reason}')
    def configure(self, law: AltitudeLaw, mu: float = 0.0, design: str = 'weighted_sum',
                  error_weight: float = 0.0) -> dict:
        """Set controller and planner for one flight; return the design metrics in force.

        Sets the controller's law only when its status names another controller id; waits
        for design_metrics with a new plan_id, status ok and the requested values, and for
        controller_status with the same controller id and reference digest.
        """
        cid = law.controller_id
        ctrl = self.status or {}
        if ctrl.get('controller_id') != cid:
            values = {'law': law.name}
            values.update({f'{law.name}.{k}': float(v) for k, v in law.values.items()})
            self.set_parameters(CONTROLLER, values)
        wanted = {'controller_id': cid, 'design': design}
        if design == 'weighted_sum':
            wanted['mu'] = float(mu)
        params = {'controller': law.spec, 'lambda': 0.0, 'design': design, 'mu': float(mu),
                  'error_weight': float(error_weight)}
        old = self.metrics or {}
        same = all(old.get(k) == v for k, v in wanted.items()) and old.get('status') == 'optimal'
        previous_id = None if same else old.get('plan_id')
        if not same:   # setting equal values would still re-plan (an identical new plan)
            self.set_parameters(PLANNER, params)

        def planned():
            m = self.metrics
            if m is None or m.get('plan_id') == previous_id:
                return False
            if m.get('status') == 'failed':
                raise RuntimeError(f'planner failed for {law.spec} mu {mu}: {m}')
            return all(m.get(k) == v for k, v in wanted.items())
        self.spin_until(planned, self.timeout, f'design_metrics for {law.spec} mu {mu} ({design})')
        digest = self.metrics['reference_digest']
        rates = 'yes' if law.uses_reference_rates else 'unused'
        def tracking():
            st = self.status
            return (st is not None and st.get('reference_digest') == digest
                    and st.get('controller_id') == cid and st.get('reference_rates') == rates
                    and self.path is not None and interface.path_digest(self.path) == digest)
        self.spin_until(tracking, self.timeout,
                        f'controller_status tracking reference {digest} with {law.spec}')
        return dict(self.metrics)

    def start_recording(self) -> None:
        """From now on each flight waits for the recorder (just started, latched topics held).

        A recorder that joins late receives the last message of each latched topic once.
        """
        self.recorder = True
        self._ends_before = self.flight_ends
        self._latched_before = {t: n - 1 for t, n in self.latched_counts.items() if n > 0}

    def wait_recorder_latched(self) -> None:
        """Wait until the recorder holds every latched message this driver received.

        The bag pairs each flight with the latest design, Path and controller status received
        before its flight_start: they must be in the bag before the flight starts.
        """
        def caught_up():
            st = self.recorder_status or {}
            return all(st.get(f'count {topic}', -1) >= n - self._latched_before.get(topic, 0)
                       for topic, n in self.latched_counts.items())
        self.spin_until(caught_up, self.timeout, f'the recorder to receive the latched topics '
                        f'{self.latched_counts}')

    def fly(self) -> LiveFlight:
        """Fly the flight configured, wait for the recorder, and measure it."""
        if self.recorder:
            self.wait_recorder_latched()
        metrics = dict(self.metrics)
        path = self.path
        controller = law_from_status(self.status or {})
        flown = super().fly(timeout=self.timeout + 60.0)
        if self.recorder:
            # The bag pairs latched data with flights by receive time: never publish the next
            # design before the recorder holds this flight. Its safe point is
            # flights_flushed (every stream up to the flight's end written and flushed), not
            # the flight_end marker, after which a last thrust may still arrive.
            ends = self.flight_ends - self._ends_before
            self.spin_until(lambda: (self.recorder_status is not None and
                                     self.recorder_status.get('flights_flushed', -1) >= ends),
                            self.timeout + 60.0,
                            f'the recorder to flush flight {flown.flight_id}')
        if flown.end.get('status', 'ok') != 'ok':
            raise RuntimeError(f'flight {flown.flight_id} ended with status '
                               f'{flown.end.get("status")}')
        record = self._record(flown, metrics, controller, path)
        return LiveFlight(record=record, metrics=flight_metrics(record), end=flown.end)

    def _record(self, flown: RecordedFlight, metrics: dict, controller: dict,
                path: Path) -> FlightRecord:
        steps = int(flown.end['steps'])
        t_ns = flown.state_ns[:steps + 1]
        if flown.state.shape[0] < steps + 1 or not np.array_equal(
                flown.thrust_ns[:steps], t_ns[:steps]):
            raise RuntimeError(f'flight {flown.flight_id}: {flown.state.shape[0]} states and '
                               f'{flown.thrust.shape[0]} commands do not cover {steps} steps')
        ref_t, ref_z = interface.path_to_reference(path)
        rates = rates_from_knots(ref_t, ref_z, self.knots.get(interface.path_issued_ns(path)))
        return FlightRecord(flight_id=flown.flight_id, bag='live', design=metrics,
                            controller=controller, reference_t_ns=ref_t, reference_z=ref_z,
                            t_ns=t_ns, state=flown.state[:steps + 1],
                            thrust=flown.thrust[:steps], end_status='ok',
                            reference_rates=rates)
