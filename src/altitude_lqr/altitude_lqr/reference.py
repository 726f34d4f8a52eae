"""The altitude reference the controller tracks: samples r(t_k) of Eq. (13)'s ``reference``.

The reference arrives as samples (t_i in integer ns, z_i); the controller needs r at each
state's stamp: the sample itself when the stamp matches one exactly (the study: the Path is
sampled at the controller's 1 kHz), linear interpolation between samples otherwise, the first
sample before the start and the last sample held after the end.
"""
import numpy as np


class ReferenceSamples:
    """Reference altitude samples with exact-stamp lookup and linear interpolation."""

    def __init__(self, t_ns: np.ndarray, z: np.ndarray) -> None:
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
        self._exact = dict(zip(t_ns.tolist(), z.tolist(), strict=True))
        self._t = t_ns.astype(float)

    def __len__(self) -> int:
        return self.t_ns.size

    def sample(self, stamp_ns: int) -> float:
        """Reference altitude at ``stamp_ns``: exact sample, else linear interpolation/hold."""
        value = self._exact.get(stamp_ns)
        if value is not None:
            return value
        return float(np.interp(float(stamp_ns), self._t, self.z))

    def sample_many(self, stamps_ns: np.ndarray) -> tuple[np.ndarray, bool]:
        """:meth:`sample` at many stamps; also whether every stamp matched a sample exactly."""
        stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
        idx = np.clip(np.searchsorted(self.t_ns, stamps_ns), 0, self.t_ns.size - 1)
        if np.array_equal(self.t_ns[idx], stamps_ns):
            return self.z[idx], True
        return np.interp(stamps_ns.astype(float), self._t, self.z), False
