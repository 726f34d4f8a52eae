"""Trajectory design of Eq. (23): constraints, KKT, the sweep, the continuum limit, bounds."""
import math

import casadi as ca
import numpy as np
from pareto_planner.collocation import Design, DesignProblem, TrajectoryDesigner
from pareto_planner.sweep import adaptive_sweep, default_mus
import pytest
from quad_sim.tracking import trapezoid_weights

from pareto_planner import estimators

MUS = [0.0, 1e-2, 1.0, 1e2, 1e4, 1e6]


@pytest.fixture(scope='module')
def designer():
    return TrajectoryDesigner(DesignProblem())


def _violation(d: Design, problem: DesignProblem) -> float:
    """Largest violation of every constraint of the spec, computed from the knots by hand."""
    h = problem.step
    lower, upper = problem.bounds()
    res = [d.y[1:] - d.y[:-1] - 0.5 * h * (d.v[1:] + d.v[:-1]),      # Eq. (27), y' = v
           d.v[1:] - d.v[:-1] - 0.5 * h * (d.a[1:] + d.a[:-1]),      # Eq. (27), v' = a
           [d.y[0], d.v[0], d.a[0], d.y[-1] - problem.target]]
    eq = max(np.max(np.abs(r)) for r in res)
    return max(eq, np.max(lower - d.y), np.max(d.y - upper))


@pytest.mark.parametrize('estimator', estimators.ESTIMATORS)
def test_every_constraint_holds_to_1e_9(estimator):
    problem = DesignProblem(estimator=estimator, lam=-30.0)
    designer = TrajectoryDesigner(problem)
    for mu in MUS:
        d = designer.solve(mu)
        assert d.status == 'optimal' and d.solver_path == 'reduced'
        assert _violation(d, problem) <= 1e-9
        # metrics by Eq. (31)/(32) on the knots and e from the estimator operator
        w = trapezoid_weights(problem.knots, problem.step)
        L = estimators.operator(estimator, problem.knots, problem.step, -30.0)
        np.testing.assert_allclose(d.e, L @ d.v, rtol=0, atol=1e-14)
        assert d.J == pytest.approx(w @ d.a ** 2, rel=1e-12)
        assert d.E == pytest.approx(w @ d.e ** 2, rel=1e-12)


def test_kkt_stationarity(designer):
    qp = designer.qp
    for mu in MUS:
        z = designer.solve(mu).z
        grad = qp.hessian(mu) @ z + qp.c_a + mu * qp.c_e
        lam = np.linalg.lstsq(qp.a_eq.T, -grad, rcond=None)[0]
        residual = np.max(np.abs(grad + qp.a_eq.T @ lam))
        assert residual <= 1e-9 * max(1.0, np.max(np.abs(grad))), (mu, residual)


def test_pencil_matches_a_direct_solve_of_the_kkt_system(designer):
    qp = designer.qp
    n, m = qp.a_eq.shape[1], qp.a_eq.shape[0]
    for mu in MUS:
        kkt = np.block([[qp.hessian(mu), qp.a_eq.T], [qp.a_eq, np.zeros((m, m))]])
        z = np.linalg.solve(kkt, np.concatenate([-(qp.c_a + mu * qp.c_e), qp.b_eq]))[:n]
        np.testing.assert_allclose(designer.solve(mu).z, z, rtol=0, atol=1e-9)


def test_sweep_equals_single_solves_and_the_front_is_monotone(designer):
    designs = adaptive_sweep(designer)
    mus = np.array([d.mu for d in designs])
    assert mus[0] == 0.0 and np.all(np.diff(mus) > 0.0)
    assert mus[1] <= 1e-2 and mus[-1] >= 1e6
    assert len(designs) > len(default_mus())          # densified
    j = np.array([d.J for d in designs])
    e = np.array([d.E for d in designs])
    assert np.all(np.diff(j) >= -1e-12 * j.max())
    assert np.all(np.diff(e) <= 1e-12 * e.max())
    assert j[-1] > 10 * j[0] and e[-1] < 0.9 * e[0]   # the front really bends
    for d in designs[::17]:
        single = designer.solve(d.mu)
        np.testing.assert_allclose(d.z, single.z, rtol=0, atol=1e-10)
        assert d.J == pytest.approx(single.J, rel=1e-10)


def test_mu_zero_tends_to_the_continuous_minimum_acceleration_trajectory():
    """Continuous limit of Eq. (23) at mu = 0 (calculus of variations, derived here).

    Minimise int_0^1 (y'')^2 dt with y(0) = y'(0) = 0, y(1) = 5, y'(1) free. The Euler-Lagrange
    equation is y'''' = 0 (y a cubic); the free end velocity gives the natural boundary
    condition y''(1) = 0. Hence y = 7.5 t^2 - 2.5 t^3, a = 15 (1 - t), J = 75. The pointwise
    condition a(0) = 0 does not constrain the L^2 problem (it costs a boundary layer of one
    segment in the discrete problem, J_N - 75 = O(h)), so it is not imposed in the limit.
    """
    t_fine = np.linspace(0.0, 1.0, 5)
    dj, dy = [], []
    for n in (30, 60, 120, 240):
        d = TrajectoryDesigner(DesignProblem(knots=n)).solve(0.0)
        assert d.y[-1] == pytest.approx(5.0, abs=1e-12)
        dj.append(d.J - 75.0)
        dy.append(np.max(np.abs(d.y - (7.5 * d.t ** 2 - 2.5 * d.t ** 3))))
        interior = d.t >= 0.1
        assert np.max(np.abs(d.a[interior] - 15.0 * (1.0 - d.t[interior]))) < 100.0 / n
    rates_j = [math.log2(dj[i] / dj[i + 1]) for i in range(3)]
    rates_y = [math.log2(dy[i] / dy[i + 1]) for i in range(3)]
    assert all(0.9 < r < 1.1 for r in rates_j + rates_y), (dj, dy)
    assert dj[-1] < 0.5 and dy[-1] < 0.01
    assert t_fine.size == 5


def _independent_qp(problem: DesignProblem, mu: float) -> np.ndarray:
    """The same design problem written from the spec, solved by casadi's qpOASES plugin."""
    n, h = problem.knots, problem.step
    y, v, a = (ca.SX.sym(s, n + 1) for s in 'yva')
    w = trapezoid_weights(n, h)
    e = ca.mtimes(ca.DM(estimators.operator(problem.estimator, n, h, problem.lam)), v)
    obj = ca.dot(ca.DM(w), a * a) + mu * ca.dot(ca.DM(w), e * e)
    cons = ca.vertcat(y[1:] - y[:-1] - h / 2 * (v[1:] + v[:-1]),
                      v[1:] - v[:-1] - h / 2 * (a[1:] + a[:-1]), y[0], v[0], a[0],
                      y[n] - problem.target)
    lower, upper = problem.bounds()
    solver = ca.qpsol('ref', 'qpoases', {'x': ca.vertcat(y, v, a), 'f': obj, 'g': cons},
                      {'printLevel': 'none', 'error_on_fail': True})
    inf = np.full(2 * (n + 1), np.inf)
    sol = solver(lbx=np.concatenate([lower, -inf]), ubx=np.concatenate([upper, inf]),
                 lbg=0.0, ubg=0.0)
    return np.array(sol['x']).ravel()


def test_an_active_interior_bound_equals_an_independent_qp_solver():
    t = np.arange(61) / 60
    upper = np.where(t <= 0.6, 2.0, 5.0)          # the unbounded answer has y(0.6) ~ 2.2
    problem = DesignProblem(upper=upper)
    designer = TrajectoryDesigner(problem)
    free = TrajectoryDesigner(DesignProblem()).solve(10.0)
    assert np.max(free.y - upper) > 0.05           # the bound really binds
    d = designer.solve(10.0)
    assert d.solver_path.startswith('qp:') and d.status.startswith('optimal')
    assert _violation(d, problem) <= 1e-9
    assert np.sum(np.abs(d.y - upper) < 1e-9) >= 1
    np.testing.assert_allclose(d.z, _independent_qp(problem, 10.0), rtol=0, atol=1e-8)
    # KKT with the active bounds: multipliers of the upper bounds are >= 0
    qp = designer.qp
    active = np.flatnonzero((np.abs(d.y - upper) < 1e-9) & (t > 0) & (t < 1))
    rows = np.vstack([qp.a_eq, np.eye(qp.a_eq.shape[1])[active]])
    grad = qp.hessian(10.0) @ d.z + qp.c_a + 10.0 * qp.c_e
    mult = np.linalg.lstsq(rows.T, -grad, rcond=None)[0]
    assert np.max(np.abs(grad + rows.T @ mult)) <= 1e-8 * np.max(np.abs(grad))
    assert np.all(mult[qp.a_eq.shape[0]:] >= -1e-9)
    # the sweep takes the same path where the bound binds
    swept = designer.sweep([10.0, 1e3])
    np.testing.assert_allclose(swept[0].z, d.z, rtol=0, atol=1e-9)
    assert all(_violation(s, problem) <= 1e-9 for s in swept)


@pytest.mark.parametrize('kwargs, word', [
    ({'knots': 1}, 'knots'), ({'knots': 2.5}, 'knots'), ({'horizon': 0.0}, 'horizon'),
    ({'horizon': float('nan')}, 'horizon'), ({'target': 6.0}, 'target'),
    ({'target': -1.0}, 'target'), ({'estimator': 'eq31'}, 'unknown estimator'),
    ({'lam': 0.0}, 'lambda'), ({'lam': float('inf')}, 'lam'),
    ({'lower': 1.0}, 'start'), ({'upper': np.ones(7)}, 'one value per knot'),
    ({'lower': 3.0, 'upper': 2.0}, 'exceeds')])
def test_bad_problems_are_refused(kwargs, word):
    with pytest.raises(ValueError, match=word):
        DesignProblem(**kwargs)


@pytest.mark.parametrize('mu', [-1.0, float('nan'), float('inf'), '1'])
def test_bad_mu_is_refused(designer, mu):
    with pytest.raises(ValueError, match='mu'):
        designer.solve(mu)
    with pytest.raises(ValueError, match='mu'):
        designer.sweep([1.0, mu])


def test_adaptive_sweep_respects_its_budget_and_refuses_bad_settings(designer):
    designs = adaptive_sweep(designer, max_points=50)
    assert len(designs) == 50
    with pytest.raises(ValueError, match='max_points'):
        adaptive_sweep(designer, max_points=1)
    with pytest.raises(ValueError, match='max_gap'):
        adaptive_sweep(designer, max_gap=float('nan'))
    with pytest.raises(ValueError, match='low < high'):
        default_mus(10, low=1.0, high=0.5)
