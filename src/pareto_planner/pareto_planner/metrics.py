"""Design metrics of the front, Eq. (32): J_design and E_design by the trapezoid rule (Eq. 31)."""
import numpy as np
from quad_sim.tracking import trapezoid_weights


def j_design(a: np.ndarray, h: float) -> float:
    """J_design = integral of a^2 over the knots (Eq. 17 objective), trapezoid rule."""
    a = np.asarray(a, dtype=float)
    return float((a * a) @ trapezoid_weights(a.shape[-1] - 1, h))


def e_design(e: np.ndarray, h: float) -> float:
    """E_design = integral of e^2 over the knots, Eq. (32), trapezoid rule."""
    e = np.asarray(e, dtype=float)
    return float((e * e) @ trapezoid_weights(e.shape[-1] - 1, h))


#: The paper's names for the two design metrics.
J_design = j_design
E_design = e_design
