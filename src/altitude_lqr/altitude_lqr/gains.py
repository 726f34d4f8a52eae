"""Altitude LQR gains from a closed-loop eigenvalue pair, Eqs. (12)-(14).

With Eq. (13) and N1 = k1 (Eq. 14) the altitude loop is
``M*yddot = -k1*y - k2*ydot + k1*reference``, whose characteristic polynomial
``s^2 + (k2/M) s + k1/M`` has the roots (p1, p2) when ``k1 = M*p1*p2`` and
``k2 = -M*(p1 + p2)`` (experiment spec).
"""
from dataclasses import dataclass
import math

import numpy as np
from quad_sim.plant import MASS
import scipy.linalg


@dataclass(frozen=True)
class AltitudeGains:
    """Gains of Eq. (13): feedback k1, k2, offset N1 = k1 (Eq. 14); lambda for the estimator."""

    p1: float
    p2: float
    k1: float
    k2: float

    @property
    def n1(self) -> float:
        """Offset constant N1 of Eq. (13), equal to k1 by Eq. (14)."""
        return self.k1

    @property
    def equivalent_eigenvalue(self) -> float:
        """First-order eigenvalue lambda of Eq. (28): the slower pole of the pair."""
        return max(self.p1, self.p2)


def validate_poles(p1: float, p2: float) -> tuple[float, float]:
    """Return the pair as floats, or raise ValueError naming why it is not usable."""
    for name, p in (('p1', p1), ('p2', p2)):
        if isinstance(p, complex) or not isinstance(p, (int, float, np.floating, np.integer)):
            raise ValueError(f'pole {name}={p!r} is not a real number')
        if not math.isfinite(p):
            raise ValueError(f'pole {name}={p!r} is not finite')
        if p >= 0.0:
            raise ValueError(f'pole {name}={p!r} is not negative: '
                             'the altitude loop would be unstable')
    return float(p1), float(p2)


def gains_from_poles(p1: float, p2: float, mass: float = MASS) -> AltitudeGains:
    """Gains k1 = M*p1*p2, k2 = -M*(p1 + p2) that place the altitude loop's poles at (p1, p2)."""
    p1, p2 = validate_poles(p1, p2)
    if not (math.isfinite(mass) and mass > 0.0):
        raise ValueError(f'mass must be finite and > 0, got {mass!r}')
    return AltitudeGains(p1=p1, p2=p2, k1=mass * p1 * p2, k2=-mass * (p1 + p2))


def altitude_state_space(mass: float = MASS) -> tuple[np.ndarray, np.ndarray]:
    """Return (A, B) of Eq. (12) (gravity enters as the constant offset cancelled by M*g)."""
    return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0 / mass]])


def closed_loop_matrix(gains: AltitudeGains, mass: float = MASS) -> np.ndarray:
    """Closed-loop matrix A - B K of Eqs. (12)-(13)."""
    return feedback_matrix(gains.k1, gains.k2, mass)


def feedback_matrix(k1, k2, mass: float = MASS) -> np.ndarray:
    """A - B K of Eq. (12) closed by the state feedback K = [k1, k2] (any altitude law)."""
    a, b = altitude_state_space(mass)
    return a - b @ np.array([[k1, k2]])


def equivalent_lqr_weights(gains: AltitudeGains,
                           mass: float = MASS) -> tuple[np.ndarray, np.ndarray]:
    """Solve the inverse LQR problem: weights (Q, R) whose LQR gain is ``[k1, k2]``.

    For the double integrator of Eq. (12) with R = 1 the Riccati equation gives
    ``k1 = sqrt(q1)`` and ``k2 = sqrt(q2 + 2*M*k1)``; hence ``Q = diag(k1^2, k2^2 - 2*M*k1)``,
    and ``k2^2 - 2*M*k1 = M^2 (p1^2 + p2^2) >= 0`` for every real pair.
    """
    q1 = gains.k1 ** 2
    q2 = gains.k2 ** 2 - 2.0 * mass * gains.k1
    return np.diag([q1, q2]), np.array([[1.0]])


def lqr_gain(q: np.ndarray, r: np.ndarray, mass: float = MASS) -> np.ndarray:
    """LQR gain ``K = R^-1 B^T P`` with P from ``scipy.linalg.solve_continuous_are``."""
    a, b = altitude_state_space(mass)
    p = scipy.linalg.solve_continuous_are(a, b, q, r)
    return np.linalg.solve(r, b.T @ p)
