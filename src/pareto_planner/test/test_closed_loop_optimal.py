"""Closed-loop-optimal reference: it beats every weighted-sum design on the flown cost."""
from altitude_lqr.control_laws import rotor_thrusts
from altitude_lqr.gains import gains_from_poles
from altitude_lqr.law_registry import law_from_spec
import numpy as np
from pareto_planner.closed_loop_optimal import (
    ClosedLoopResponse,
    basis_references,
    closed_loop_optimal,
    closed_loop_quadratic,
    closed_loop_response,
)
from pareto_planner.collocation import DesignProblem, TrajectoryDesigner
from pareto_planner.reference import reference_samples
from pareto_planner.sweep import adaptive_sweep
import pytest

from quad_sim import closed_loop


def _fly(designs, poles):
    gains = gains_from_poles(*poles)
    refs = np.array([reference_samples(d)[1] for d in designs])
    return closed_loop.simulate(refs, lambda s, r: rotor_thrusts(s, r, gains))


@pytest.mark.parametrize('poles', [(-20.0, -200.0), (-50.0, -500.0)])
def test_closed_loop_optimal_beats_every_weighted_sum_design(poles):
    problem = DesignProblem(lam=max(poles))
    designer = TrajectoryDesigner(problem)
    sweep = adaptive_sweep(designer, max_points=80)
    best = closed_loop_optimal(problem, poles, designer=designer)
    assert best.kind == 'closed_loop_optimal' and best.mu is None
    assert best.status == 'optimal'
    flown = _fly(sweep + [best], poles)
    cost = flown.cost
    assert np.all(cost[-1] < cost[:-1]), (cost[-1], cost[:-1].min())
    assert abs(best.y[-1] - 5.0) < 1e-9 and best.y.min() >= -1e-9 and best.y.max() <= 5 + 1e-9


def test_the_quadratic_is_the_flown_cost_and_error():
    poles, weight = (-20.0, -200.0), 3e3
    problem = DesignProblem()
    designs = TrajectoryDesigner(problem).sweep([0.0, 1e3, 1e6])
    h, c, r = closed_loop_quadratic(problem, poles, weight)
    flown = _fly(designs, poles)
    for d, cost, err in zip(designs, flown.cost, flown.error, strict=True):
        assert 0.5 * d.z @ h @ d.z + c @ d.z + r == pytest.approx(cost + weight * err, rel=1e-9)


def test_error_weighted_closed_loop_optimum_beats_the_sweep_on_its_objective():
    poles, weight = (-20.0, -200.0), 1e3
    problem = DesignProblem()
    designer = TrajectoryDesigner(problem)
    sweep = designer.sweep(np.concatenate([[0.0], np.logspace(-2, 6, 30)]))
    best = closed_loop_optimal(problem, poles, error_weight=weight, designer=designer)
    assert best.mu == weight
    flown = _fly(sweep + [best], poles)
    objective = flown.cost + weight * flown.error
    assert np.all(objective[-1] < objective[:-1])


@pytest.mark.parametrize('weight', [-1.0, float('nan')])
def test_bad_error_weight_is_refused(weight):
    with pytest.raises(ValueError, match='error_weight'):
        closed_loop_optimal(DesignProblem(), (-20.0, -200.0), error_weight=weight)


def test_bad_poles_are_refused():
    with pytest.raises(ValueError, match='p2=3 is out of range'):
        closed_loop_optimal(DesignProblem(), (-20.0, 3.0))


def test_a_law_not_linear_in_the_reference_is_refused():
    law = law_from_spec('pid:kp=2160,ki=500,kd=118.8,i_limit=0.01')
    with pytest.raises(ValueError, match='not linear in the reference'):
        closed_loop_optimal(DesignProblem(), law)


@pytest.mark.parametrize('poles', [(-10.0, -100.0), (-50.0, -500.0)])
def test_superposed_response_equals_direct_flights(poles):
    problem = DesignProblem(lam=max(poles))
    designs = TrajectoryDesigner(problem).sweep([0.0, 1e-1, 1e2, 2e3, 1e5, 1e6])
    response = closed_loop_response(problem, poles)
    flown = _fly(designs, poles)
    z = np.stack([d.z for d in designs])
    np.testing.assert_allclose(response.cost(z), flown.cost, rtol=1e-12)
    np.testing.assert_allclose(response.accelerations(z[2]), flown.acc[2], rtol=0, atol=1e-10)
    np.testing.assert_allclose(response.altitude(z), flown.state[..., 1], rtol=0, atol=1e-12)
    # the basis covers exactly the knot variables the samples depend on (y and v, not a)
    assert response.basis.columns.size == 2 * (problem.knots + 1)
    # around a directly flown design the superposition keeps a direct flight's round-off
    near = TrajectoryDesigner(problem).sweep(designs[3].mu * (1.0 + np.array([-1e-3, 1e-3])))
    rebased = response.rebased(designs[3].z, flown.acc[3], flown.state[3])
    direct = _fly(near, poles)
    np.testing.assert_allclose(rebased.cost(np.stack([d.z for d in near])), direct.cost,
                               rtol=2e-14)
    # the quadratic (closed-loop optimum) does not depend on the base
    for a, b in zip(rebased.quadratic(1e3), response.quadratic(1e3), strict=True):
        assert np.array_equal(a, b)


def test_response_refuses_flights_that_leave_level_flight():
    problem = DesignProblem()
    basis = basis_references(problem)
    gains = gains_from_poles(-20.0, -200.0)
    x0 = np.zeros(6)
    x0[2] = 0.01     # tilted start: the closed loop is no longer linear in the reference
    flown = closed_loop.simulate(basis.references[..., 0],
                                 lambda s, r: rotor_thrusts(s, r, gains), x0=x0)
    with pytest.raises(ValueError, match='not linear in the reference'):
        ClosedLoopResponse.from_flights(basis, flown.acc, flown.state, flown.dt)
