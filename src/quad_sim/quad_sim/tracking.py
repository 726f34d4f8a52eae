"""The study's tracking metrics (experiment spec, 'Tracking and the pseudo front').

The trapezoid rule of Eq. (31) lives here once; the planner's design metrics (Eq. 32) and
the analysis import it.
"""
import numpy as np


def trapezoid_weights(n_intervals: int, h: float) -> np.ndarray:
    """Weights ``h * [1/2, 1, ..., 1, 1/2]`` of Eq. (31) over ``n_intervals + 1`` samples."""
    if n_intervals < 1:
        raise ValueError(f'trapezoid rule needs at least one interval, got {n_intervals}')
    w = np.full(n_intervals + 1, float(h))
    w[0] = w[-1] = 0.5 * h
    return w


def actual_cost(acc: np.ndarray, dt: float) -> np.ndarray:
    """Actual cost: integral of xddot^2 + yddot^2 + qddot^2, Eq. (11), under the applied thrust.

    ``acc`` has shape ``(..., steps, 3)``; the accelerations are constant over each step, so
    the integral is the sum over steps of ``dt`` times their squares.
    """
    acc = np.asarray(acc, dtype=float)
    return dt * np.sum(acc * acc, axis=(-2, -1))


def actual_error(reference: np.ndarray, altitude: np.ndarray, dt: float) -> np.ndarray:
    """Actual dynamic state error: integral of (reference - y)^2, trapezoid on the samples."""
    err = np.asarray(reference, dtype=float) - np.asarray(altitude, dtype=float)
    return (err * err) @ trapezoid_weights(err.shape[-1] - 1, dt)
