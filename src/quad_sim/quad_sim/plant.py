"""Planar quadrotor dynamics, Eqs. (7)-(9), with zero-order-hold thrust per step.

State layout (paper symbols): ``[x, y, q, xdot, ydot, qdot]``; inputs ``u1`` (left rotor)
and ``u2`` (right rotor). All functions broadcast over leading batch dimensions, so the
simulator node (one state) and the offline closed-loop simulator (a batch) share them.
"""
from dataclasses import dataclass
import math

import numpy as np

#: Eqs. (1)-(3): mass [kg], arm length [m], gravity [m/s^2].
MASS = 0.54
ARM = 0.12164
GRAVITY = 9.81
#: Controller period of the study [s] (1 kHz, zero-order hold).
DT = 1e-3

X, Y, Q, XDOT, YDOT, QDOT = range(6)
STATE_SIZE = 6

# 5-point Gauss-Legendre rule on [0, 1] for the within-step quadrature of the accelerations.
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(5)
_GL_NODES = 0.5 * (_GL_NODES + 1.0)
_GL_WEIGHTS = 0.5 * _GL_WEIGHTS
# Weights of the position update, normalised to sum to one: int_0^1 (1 - s) a(s) ds * 2.
_GL_POS_WEIGHTS = 2.0 * _GL_WEIGHTS * (1.0 - _GL_NODES)
_GL_POS_WEIGHTS = _GL_POS_WEIGHTS / _GL_POS_WEIGHTS.sum()
_GL_WEIGHTS = _GL_WEIGHTS / _GL_WEIGHTS.sum()
_GL_SINGLE = tuple(zip(_GL_NODES.tolist(), _GL_WEIGHTS.tolist(), _GL_POS_WEIGHTS.tolist(),
                       strict=True))
# Level step: the positions advance by their rates, state @ _LEVEL_DRIFT = [xdot, ydot, 0, ...].
_LEVEL_DRIFT = np.zeros((STATE_SIZE, STATE_SIZE))
_LEVEL_DRIFT[XDOT, X] = _LEVEL_DRIFT[YDOT, Y] = 1.0


@dataclass(frozen=True)
class PlantParams:
    """Physical parameters of the planar quadrotor, Eqs. (1)-(3)."""

    mass: float = MASS
    arm: float = ARM
    gravity: float = GRAVITY

    def __post_init__(self) -> None:
        for name in ('mass', 'arm', 'gravity'):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f'plant parameter {name} must be finite and > 0, got {value!r}')

    @property
    def hover_thrust(self) -> float:
        """Total thrust u1 + u2 that holds the vehicle level in hover: M*g."""
        return self.mass * self.gravity


def initial_state(batch_shape: tuple = ()) -> np.ndarray:
    """Return the study's start: at rest at the origin, level (experiment spec)."""
    return np.zeros(tuple(batch_shape) + (STATE_SIZE,))


def accelerations(state: np.ndarray, u1, u2, params: PlantParams = PlantParams()) -> np.ndarray:
    """Return ``[xddot, yddot, qddot]`` of Eqs. (7)-(9) for the given state and thrusts."""
    state = np.asarray(state, dtype=float)
    q = state[..., Q]
    total = np.asarray(u1, dtype=float) + np.asarray(u2, dtype=float)
    xdd = -np.sin(q) * total / params.mass
    ydd = np.cos(q) * total / params.mass - params.gravity
    qdd = (np.asarray(u2, dtype=float) - np.asarray(u1, dtype=float)) / (params.mass * params.arm)
    return np.stack(np.broadcast_arrays(xdd, ydd, qdd), axis=-1)


def step(state: np.ndarray, u1, u2, dt: float = DT,
         params: PlantParams = PlantParams()) -> tuple[np.ndarray, np.ndarray]:
    """Advance Eqs. (7)-(9) by one zero-order-hold step of length ``dt``.

    The attitude channel is exact: with the thrusts held, qddot is constant over the step, so
    q(s) is a quadratic in time. The translational accelerations depend on q(s) only, and are
    integrated with a 5-point Gauss-Legendre rule (error far below round-off for dt = 1 ms).
    When q, qdot and qddot are zero over the whole batch (the nominal study) the accelerations
    are constant and a fast path takes the exact step y+ = y + v*dt + a*dt^2/2, v+ = v + a*dt
    (experiment spec) with a handful of array operations.

    Returns the next state and the accelerations the plant has at the start of the step
    (constant over the step in the nominal study); the actual cost is built from them.
    """
    state = np.asarray(state, dtype=float)
    if state.ndim == 1 and type(u1) is float and type(u2) is float:
        return _step_single(state, u1, u2, dt, params)
    u1 = np.asarray(u1, dtype=float)
    u2 = np.asarray(u2, dtype=float)
    total = u1 + u2
    diff = u2 - u1
    q0, qd0 = state[..., Q], state[..., QDOT]
    shape = state.shape[:-1]
    if total.shape != shape:
        shape = np.broadcast_shapes(shape, total.shape)
    acc = np.zeros(shape + (3,))
    # (np.count_nonzero: a C call, several times cheaper than ndarray.any() per step)
    if not (np.count_nonzero(q0) or np.count_nonzero(qd0) or np.count_nonzero(diff)):
        # Level over the whole step: xddot = 0, yddot = T/M - g constant (Eqs. 7-8 at q = 0).
        ay = total * (1.0 / params.mass) - params.gravity
        acc[..., 1] = ay
        nxt = state + (state @ _LEVEL_DRIFT) * dt if shape == state.shape[:-1] else \
            np.broadcast_to(state, shape + (STATE_SIZE,)) + (state @ _LEVEL_DRIFT) * dt
        nxt[..., Y] += (0.5 * dt * dt) * ay
        nxt[..., YDOT] += dt * ay
        return nxt, acc
    qdd = diff * (1.0 / (params.mass * params.arm))
    thrust_per_mass = total * (1.0 / params.mass)
    acc[..., 0] = -np.sin(q0) * thrust_per_mass
    acc[..., 1] = np.cos(q0) * thrust_per_mass - params.gravity
    acc[..., 2] = qdd
    s = _GL_NODES * dt
    q_nodes = q0[..., None] + qd0[..., None] * s + 0.5 * qdd[..., None] * (s * s)
    tpm = thrust_per_mass[..., None]
    ax = -np.sin(q_nodes) * tpm
    ay = np.cos(q_nodes) * tpm - params.gravity
    nxt = np.empty(shape + (STATE_SIZE,))
    nxt[..., X] = state[..., X] + state[..., XDOT] * dt + (0.5 * dt * dt) * (ax @ _GL_POS_WEIGHTS)
    nxt[..., Y] = state[..., Y] + state[..., YDOT] * dt + (0.5 * dt * dt) * (ay @ _GL_POS_WEIGHTS)
    nxt[..., Q] = q0 + qd0 * dt + (0.5 * dt * dt) * qdd
    nxt[..., XDOT] = state[..., XDOT] + dt * (ax @ _GL_WEIGHTS)
    nxt[..., YDOT] = state[..., YDOT] + dt * (ay @ _GL_WEIGHTS)
    nxt[..., QDOT] = qd0 + dt * qdd
    return nxt, acc


def _step_single(state: np.ndarray, u1: float, u2: float, dt: float,
                 params: PlantParams) -> tuple[np.ndarray, np.ndarray]:
    """:func:`step` for one state and float thrusts, in plain floats (the simulator node).

    Same formulas, in the same order, as the array path: bit-identical on the level fast path,
    equal to round-off (the quadrature's summation order) otherwise.
    """
    x, y, q, xd, yd, qd = state.tolist()
    total = u1 + u2
    diff = u2 - u1
    if q == 0.0 and qd == 0.0 and diff == 0.0:
        ay = total * (1.0 / params.mass) - params.gravity
        return (np.array([x + xd * dt, y + yd * dt + (0.5 * dt * dt) * ay, q, xd, yd + dt * ay,
                          qd]), np.array([0.0, ay, 0.0]))
    tpm = total * (1.0 / params.mass)
    qdd = diff * (1.0 / (params.mass * params.arm))
    g = params.gravity
    ax_vel = ay_vel = ax_pos = ay_pos = 0.0
    for node, w, wp in _GL_SINGLE:
        sn = node * dt
        qn = q + qd * sn + 0.5 * qdd * (sn * sn)
        ax, ay = -math.sin(qn) * tpm, math.cos(qn) * tpm - g
        ax_vel += w * ax
        ay_vel += w * ay
        ax_pos += wp * ax
        ay_pos += wp * ay
    half = 0.5 * dt * dt
    nxt = np.array([x + xd * dt + half * ax_pos, y + yd * dt + half * ay_pos,
                    q + qd * dt + half * qdd, xd + dt * ax_vel, yd + dt * ay_vel, qd + dt * qdd])
    return nxt, np.array([-math.sin(q) * tpm, math.cos(q) * tpm - g, qdd])

