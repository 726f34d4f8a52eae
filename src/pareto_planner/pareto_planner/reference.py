"""The reference handed to the controller: the design evaluated consistently with Eq. (27).

Trapezoidal collocation makes the velocity linear between knots, so the position is quadratic
between knots: on [t_k, t_k+1] with tau = t - t_k,
``y(t) = y_k + v_k tau + (v_k+1 - v_k) tau^2 / (2h)``, which reproduces y_k+1 by Eq. (27).
The samples are linear in the knot variables z = [y; v; a]: ``samples = S @ z``.
"""
import functools
import math

from altitude_lqr.reference import rate_interpolation
import numpy as np

from pareto_planner.collocation import Design, DesignProblem


def sample_times(horizon: float, rate_hz: float) -> np.ndarray:
    """Sample times t_k = k*(1/rate), k = 0..K with K = floor(T*rate) (T included if on grid)."""
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValueError(f'sample rate must be finite and > 0, got {rate_hz!r}')
    count = int(math.floor(horizon * rate_hz + 1e-9))
    if count < 1:
        raise ValueError(f'sample rate {rate_hz!r} Hz gives fewer than two samples over '
                         f'T = {horizon!r} s')
    return np.arange(count + 1) * (1.0 / rate_hz)


@functools.lru_cache(maxsize=32)
def _matrices(knots: int, horizon: float, rate_hz: float) -> tuple[np.ndarray, ...]:
    """(t, S, Wv, Wa) of a problem's samples, read-only, built once per (N, T, rate)."""
    t = sample_times(horizon, rate_hz)
    h = horizon / knots
    out = (t, interpolation_matrix(t, knots, h)) + rate_interpolation(t, knots, h)
    for a in out:
        a.flags.writeable = False
    return out


def sample_matrix(problem: DesignProblem, rate_hz: float = 1000.0
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Return sample times t and the matrix S with ``reference(t) = S @ [y; v; a]``."""
    t, s, _, _ = _matrices(problem.knots, problem.horizon, float(rate_hz))
    return t, s


def interpolation_matrix(t: np.ndarray, knots: int, h: float) -> np.ndarray:
    """Matrix S with ``y(t) = S @ [y; v; a]`` at the times t (quadratic between knots)."""
    t = np.asarray(t, dtype=float)
    n = int(knots)
    n1 = n + 1
    # segment of each sample; a sample on a knot (to round-off) takes the knot value itself
    seg = np.clip(np.floor(t / h + 1e-9).astype(int), 0, n)
    tau = np.maximum(t - seg * h, 0.0)
    tau[seg == n] = 0.0
    rows = np.arange(t.size)
    s = np.zeros((t.size, 3 * n1))
    quad = tau * tau / (2.0 * h)
    s[rows, seg] = 1.0
    s[rows, n1 + seg] = tau - quad
    inner = seg < n
    s[rows[inner], n1 + seg[inner] + 1] = quad[inner]
    return s


def reference_samples(design: Design, rate_hz: float = 1000.0) -> tuple[np.ndarray, np.ndarray]:
    """The design's altitude at t = 0, 1/rate, ..., T (1001 samples at 1 kHz for T = 1 s)."""
    t, s = sample_matrix(design.problem, rate_hz)
    return t, s @ design.z


def rate_matrices(problem: DesignProblem, rate_hz: float = 1000.0
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Matrices (Sv, Sa) with v_ref(t) = Sv @ z and a_ref(t) = Sa @ z at the sample times.

    The derivatives of the piecewise-quadratic reference (velocity linear, acceleration
    constant between knots), as the controller node computes them from the published knots
    (:func:`altitude_lqr.reference.rate_interpolation`).
    """
    t, _, wv, wa = _matrices(problem.knots, problem.horizon, float(rate_hz))
    n1 = problem.knots + 1
    sv = np.zeros((t.size, 3 * n1))
    sa = np.zeros((t.size, 3 * n1))
    sv[:, n1:2 * n1] = wv
    sa[:, n1:2 * n1] = wa
    return sv, sa


def channel_samples(problem: DesignProblem, z: np.ndarray, rate_hz: float = 1000.0
                    ) -> np.ndarray:
    """Samples (r, v_ref, a_ref) of the designs of knots z (B, n) of one problem: (B, K+1, 3)."""
    _, s, wv, wa = _matrices(problem.knots, problem.horizon, float(rate_hz))
    z = np.atleast_2d(np.asarray(z, dtype=float))
    n1 = problem.knots + 1
    v = z[:, n1:2 * n1]            # the rates depend on the knot velocities only
    return np.stack([z @ s.T, v @ wv.T, v @ wa.T], axis=-1)
