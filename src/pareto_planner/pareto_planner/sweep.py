"""The mu sweep of the weighted-sum method: the design Pareto front (Eqs. 23, 32).

mu = 0 (the head of the front, minimum acceleration) plus log-spaced weights, densified where
neighbouring points lie far apart on the normalised (J_design, E_design) front. All weights of
a round are solved at once through the designer's diagonalised pencil; a weight whose answer
needs the bounded QP is warm-started from its neighbour (TrajectoryDesigner.sweep).
"""
import math
from typing import Sequence

import numpy as np

from pareto_planner.collocation import Design, TrajectoryDesigner


def default_mus(count: int = 41, low: float = 1e-2, high: float = 1e6) -> np.ndarray:
    """Return mu = 0 followed by ``count - 1`` log-spaced weights from ``low`` to ``high``."""
    if int(count) != count or count < 2:
        raise ValueError(f'count must be an integer >= 2, got {count!r}')
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 < low < high):
        raise ValueError(f'need 0 < low < high (finite), got low={low!r}, high={high!r}')
    return np.concatenate([[0.0], np.logspace(math.log10(low), math.log10(high),
                                              int(count) - 1)])


def _front_gaps(designs: list[Design]) -> np.ndarray:
    """Distances between neighbours on the front normalised to its J and E ranges."""
    j = np.array([d.J for d in designs])
    e = np.array([d.E for d in designs])
    j_span = max(np.ptp(j), 1e-300)
    e_span = max(np.ptp(e), 1e-300)
    return np.hypot(np.diff(j) / j_span, np.diff(e) / e_span)


def adaptive_sweep(designer: TrajectoryDesigner, mus: Sequence[float] | None = None,
                   max_points: int = 200, max_gap: float = 0.02,
                   max_rounds: int = 12) -> list[Design]:
    """Designs sorted by mu; gaps above ``max_gap`` (normalised front) are bisected in log mu.

    A gap next to mu = 0 is split at a tenth of its positive neighbour. Stops when every gap
    is small enough, after ``max_rounds`` rounds, or when ``max_points`` designs exist.
    """
    if int(max_points) != max_points or max_points < 2:
        raise ValueError(f'max_points must be an integer >= 2, got {max_points!r}')
    if not (math.isfinite(max_gap) and max_gap > 0.0):
        raise ValueError(f'max_gap must be finite and > 0, got {max_gap!r}')
    mus = default_mus() if mus is None else np.asarray(mus, dtype=float)
    mus = np.unique(mus)[:max_points]
    designs = designer.sweep(mus)
    for _ in range(max_rounds):
        room = max_points - len(designs)
        if room <= 0 or len(designs) < 2:
            break
        gaps = _front_gaps(designs)
        order = np.argsort(gaps)[::-1]
        wide = [i for i in order if gaps[i] > max_gap][:room]
        if not wide:
            break
        current = np.array([d.mu for d in designs])
        new = []
        for i in wide:
            lo, hi = current[i], current[i + 1]
            new.append(math.sqrt(lo * hi) if lo > 0.0 else hi / 10.0)
        new = np.setdiff1d(np.unique(new), current)
        if new.size == 0:
            break
        designs = sorted(designs + designer.sweep(new), key=lambda d: d.mu)
    return designs
