"""Per-flight and per-controller analysis on offline flights (real simulator numbers)."""
import copy

from altitude_lqr.law_registry import law_from_spec, poles_spec
from analysis.paper.frontier import (
    CLOSED_LOOP_OPTIMAL,
    analyse_controller,
    flight_metrics,
    group_by_controller,
    knot_profile_from_samples,
)
from analysis.study import offline_study
import numpy as np
from pareto_planner.closed_loop_optimal import closed_loop_optimal
from pareto_planner.collocation import TrajectoryDesigner
import pytest

POLES = (-20.0, -200.0)
LAW = law_from_spec(poles_spec(*POLES))
MUS = [0.0, 1.0, 100.0, 1000.0, 2000.0, 1e4]


@pytest.fixture(scope='module')
def flown():
    settings = offline_study.StudySettings(controllers=(LAW.spec,))
    problem = settings.problem(LAW)
    designer = TrajectoryDesigner(problem)
    designs = designer.sweep(MUS) + [closed_loop_optimal(problem, LAW, designer=designer)]
    return designs, offline_study.fly_designs(designs, [LAW] * len(designs))


def test_actual_cost_and_error_match_an_independent_computation(flown):
    _, records = flown
    for rec in records:
        m = flight_metrics(rec)
        dt = 1e-3
        # x and q stay zero: the only acceleration is the altitude one, and with the thrust
        # held over each step it is exactly the velocity difference over the step
        assert np.max(np.abs(rec.state[:, [0, 2, 3, 5]])) == 0.0
        yddot = np.diff(rec.state[:, 4]) / dt
        assert m.actual_J == pytest.approx(dt * np.sum(yddot ** 2), rel=1e-9)
        err = rec.reference_z - rec.state[:, 1]
        assert m.actual_E == pytest.approx(np.trapezoid(err ** 2, dx=dt), rel=1e-12)
        assert m.problems == []
        assert m.steps == 1000


def test_design_metrics_recomputed_from_the_path(flown):
    designs, records = flown
    for design, rec in zip(designs, records, strict=True):
        m = flight_metrics(rec)
        assert m.J_design_path == pytest.approx(design.J, rel=1e-9)
        if design.kind != CLOSED_LOOP_OPTIMAL:
            assert m.E_design_path == pytest.approx(design.E, rel=1e-9)
        y, v, a = knot_profile_from_samples(rec.reference_t_ns * 1e-9, rec.reference_z, 60, 1.0)
        np.testing.assert_allclose(v, design.v, atol=1e-8)
        np.testing.assert_allclose(a, design.a, atol=1e-5)
        np.testing.assert_allclose(y, design.y, atol=1e-10)


def test_recorded_design_mismatch_is_flagged(flown):
    _, records = flown
    rec = copy.deepcopy(records[2])
    rec.design['J_design'] *= 1.01
    assert any('J_design mismatch' in p for p in flight_metrics(rec).problems)


def test_reference_from_another_flight_is_flagged(flown):
    _, records = flown
    rec = copy.deepcopy(records[2])
    rec.reference_z = records[3].reference_z.copy()
    problems = flight_metrics(rec).problems
    assert any('recorded thrust is not the controller law' in p for p in problems)


def test_controller_analysis(flown):
    _, records = flown
    c = analyse_controller([flight_metrics(r) for r in records])
    assert c.mus.tolist() == MUS
    assert c.optimal is not None and c.optimal.kind == CLOSED_LOOP_OPTIMAL
    costs = [f.actual_J for f in c.sweep]
    assert c.best.actual_J == min(costs)
    assert c.head.mu == 0.0
    # the paper's atypical neck: a compromise beats mu = 0 on actual cost
    assert c.best.mu > 0.0 and c.best.actual_J < c.head.actual_J
    assert c.spring.b == pytest.approx(c.head.actual_J / 2)
    assert c.spring.a == pytest.approx(c.head.actual_J - c.best.actual_J)
    # the closed-loop-optimal reference beats every weighted-sum design on actual cost
    assert c.optimal.actual_J < min(costs)
    # design front: J_design rises and E_design falls with mu (Eq. 23 trade-off)
    d = c.design_front
    assert np.all(np.diff(d[:, 0]) > 0) and np.all(np.diff(d[:, 1]) < 0)
    assert c.controller['gains']['k1'] == pytest.approx(0.54 * 20 * 200) and c.lam == -20.0


def test_grouping_orders_by_pole_speed(flown):
    _, records = flown
    m = [flight_metrics(r) for r in records]
    fast = copy.deepcopy(m[:2])
    faster = law_from_spec(poles_spec(-50.0, -500.0))
    for f in fast:
        f.controller = {**f.controller, 'controller_id': faster.controller_id,
                        'lambda': -50.0, 'params': dict(faster.values)}
    groups = group_by_controller(fast + m)
    assert [g[0].poles for g in groups] == [POLES, (-50.0, -500.0)]


def test_flight_without_steps_refused(flown):
    _, records = flown
    rec = copy.deepcopy(records[0])
    rec.thrust = rec.thrust[:0]
    with pytest.raises(ValueError, match='do not form a flight'):
        flight_metrics(rec)


def test_a_thrust_integrated_but_not_recorded_is_flagged(flown):
    # a second publisher's command, integrated by the sim, leaves states the recorded
    # thrusts do not explain
    _, records = flown
    rec = copy.deepcopy(records[2])
    rec.thrust[400] += 3.0
    problems = flight_metrics(rec).problems
    assert any('recorded states are not the plant stepped' in p and 'step 400' in p
               for p in problems), problems


def test_recorded_states_of_an_honest_flight_are_the_plant(flown):
    _, records = flown
    assert not any('not the plant' in p for r in records for p in flight_metrics(r).problems)
