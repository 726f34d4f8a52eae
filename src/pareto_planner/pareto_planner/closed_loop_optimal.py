"""Beyond the paper: the reference that minimises the cost the vehicle actually flies.

With x = q = 0 the closed loop of Eq. (13) with 1 kHz zero-order hold is linear in the
reference samples, which are linear in the knot variables (reference.py). Flying the zero
reference and one basis reference per knot variable in one batch through
``quad_sim.closed_loop.simulate`` gives, exactly to round-off, the accelerations and the flown
altitude as affine functions of z. The actual cost (sum of dt*acc^2, quad_sim.tracking) plus
``error_weight`` times the actual error (trapezoid over the samples, Eq. 31) is then a
quadratic in z, minimised on the same constraints as Eq. (23).
"""
from altitude_lqr.control_laws import rotor_thrusts
from altitude_lqr.gains import gains_from_poles
import numpy as np
from quad_sim.tracking import trapezoid_weights

from pareto_planner.collocation import Design, DesignProblem, TrajectoryDesigner
from pareto_planner.reference import sample_matrix
from quad_sim import closed_loop, plant


def closed_loop_quadratic(problem: DesignProblem, poles: tuple[float, float],
                          error_weight: float = 0.0, rate_hz: float = 1000.0
                          ) -> tuple[np.ndarray, np.ndarray, float]:
    """Return (H, c, r) with actual cost + w * actual error = 1/2 z'Hz + c'z + r."""
    if not (np.isfinite(error_weight) and error_weight >= 0.0):
        raise ValueError(f'error_weight must be finite and >= 0, got {error_weight!r}')
    gains = gains_from_poles(*poles)
    t, s = sample_matrix(problem, rate_hz)
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0 / rate_hz
    dt = 1.0 / rate_hz
    refs = np.vstack([np.zeros(t.size), s.T])
    flown = closed_loop.simulate(refs, lambda st, r: rotor_thrusts(st, r, gains), dt=dt)
    acc = flown.acc.reshape(refs.shape[0], -1)           # (1 + n, steps*3)
    acc0, g_acc = acc[0], (acc[1:] - acc[0]).T           # acc = acc0 + G z
    alt = flown.state[..., plant.Y]
    alt0, g_alt = alt[0], (alt[1:] - alt[0]).T           # y = alt0 + Gy z
    d = s - g_alt                                        # reference - y = d z - alt0
    w = trapezoid_weights(t.size - 1, dt)
    h = 2.0 * dt * g_acc.T @ g_acc + 2.0 * error_weight * d.T @ (w[:, None] * d)
    c = 2.0 * dt * g_acc.T @ acc0 - 2.0 * error_weight * d.T @ (w * alt0)
    r = dt * acc0 @ acc0 + error_weight * (w * alt0) @ alt0
    return 0.5 * (h + h.T), c, float(r)


def closed_loop_optimal(problem: DesignProblem, poles: tuple[float, float],
                        error_weight: float = 0.0, rate_hz: float = 1000.0,
                        designer: TrajectoryDesigner | None = None) -> Design:
    """The reference with the constraints of Eq. (23) minimising actual cost (+ w * error)."""
    h, c, _ = closed_loop_quadratic(problem, poles, error_weight, rate_hz)
    designer = designer if designer is not None else TrajectoryDesigner(problem)
    z, status, path = designer.solve_quadratic(h, c)
    mu = float(error_weight) if error_weight > 0.0 else None
    return designer._design(z, mu, status, path, kind='closed_loop_optimal')
