"""The altitude reference the controller tracks: samples r(t_k) of Eq. (13)'s ``reference``.

The reference arrives as samples (t_i in integer ns, z_i); the controller needs r at each
state's stamp: the sample itself when the stamp matches one exactly (the study: the Path is
sampled at the controller's 1 kHz), linear interpolation between samples otherwise, the first
sample before the start and the last sample held after the end. Laws with feed-forward also
need the reference's velocity and acceleration: with trapezoidal collocation (Eq. 27) the
velocity is linear and the acceleration constant between knots (:func:`rate_interpolation`).
"""
import numpy as np


def rate_interpolation(t: np.ndarray, knots: int, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Matrices (Wv, Wa) with v_ref(t) = Wv @ v and a_ref(t) = Wa @ v for knot velocities v.

    On segment k (t_k <= t < t_k+1, the last segment also holding t = T and after) the
    velocity is ``v_k + (v_k+1 - v_k) tau / h`` and the acceleration ``(v_k+1 - v_k) / h``,
    the derivatives of the piecewise-quadratic position the Path samples.
    """
    t = np.asarray(t, dtype=float)
    n = int(knots)
    seg = np.clip(np.floor(t / h + 1e-9).astype(int), 0, n - 1)
    frac = np.clip((t - seg * h) / h, 0.0, None)
    rows = np.arange(t.size)
    wv = np.zeros((t.size, n + 1))
    wa = np.zeros((t.size, n + 1))
    wv[rows, seg] = 1.0 - frac
    wv[rows, seg + 1] += frac
    wa[rows, seg] = -1.0 / h
    wa[rows, seg + 1] = 1.0 / h
    return wv, wa


class ReferenceSamples:
    """Reference samples (altitude, and optionally velocity and acceleration) with lookup."""

    def __init__(self, t_ns: np.ndarray, z: np.ndarray, v: np.ndarray | None = None,
                 a: np.ndarray | None = None) -> None:
        t_ns = np.asarray(t_ns, dtype=np.int64)
        z = np.asarray(z, dtype=float)
        if t_ns.ndim != 1 or t_ns.shape != z.shape or t_ns.size < 1:
            raise ValueError(f'reference needs matching 1-D stamps and altitudes, got shapes '
                             f'{t_ns.shape} and {z.shape}')
        if np.any(np.diff(t_ns) <= 0):
            raise ValueError('reference stamps are not strictly increasing')
        if not np.all(np.isfinite(z)):
            raise ValueError('reference contains NaN or infinite altitudes')
        self.t_ns = t_ns
        self.z = z
        self._t = t_ns.astype(float)
        self.has_rates = v is not None and a is not None
        self.v = np.zeros_like(z) if v is None else np.asarray(v, dtype=float)
        self.a = np.zeros_like(z) if a is None else np.asarray(a, dtype=float)
        if self.v.shape != z.shape or self.a.shape != z.shape:
            raise ValueError(f'reference velocity/acceleration need {z.size} samples, got '
                             f'{self.v.shape} and {self.a.shape}')
        if not (np.all(np.isfinite(self.v)) and np.all(np.isfinite(self.a))):
            raise ValueError('reference velocity or acceleration is NaN or infinite')
        self._index = {t: i for i, t in enumerate(t_ns.tolist())}
        self._z, self._v, self._a = z.tolist(), self.v.tolist(), self.a.tolist()

    def __len__(self) -> int:
        return self.t_ns.size

    def sample(self, stamp_ns: int) -> float:
        """Reference altitude at ``stamp_ns``: exact sample, else linear interpolation/hold."""
        i = self._index.get(stamp_ns)
        if i is not None:
            return self._z[i]
        return float(np.interp(float(stamp_ns), self._t, self.z))

    def sample_all(self, stamp_ns: int) -> tuple[float, float, float]:
        """(r, v_ref, a_ref) at ``stamp_ns``: the exact sample, else interpolated/held."""
        i = self._index.get(stamp_ns)
        if i is not None:
            return self._z[i], self._v[i], self._a[i]
        t = float(stamp_ns)
        return (float(np.interp(t, self._t, self.z)), float(np.interp(t, self._t, self.v)),
                float(np.interp(t, self._t, self.a)))

    def sample_many(self, stamps_ns: np.ndarray) -> tuple[np.ndarray, bool]:
        """:meth:`sample` at many stamps; also whether every stamp matched a sample exactly."""
        stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
        idx = np.clip(np.searchsorted(self.t_ns, stamps_ns), 0, self.t_ns.size - 1)
        if np.array_equal(self.t_ns[idx], stamps_ns):
            return self.z[idx], True
        return np.interp(stamps_ns.astype(float), self._t, self.z), False

    def sample_all_many(self, stamps_ns: np.ndarray) -> tuple[np.ndarray, bool]:
        """:meth:`sample_all` at many stamps, (S, 3); also whether every stamp matched exactly."""
        stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
        idx = np.clip(np.searchsorted(self.t_ns, stamps_ns), 0, self.t_ns.size - 1)
        channels = np.stack([self.z, self.v, self.a], axis=-1)
        if np.array_equal(self.t_ns[idx], stamps_ns):
            return channels[idx], True
        t = stamps_ns.astype(float)
        return np.stack([np.interp(t, self._t, c) for c in channels.T], axis=-1), False


def reference_with_rates(t_ns: np.ndarray, z: np.ndarray, knot_t: np.ndarray,
                         knot_v: np.ndarray) -> ReferenceSamples:
    """Reference samples with v_ref, a_ref at the sample stamps from the knots (Eq. 27)."""
    knot_t = np.asarray(knot_t, dtype=float)
    n = knot_t.size - 1
    if n < 2 or knot_t[-1] <= 0.0:
        raise ValueError(f'reference rates need at least 3 knots over a positive horizon, got '
                         f'{knot_t.size} knots')
    wv, wa = rate_interpolation(np.asarray(t_ns, dtype=float) * 1e-9, n, knot_t[-1] / n)
    v = np.asarray(knot_v, dtype=float)
    return ReferenceSamples(t_ns, z, wv @ v, wa @ v)
