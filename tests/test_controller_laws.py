"""System tests: the live controller node (sim + controller over DDS): plug-in laws, inputs.

Each flight through the graph must equal the offline batch simulator flying the same law
(:class:`altitude_lqr.law_batch.ControllerBatch`) to 1e-9; a law registered by a package
outside the four (``example_laws`` of this package, entry point ``smooth_pd``) is found by
the controller node and by the offline simulator alike.
"""
import subprocess
import time

from altitude_lqr.law_batch import ControllerBatch
from altitude_lqr.law_registry import law_from_spec
from analysis.graph.graph_launch import executable
from nav_msgs.msg import Path
import numpy as np
from pareto_planner.collocation import DesignProblem, TrajectoryDesigner
from pareto_planner.reference import channel_samples
import pytest
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.parameter import Parameter

from quad_sim import closed_loop, interface, plant

T = np.arange(1001) * plant.DT
MIN_JERK = 5.0 * (10 * T**3 - 15 * T**4 + 6 * T**5)       # smooth rest-to-rest 5 m



def _law_args(spec: str) -> list[str]:
    law = law_from_spec(spec)
    args = ['-p', f'law:={law.name}']
    for k, v in law.values.items():
        args += ['-p', f'{law.name}.{k}:={float(v)!r}']
    return args


def _start(graph, client, spec: str, sim_args: list[str] = ()) -> None:
    # a generous command timeout: on a loaded machine DDS may match sim and controller late
    graph.start('sim', 'quad_sim', 'sim', ros_args=['-p', 'command_timeout:=10.0',
                                                    *sim_args])
    graph.start('controller', 'altitude_lqr', 'controller', ros_args=_law_args(spec))
    client.wait_for_graph()


def _offline(spec: str, channels: np.ndarray) -> closed_loop.ClosedLoopResult:
    return closed_loop.simulate(channels[None], ControllerBatch([law_from_spec(spec)]))


def _altitude_only(z: np.ndarray) -> np.ndarray:
    ch = np.zeros((z.size, 3))
    ch[:, 0] = z
    return ch


def _check(rec, ref: closed_loop.ClosedLoopResult) -> None:
    assert rec.end['status'] == 'ok', rec.end
    assert rec.state.shape == (1001, 6)
    np.testing.assert_allclose(rec.state, ref.state[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(rec.thrust[:1000], ref.thrust[0], rtol=0, atol=1e-9)


def test_registered_user_law_flies_through_the_graph_as_offline(graph, client):
    spec = 'smooth_pd:kp=2160,kd=118.8,e_max=0.2'
    _start(graph, client, spec)
    digest = client.publish_reference(T, MIN_JERK)
    status = client.wait_controller(digest, values={'law': 'smooth_pd', 'param.e_max': 0.2})
    assert status['controller_id'] == law_from_spec(spec).controller_id
    rec = client.fly(timeout=60.0)
    _check(rec, _offline(spec, _altitude_only(MIN_JERK)))
    # the saturation acts: the flight is not the unsaturated PD's
    pd = _offline('pid:kp=2160,ki=0,kd=118.8', _altitude_only(MIN_JERK))
    assert np.max(np.abs(rec.state[:, plant.Y] - pd.state[0, :, plant.Y])) > 1e-3


def test_pid_integral_restarts_every_flight(graph, client):
    spec = 'pid:kp=2160,ki=500,kd=118.8'
    _start(graph, client, spec)
    digest = client.publish_reference(T, MIN_JERK)
    client.wait_controller(digest, values={'law': 'pid', 'param.ki': 500.0})
    ref = _offline(spec, _altitude_only(MIN_JERK))
    first = client.fly(timeout=60.0)
    second = client.fly(timeout=60.0)
    _check(first, ref)
    _check(second, ref)


def test_feedforward_uses_the_planned_knots(graph, client):
    spec = 'lqr_feedforward:p1=-20,p2=-200,ff=1'
    _start(graph, client, spec)
    design = TrajectoryDesigner(DesignProblem()).solve(100.0)
    channels = channel_samples(design.problem, design.z)[0]
    digest = client.publish_reference(T, channels[:, 0], knots=(design.t, design.y, design.v,
                                                                design.a))
    status = client.wait_controller(digest, values={'law': 'lqr_feedforward',
                                                    'reference_rates': 'yes'})
    assert status['reference_rates'] == 'yes'
    rec = client.fly(timeout=60.0)
    ref = _offline(spec, channels)
    _check(rec, ref)
    # the feed-forward is in use: the flight differs from the same gains without it
    none = _offline('lqr_poles:p1=-20,p2=-200', channels)
    assert abs(ref.cost[0] - none.cost[0]) > 1.0


def _set(client, values: dict):
    """Set controller parameters in one atomic request; its result."""
    set_params = client.create_client(SetParametersAtomically,
                                      '/controller/set_parameters_atomically')
    client.spin_until(set_params.service_is_ready, 10.0, 'controller set_parameters')
    request = SetParametersAtomically.Request(
        parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
    return [client.call(set_params, request).result]


def test_law_change_is_refused_while_a_flight_runs(graph, client):
    # a 60 s lockstep flight: still running when the request arrives
    _start(graph, client, 'lqr_poles:p1=-20,p2=-200', ['-p', 'flight_duration:=60.0'])
    digest = client.publish_reference(T, MIN_JERK)
    client.wait_controller(digest, values={'law': 'lqr_poles'})
    flight_id = client.start_flight()
    # the controller is flying it: its commands of this flight are arriving
    client.spin_until(lambda: len(client._thrusts) > 10, 20.0, 'commands of the flight')
    result = _set(client, {'law': 'pid'})[0]
    assert not result.successful
    assert 'is running: law change between flights only' in result.reason, result.reason
    assert client.controller_status['law'] == 'lqr_poles'
    client.stop_flight()
    client.spin_until(lambda: client._event(interface.FLIGHT_END, flight_id) is not None,
                      20.0, 'flight_end')
    assert _set(client, {'law': 'pid'})[0].successful     # between flights: applied
    client.wait_controller(digest, values={'law': 'pid'})


def test_bad_law_parameters_are_refused_and_the_law_kept(graph, client):
    _start(graph, client, 'lqr_poles:p1=-20,p2=-200')
    digest = client.publish_reference(T, MIN_JERK)
    before = client.wait_controller(digest, values={'law': 'lqr_poles'})
    unknown = _set(client, {'law': 'nolaw'})[0]
    assert not unknown.successful and "unknown law 'nolaw'" in unknown.reason
    unstable = _set(client, {'law': 'pid', 'pid.kp': 1.0, 'pid.ki': 100.0, 'pid.kd': 0.01})[0]
    assert not unstable.successful and 'closed loop unstable, poles' in unstable.reason
    assert client.controller_status['controller_id'] == before['controller_id']
    rec = client.fly(timeout=60.0)
    _check(rec, _offline('lqr_poles:p1=-20,p2=-200', _altitude_only(MIN_JERK)))


def test_controller_refuses_a_bad_start_up_law_in_one_line(ros_domain):
    proc = subprocess.run([executable('altitude_lqr', 'controller'), '--ros-args', '-p',
                           'law:=nolaw'], capture_output=True, text=True, timeout=60,
                          env=ros_domain.env())
    assert proc.returncode == 2
    assert proc.stderr.strip().count('\n') == 0 and "unknown law 'nolaw'" in proc.stderr


def _hostile_paths() -> list[tuple[Path, str]]:
    """Paths that break the planner's contract, with the reason the controller must give."""
    now = time.time_ns()
    empty = Path()                      # a default Path: stamp 0, no poses (crashed before)
    other_frame = interface.reference_to_path(T, MIN_JERK)
    other_frame.header.frame_id = 'base_link'
    future = interface.reference_to_path(T, MIN_JERK, now + 10 * 365 * 86400 * 10**9)
    wall = interface.reference_to_path(T + now * 1e-9, MIN_JERK)
    return [(empty, "frame '' is not 'map'"), (other_frame, "frame 'base_link'"),
            (future, 's in the future'), (wall, 'simulation clock from 0')]


def test_paths_breaking_the_contract_are_refused_and_the_reference_kept(graph, client):
    _start(graph, client, 'lqr_poles:p1=-20,p2=-200')
    digest = client.publish_reference(T, MIN_JERK)
    client.wait_controller(digest)
    for n, (msg, reason) in enumerate(_hostile_paths(), start=1):
        client.publish_path(msg)
        status = client.wait_controller(digest, values={'references_rejected': n})
        assert reason in status['reference_rejection'], status['reference_rejection']
    graph.check_alive()
    _check(client.fly(timeout=60.0), _offline('lqr_poles:p1=-20,p2=-200',
                                              _altitude_only(MIN_JERK)))


def test_a_reference_published_during_a_flight_is_used_from_the_next_one(graph, client):
    _start(graph, client, 'lqr_poles:p1=-20,p2=-200', ['-p', 'flight_duration:=60.0'])
    first = client.publish_reference(T, MIN_JERK)
    client.wait_controller(first)
    flight_id = client.start_flight()
    client.spin_until(lambda: len(client._thrusts) > 10, 20.0, 'commands of the flight')
    second = client.publish_reference(T, 0.5 * MIN_JERK)
    client.wait_controller(first, values={'reference_pending': second})
    client.stop_flight()
    client.spin_until(lambda: client._event(interface.FLIGHT_END, flight_id) is not None,
                      20.0, 'flight_end')
    client.wait_controller(second, values={'reference_pending': 'none'})


def test_the_watchdog_names_a_dead_sim_at_once(graph, client):
    _start(graph, client, 'lqr_poles:p1=-20,p2=-200')
    client.watchdog = graph.check_alive
    graph.procs['sim'].kill()
    with pytest.raises(RuntimeError, match='process sim exited'):
        client.spin_until(lambda: False, 120.0, 'a flight that cannot come')
