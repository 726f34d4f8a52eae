"""Planar quadrotor dynamics, Eqs. (7)-(9), with zero-order-hold thrust per step.

State layout (paper symbols): ``[x, y, q, xdot, ydot, qdot]``; inputs ``u1`` (left rotor)
and ``u2`` (right rotor). All functions broadcast over leading batch dimensions, so the
simulator node (one state) and the offline closed-loop simulator (a batch) share them.
"""
from dataclasses import dataclass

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
    When q stays zero the accelerations are constant and the altitude update reduces to the
    exact step y+ = y + v*dt + a*dt^2/2, v+ = v + a*dt (experiment spec).

    Returns the next state and the accelerations the plant has at the start of the step
    (constant over the step in the nominal study); the actual cost is built from them.
    """
    state = np.asarray(state, dtype=float)
    acc = accelerations(state, u1, u2, params)
    q0, qd0, qdd = state[..., Q], state[..., QDOT], acc[..., 2]
    total = np.asarray(u1, dtype=float) + np.asarray(u2, dtype=float)
    s = _GL_NODES * dt
    q_nodes = q0[..., None] + qd0[..., None] * s + 0.5 * qdd[..., None] * s * s
    ax = -np.sin(q_nodes) * (total[..., None] / params.mass)
    ay = np.cos(q_nodes) * (total[..., None] / params.mass) - params.gravity
    ax_vel, ay_vel = ax @ _GL_WEIGHTS, ay @ _GL_WEIGHTS
    ax_pos, ay_pos = ax @ _GL_POS_WEIGHTS, ay @ _GL_POS_WEIGHTS
    nxt = np.empty(acc.shape[:-1] + (STATE_SIZE,))
    nxt[..., X] = state[..., X] + state[..., XDOT] * dt + 0.5 * ax_pos * dt * dt
    nxt[..., Y] = state[..., Y] + state[..., YDOT] * dt + 0.5 * ay_pos * dt * dt
    nxt[..., Q] = q0 + qd0 * dt + 0.5 * qdd * dt * dt
    nxt[..., XDOT] = state[..., XDOT] + ax_vel * dt
    nxt[..., YDOT] = state[..., YDOT] + ay_vel * dt
    nxt[..., QDOT] = qd0 + qdd * dt
    return nxt, acc


def altitude_zoh_matrices(dt: float = DT) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of the altitude channel, Eq. (12) at q = 0.

    ``[y, ydot]+ = Ad @ [y, ydot] + Bd * yddot`` with yddot held over the step.
    """
    ad = np.array([[1.0, dt], [0.0, 1.0]])
    bd = np.array([0.5 * dt * dt, dt])
    return ad, bd
