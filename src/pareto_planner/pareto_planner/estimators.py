"""Dynamic state error estimators, Eqs. (24), (28)-(31), as linear operators e = L @ v.

Each operator maps the knot velocities ``v_0..v_N`` (equal steps ``h``) to the estimated error
``e(t_0)..e(t_N)``. Exponentials are always formed as ``exp(lambda * (t_k - t_i))`` with
``t_k >= t_i`` (a number in (0, 1]), never as ``exp(lambda t_k) * exp(-lambda t_i)``, which
overflows for fast poles.
"""
import numpy as np

ESTIMATORS = ('eq29', 'eq30', 'eq24')


def _lag_decay(n_intervals: int, h: float, lam: float, shift: int = 0) -> np.ndarray:
    """Lower-triangular ``exp(lambda*h*(k - i + shift))`` for i <= k, zero above the diagonal."""
    k = np.arange(n_intervals + 1)
    lag = k[:, None] - k[None, :]
    lower = lag >= 0
    return np.where(lower, np.exp(lam * h * (np.where(lower, lag, 0) + shift)), 0.0)


def _check(n_intervals: int, h: float, lam: float) -> None:
    if int(n_intervals) != n_intervals or n_intervals < 1:
        raise ValueError(f'estimator needs an integer number of intervals >= 1, got {n_intervals}')
    if not (np.isfinite(h) and h > 0.0):
        raise ValueError(f'estimator step h must be finite and > 0, got {h!r}')
    if not (np.isfinite(lam) and lam < 0.0):
        raise ValueError(f'eigenvalue lambda must be finite and < 0, got {lam!r}')


def eq29(n_intervals: int, h: float, lam: float) -> np.ndarray:
    """Eq. (29), ``e(t_k) = int_0^t_k v(s) exp(lambda (t_k - s)) ds``, trapezoid (Eq. 31).

    Row k applies the trapezoid weights ``h*[1/2, 1, ..., 1, 1/2]`` over knots 0..k; e_0 = 0.
    """
    _check(n_intervals, h, lam)
    op = h * _lag_decay(n_intervals, h, lam)
    op[:, 0] *= 0.5
    diag = np.arange(1, n_intervals + 1)
    op[diag, diag] *= 0.5
    op[0, 0] = 0.0
    return op


def eq30(n_intervals: int, h: float, lam: float) -> np.ndarray:
    """Eq. (30), ``e(t_k) = h * sum_{i=1..k} v_i exp(lambda (t_k - t_i))`` (right-point rule)."""
    _check(n_intervals, h, lam)
    op = h * _lag_decay(n_intervals, h, lam)
    op[:, 0] = 0.0
    return op


def eq24(n_intervals: int, h: float, lam: float) -> np.ndarray:
    """Eq. (24) with Eq. (28): ``e(t_k) = h sum_{i=1..k} v_i (1-p)^(k+1-i)``, 1-p = e^(lam h)."""
    _check(n_intervals, h, lam)
    op = h * _lag_decay(n_intervals, h, lam, shift=1)
    op[:, 0] = 0.0
    return op


def operator(name: str, n_intervals: int, h: float, lam: float) -> np.ndarray:
    """Return the (N+1)x(N+1) operator of estimator ``name`` ('eq29', 'eq30' or 'eq24')."""
    table = {'eq29': eq29, 'eq30': eq30, 'eq24': eq24}
    if name not in table:
        raise ValueError(f'unknown estimator {name!r}; choose one of {", ".join(ESTIMATORS)}')
    return table[name](n_intervals, h, lam)
