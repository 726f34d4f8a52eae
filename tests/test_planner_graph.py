"""System test of the installed ``planner``: latched Path for late joiners, re-plans, refusals."""
import time

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Path
import numpy as np
from pareto_planner.collocation import DesignProblem, TrajectoryDesigner
from pareto_planner.reference import reference_samples
import pytest
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from quad_sim import interface


class Probe:
    """A late-joining subscriber of the planner's latched topics, and a parameter client."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('planner_probe', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.paths, self.metrics = [], []
        self.set_client = self.node.create_client(SetParameters, '/planner/set_parameters')

    def subscribe(self):
        self.node.create_subscription(Path, interface.REFERENCE_TOPIC, self.paths.append,
                                      interface.LATCHED_QOS)
        self.node.create_subscription(DiagnosticStatus, interface.DESIGN_METRICS_TOPIC,
                                      self.metrics.append, interface.LATCHED_QOS)

    def spin_until(self, condition, timeout=20.0):
        deadline = time.monotonic() + timeout
        while not condition() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        return condition()

    def set_parameters(self, **values):
        assert self.set_client.wait_for_service(timeout_sec=10.0)
        request = SetParameters.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        future = self.set_client.call_async(request)
        assert self.spin_until(future.done, 10.0)
        return future.result().results

    def close(self):
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def probe(ros_domain):
    p = Probe()
    yield p
    p.close()


def _metrics(msg):
    return interface.key_values(msg)


def _check_path_equals_core(path, metrics, design, frame='map'):
    t, z = reference_samples(design, 1000.0)
    t_ns, alt = interface.path_to_reference(path)
    assert len(path.poses) == 1001 and path.header.frame_id == frame
    assert np.array_equal(t_ns, [interface.step_ns(k) for k in range(1001)])
    np.testing.assert_allclose(alt, z, rtol=0, atol=1e-12)
    assert metrics['reference_digest'] == interface.path_digest(path)
    assert float(metrics['J_design']) == pytest.approx(design.J, rel=1e-12)
    assert float(metrics['E_design']) == pytest.approx(design.E, rel=1e-12)


def _planner_with_first_plan(graph, probe) -> dict:
    """Start the planner (mu = 10); subscribe only after its first plan; that plan's metrics."""
    graph.start('planner', 'pareto_planner', 'planner', ros_args=['-p', 'mu:=10.0'])
    # join late: only after the planner has published its first plan
    deadline = time.monotonic() + 30.0
    while 'plan 1:' not in graph.log('planner') and time.monotonic() < deadline:
        graph.check_alive()
        time.sleep(0.1)
    assert 'plan 1:' in graph.log('planner'), graph.log('planner')
    probe.subscribe()
    assert probe.spin_until(lambda: probe.paths and probe.metrics), graph.log('planner')
    return _metrics(probe.metrics[-1])


def test_a_late_joiner_gets_the_latched_plan(graph, probe):
    first = _planner_with_first_plan(graph, probe)
    # the latched sample only: a late joiner may see that one sample delivered more than
    # once by Fast DDS (seen under load), never an older or another plan
    assert len({interface.path_digest(p) for p in probe.paths}) == 1
    assert {_metrics(m)['plan_id'] for m in probe.metrics} == {'1'}
    assert first['plan_id'] == '1' and first['status'] == 'optimal'
    assert first['solver_path'] == 'reduced' and first['lambda'] == '-20.0'
    core = TrajectoryDesigner(DesignProblem()).solve(10.0)
    _check_path_equals_core(probe.paths[-1], first, core)


def test_one_call_of_several_parameters_makes_one_plan(graph, probe):
    first = _planner_with_first_plan(graph, probe)
    results = probe.set_parameters(mu=1000.0, estimator='eq30', frame_id='odom')
    assert all(r.successful for r in results), results
    assert probe.spin_until(lambda: _metrics(probe.metrics[-1])['plan_id'] == '2')
    assert probe.spin_until(lambda: len(probe.paths) >= 2)
    second = _metrics(probe.metrics[-1])
    assert second['plan_id'] == '2' and second['estimator'] == 'eq30'
    assert second['reference_digest'] != first['reference_digest']
    core2 = TrajectoryDesigner(DesignProblem(estimator='eq30')).solve(1000.0)
    _check_path_equals_core(probe.paths[-1], second, core2, frame='odom')
    # the next accepted change is plan 3: the call above made exactly one plan
    assert probe.set_parameters(mu=10.0)[0].successful
    assert probe.spin_until(lambda: _metrics(probe.metrics[-1])['plan_id'] == '3')


def test_bad_values_are_refused_with_a_reason_and_make_no_plan(graph, probe):
    _planner_with_first_plan(graph, probe)
    for name, value, word in (('mu', -1.0, 'mu'),
                              ('controller', 'lqr_poles:p1=-20,p2=5', 'p2=5 is out of range'),
                              ('controller', 'nolaw:x=1', 'unknown law'),
                              ('estimator', 'eq99', 'unknown estimator'),
                              ('knots', 1, 'knots'), ('target', 7.0, 'target'),
                              ('design', 'best', 'unknown design'), ('lambda', 3.0, 'lambda')):
        result = probe.set_parameters(**{name: value})[0]
        assert not result.successful, name
        assert word in result.reason, (name, result.reason)
    # the next accepted change is plan 2: no refused value made a plan
    assert probe.set_parameters(mu=20.0)[0].successful
    assert probe.spin_until(lambda: _metrics(probe.metrics[-1])['plan_id'] == '2')
    assert _metrics(probe.metrics[-1])['mu'] == '20.0'
    graph.check_alive()


def test_the_closed_loop_optimal_design_through_the_node(graph, probe):
    _planner_with_first_plan(graph, probe)
    assert probe.set_parameters(design='closed_loop_optimal')[0].successful
    assert probe.spin_until(lambda: _metrics(probe.metrics[-1])['plan_id'] == '2')
    second = _metrics(probe.metrics[-1])
    assert second['design'] == 'closed_loop_optimal' and second['status'] == 'optimal'
    assert probe.spin_until(
        lambda: interface.path_digest(probe.paths[-1]) == second['reference_digest'])
    graph.check_alive()
    assert graph.stop()['planner'] == 0
