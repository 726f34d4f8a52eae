"""Control laws of the study: altitude Eq. (13) without feed-forward, PD Eqs. (15)-(16).

Every function broadcasts over a batch, so the controller node (one state) and the offline
closed-loop simulator (many flights at once) compute the same numbers.
"""
from dataclasses import dataclass
import functools

import numpy as np

from altitude_lqr.gains import AltitudeGains
from quad_sim import plant


@dataclass(frozen=True)
class PDGains:
    """Gains of Eq. (15) (position: kp_x, kd_x) and Eq. (16) (attitude: kp_q, kd_q)."""

    kp_x: float = 100.0
    kd_x: float = 10.0
    kp_q: float = 100.0
    kd_q: float = 80.0


def state_feedback_thrust(k1, k2, y, ydot, reference, hover_thrust):
    """Total thrust u1 + u2 of Eq. (13) with N1 = k1 (Eq. 14) and no feed-forward.

    ``u1 + u2 = -k1*y - k2*ydot + N1*reference + M*g``; N2 multiplies zero.
    """
    return -k1 * y - k2 * ydot + k1 * reference + hover_thrust


def altitude_thrust(y, ydot, reference, gains: AltitudeGains,
                    params: plant.PlantParams = plant.PlantParams()):
    """:func:`state_feedback_thrust` with the gains of a pole pair (Eq. 14: N1 = k1)."""
    return state_feedback_thrust(gains.k1, gains.k2, y, ydot, reference, params.hover_thrust)


@functools.lru_cache(maxsize=64)
def _attitude_coefficients(pd: PDGains, gravity: float) -> tuple[np.ndarray, float]:
    """Coefficients c, c_r of the cascade of Eqs. (15)-(16): qddot_c = c . state + c_r * r_x."""
    g = gravity
    c = np.zeros(plant.STATE_SIZE)
    c[plant.X] = pd.kp_q * pd.kp_x / g
    c[plant.XDOT] = (pd.kp_q * pd.kd_x + pd.kd_q * pd.kp_x) / g
    c[plant.Q] = -pd.kp_x - pd.kd_q * pd.kd_x - pd.kp_q
    c[plant.QDOT] = -pd.kd_x - pd.kd_q
    c.flags.writeable = False
    return c, -pd.kp_q * pd.kp_x / g


def attitude_acceleration_command(state, pd: PDGains = PDGains(), r_x=0.0,
                                  params: plant.PlantParams = plant.PlantParams()):
    """Commanded qddot from the position law Eq. (15) cascaded into the attitude law Eq. (16).

    Eq. (15) asks for ``xddot_c = kd_x*(0 - xdot) + kp_x*(r_x - x)`` (hold r_x). Inverting the
    hover linearisation of Eq. (7), ``xddot = -g*q``, gives the attitude reference
    ``r_q = -xddot_c/g`` and, along the same model, its rates ``r_q' = kp_x*xdot/g - kd_x*q``,
    ``r_q'' = -kp_x*q - kd_x*qdot``, which are Eq. (16)'s feed-forward:
    ``qddot_c = r_q'' + kd_q*(r_q' - qdot) + kp_q*(r_q - q)``. On the linearised plant the
    closed-loop poles are exactly those of the two PD loops. The command is linear in the
    state; it is evaluated as one dot product with the collected coefficients. With the
    study's r_x = 0 and x = q = 0 the command is exactly zero.
    """
    c, c_r = _attitude_coefficients(pd, float(params.gravity))
    qdd = np.asarray(state, dtype=float) @ c
    return qdd + c_r * r_x if r_x else qdd


def split_thrust(total, qddot_command, params: plant.PlantParams = plant.PlantParams()):
    """Rotor thrusts (u1, u2) from u1 + u2 and u2 - u1 = M*d*qddot_c (inverse of Eq. 9)."""
    diff = params.mass * params.arm * np.asarray(qddot_command, dtype=float)
    total = np.asarray(total, dtype=float)
    return 0.5 * (total - diff), 0.5 * (total + diff)


def rotor_thrusts(state, reference, gains: AltitudeGains, pd: PDGains = PDGains(),
                  params: plant.PlantParams = plant.PlantParams()):
    """The paper's whole controller: state and altitude reference sample to (u1, u2)."""
    state = np.asarray(state, dtype=float)
    if state.ndim == 1 and type(reference) is float:    # the node's plain-float path
        total = altitude_thrust(float(state[plant.Y]), float(state[plant.YDOT]), reference,
                                gains, params)
    else:
        total = altitude_thrust(state[..., plant.Y], state[..., plant.YDOT], reference, gains,
                                params)
    return thrusts_from_sum(state, total, pd, params)


def thrusts_from_sum(state, total, pd: PDGains = PDGains(),
                     params: plant.PlantParams = plant.PlantParams()):
    """Rotor thrusts (u1, u2) from an altitude law's u1 + u2 and the PD of Eqs. (15)-(16).

    One state (shape (6,)) with a float ``total`` takes the plain-float path of the
    controller node; a batch goes through numpy.
    """
    state = np.asarray(state, dtype=float)
    if state.ndim == 1 and isinstance(total, float):
        return _thrusts_single(state, float(total), pd, params)
    return split_thrust(total, attitude_acceleration_command(state, pd, 0.0, params), params)


def _thrusts_single(state: np.ndarray, total: float, pd: PDGains,
                    params: plant.PlantParams) -> tuple[float, float]:
    """:func:`thrusts_from_sum` for one state in plain floats (the controller node's path).

    Same formulas in the same order as the array path; the attitude dot product may differ
    from it by round-off only (exactly zero in the nominal study).
    """
    x, y, q, xd, yd, qd = state.tolist()
    c, _ = _attitude_coefficients(pd, float(params.gravity))
    cx, _, cq, cxd, _, cqd = c.tolist()
    qdd = cx * x + cq * q + cxd * xd + cqd * qd
    diff = params.mass * params.arm * qdd
    return 0.5 * (total - diff), 0.5 * (total + diff)
