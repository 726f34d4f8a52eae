"""Estimators of Eqs. (24), (29), (30): convergence, the first-order error ODE, no overflow."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pareto_planner import estimators

LAM = -20.0


def _velocity(t):
    return np.sin(3.0 * t) + 0.5 * t * t


def _ode_error(t_eval, lam=LAM):
    """Reference: e' = lambda e + v, e(0) = 0, by scipy's DOP853 at tight tolerance."""
    sol = solve_ivp(lambda t, e: lam * e + _velocity(t), (0.0, 1.0), [0.0], method='DOP853',
                    rtol=1e-12, atol=1e-14, t_eval=t_eval)
    return sol.y[0]


def _op(name, n):
    return estimators.operator(name, n, 1.0 / n, LAM)


def test_eq29_solves_the_first_order_error_ode_to_second_order():
    errors = []
    for n in (60, 240, 960):
        t = np.arange(n + 1) / n
        e = _op('eq29', n) @ _velocity(t)
        errors.append(np.max(np.abs(e - _ode_error(t))))
    assert errors[0] < 1e-3 and errors[-1] < 5e-6
    rates = [math.log(errors[i] / errors[i + 1], 4) for i in range(2)]
    assert all(1.9 < r < 2.1 for r in rates), (errors, rates)


@pytest.mark.parametrize('name', ['eq30', 'eq24'])
def test_eq30_and_eq24_approach_eq29_at_first_order(name):
    diffs = []
    for n in (60, 240, 960):
        t = np.arange(n + 1) / n
        v = _velocity(t)
        diffs.append(np.max(np.abs(_op(name, n) @ v - _op('eq29', n) @ v)))
    rates = [math.log(diffs[i] / diffs[i + 1], 4) for i in range(2)]
    # first-order quadrature differences: each fourfold refinement divides them by ~4
    assert all(0.9 < r < 1.1 for r in rates), (name, diffs, rates)
    assert diffs[-1] < 2e-3


def test_eq24_is_eq30_delayed_by_one_decay_factor():
    n, h = 60, 1.0 / 60
    np.testing.assert_allclose(_op('eq24', n), math.exp(LAM * h) * _op('eq30', n), rtol=1e-13)


def test_entries_by_hand():
    n, h, lam = 4, 0.25, -2.0
    L29, L30 = estimators.eq29(n, h, lam), estimators.eq30(n, h, lam)
    # e(t_2) of Eq. (29) by the trapezoid rule over knots 0..2
    assert L29[2, 0] == pytest.approx(h * 0.5 * math.exp(lam * 0.5), rel=1e-15)
    assert L29[2, 1] == pytest.approx(h * math.exp(lam * 0.25), rel=1e-15)
    assert L29[2, 2] == pytest.approx(h * 0.5, rel=1e-15)
    assert L30[3, 1] == pytest.approx(h * math.exp(lam * 0.5), rel=1e-15)
    assert np.all(L29[0] == 0.0) and np.all(np.triu(L29, 1) == 0.0)


def test_fast_poles_do_not_overflow():
    for name in estimators.ESTIMATORS:
        op = estimators.operator(name, 960, 1.0 / 960, -5000.0)
        assert np.all(np.isfinite(op))
        assert op.max() <= 1.0 / 960


@pytest.mark.parametrize('args, word', [(('eq31', 60, 0.1, -1.0), 'unknown estimator'),
                                        (('eq29', 0, 0.1, -1.0), 'intervals'),
                                        (('eq29', 60, 0.0, -1.0), 'step'),
                                        (('eq29', 60, 0.1, 0.0), 'lambda'),
                                        (('eq30', 60, 0.1, float('nan')), 'lambda')])
def test_bad_estimator_inputs_are_refused(args, word):
    with pytest.raises(ValueError, match=word):
        estimators.operator(*args)
