"""The built-in altitude laws: the paper's LQR from poles, LQR from weights, PID, feed-forward.

Each is an :class:`~altitude_lqr.altitude_law.AltitudeLaw`; their thrust sums broadcast over a
batch (per-row gains after :func:`altitude_lqr.law_batch.stack_laws`).
"""
import numpy as np

from altitude_lqr import control_laws, gains
from altitude_lqr.altitude_law import AltitudeLaw, LawParameter
from quad_sim import plant

_POLE = (-1e5, -1e-6)
_GAIN = (0.0, 1e9)


def _sampled_double_integrator(dt: float, mass: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (12) sampled with zero-order hold: x_k+1 = Ad x_k + Bd u_k, u in N."""
    return (np.array([[1.0, dt], [0.0, 1.0]]),
            np.array([[0.5 * dt * dt / mass], [dt / mass]]))


class _StateFeedback(AltitudeLaw):
    """Laws of the form u1 + u2 = M g + k1 (r - y) - k2 v (+ a feed-forward): Eqs. (12)-(13)."""

    batch_fields = ('k1', 'k2')

    def closed_loop_poles(self) -> np.ndarray:
        return np.linalg.eigvals(gains.feedback_matrix(self.k1, self.k2, self.model.mass))

    def discrete_closed_loop(self, dt: float) -> np.ndarray:
        ad, bd = _sampled_double_integrator(dt, self.model.mass)
        return ad - bd @ np.array([[self.k1, self.k2]])

    def gains(self) -> dict[str, float]:
        return {'k1': float(self.k1), 'k2': float(self.k2), 'N1': float(self.k1)}


class LqrPoles(_StateFeedback):
    """The paper's law, Eq. (13) with N1 = k1 (Eq. 14) and no feed-forward.

    k1 = M p1 p2 and k2 = -M (p1 + p2) place the altitude loop's poles at (p1, p2); lambda is
    the slower pole (experiment spec).
    """

    name = 'lqr_poles'
    parameters = (
        LawParameter('p1', -20.0, 'closed-loop eigenvalue p1 of the altitude loop [1/s], < 0',
                     *_POLE),
        LawParameter('p2', -200.0, 'closed-loop eigenvalue p2 of the altitude loop [1/s], < 0',
                     *_POLE),
    )

    def configure(self) -> None:
        self._pole_gains = gains.gains_from_poles(self.values['p1'], self.values['p2'],
                                                  self.model.mass)
        self.k1, self.k2 = self._pole_gains.k1, self._pole_gains.k2

    def closed_loop_poles(self) -> np.ndarray:
        return np.array([self.values['p1'], self.values['p2']])

    @property
    def equivalent_eigenvalue(self) -> float:
        return self._pole_gains.equivalent_eigenvalue

    def thrust_sum(self, y, v, r, v_ref, a_ref):
        return control_laws.state_feedback_thrust(self.k1, self.k2, y, v, r,
                                                  self.model.hover_thrust)


class LqrWeights(_StateFeedback):
    """LQR from weights: state (y - r, v), input u1 + u2 - M g, cost x'Qx + u'Ru, Q = diag.

    The gain K = [k1, k2] comes from scipy's continuous algebraic Riccati equation
    (:func:`altitude_lqr.gains.lqr_gain`); lambda is the slower closed-loop pole. With
    q_y = r M^2 p1^2 p2^2 and q_v = r M^2 (p1^2 + p2^2) it is the law ``lqr_poles`` (p1, p2).
    """

    name = 'lqr_weights'
    parameters = (
        LawParameter('q_y', 4665600.0, 'weight of the altitude error (y - r)^2 [1/m^2]',
                     1e-12, 1e18),
        LawParameter('q_v', 11780.64, 'weight of the climb rate v^2 [s^2/m^2]', 0.0, 1e18),
        LawParameter('r', 1.0, 'weight of the thrust deviation (u1 + u2 - M g)^2 [1/N^2]',
                     1e-12, 1e12),
    )

    def configure(self) -> None:
        q = np.diag([self.values['q_y'], self.values['q_v']])
        k = gains.lqr_gain(q, np.array([[self.values['r']]]), self.model.mass)
        self.k1, self.k2 = float(k[0, 0]), float(k[0, 1])

    def thrust_sum(self, y, v, r, v_ref, a_ref):
        return control_laws.state_feedback_thrust(self.k1, self.k2, y, v, r,
                                                  self.model.hover_thrust)


class LqrFeedforward(_StateFeedback):
    """Eq. (13) with its feed-forward: M g + k1 (r - y) + k2 (v_ref - v) + ff M a_ref.

    Gains from (p1, p2) as ``lqr_poles``; v_ref and a_ref are the collocated reference's
    velocity (linear between knots) and acceleration (constant between knots), Eq. (27).
    With ff = 1 the loop follows any reference of the model exactly up to sampling.
    """

    name = 'lqr_feedforward'
    uses_reference_rates = True
    batch_fields = ('k1', 'k2', 'ff')
    parameters = LqrPoles.parameters + (
        LawParameter('ff', 1.0, 'share of the acceleration feed-forward M a_ref, in [0, 1]',
                     0.0, 1.0, required=False),
    )

    def configure(self) -> None:
        g = gains.gains_from_poles(self.values['p1'], self.values['p2'], self.model.mass)
        self.k1, self.k2, self.ff = g.k1, g.k2, self.values['ff']

    def closed_loop_poles(self) -> np.ndarray:
        return np.array([self.values['p1'], self.values['p2']])

    def gains(self) -> dict[str, float]:
        return {'k1': float(self.k1), 'k2': float(self.k2), 'ff': float(self.ff)}

    def thrust_sum(self, y, v, r, v_ref, a_ref):
        return (self.model.hover_thrust + self.k1 * (r - y) + self.k2 * (v_ref - v)
                + self.ff * self.model.mass * a_ref)


class Pid(AltitudeLaw):
    """PID on the altitude error with derivative on the measurement.

    u1 + u2 = M g + kp (r - y) + ki I - kd v, I the forward-Euler integral of (r - y) at the
    controller period (I = 0 at flight start), clamped to [-i_limit, i_limit] when
    i_limit > 0 (anti-windup). lambda is the slower root of M s^2 + kd s + kp (the loop
    without its integral, whose slow pole nearly cancels against the PID's zero) unless the
    ``lambda`` parameter sets it. With ki = 0 it is ``lqr_poles`` with kp = k1, kd = k2.
    """

    name = 'pid'
    has_memory = True
    batch_fields = ('kp', 'ki', 'kd', 'i_limit')
    parameters = (
        LawParameter('kp', 2160.0, 'proportional gain [N/m]', *_GAIN),
        LawParameter('ki', 0.0, 'integral gain [N/(m s)]', *_GAIN),
        LawParameter('kd', 118.8, 'derivative gain on the measured climb rate [N s/m]', *_GAIN),
        LawParameter('i_limit', 0.0, 'anti-windup clamp of the integral [m s]; 0 = no clamp',
                     0.0, 1e9, required=False),
        LawParameter('lambda', 0.0, 'equivalent eigenvalue for the planner [1/s]; 0 = the '
                     'slower root of M s^2 + kd s + kp', -1e5, 0.0, required=False),
    )

    def configure(self) -> None:
        self.kp, self.ki, self.kd = (self.values[k] for k in ('kp', 'ki', 'kd'))
        self.i_limit = self.values['i_limit']

    def closed_loop_poles(self) -> np.ndarray:
        m = self.model.mass
        if self.ki > 0.0:
            return np.roots([m, self.kd, self.kp, self.ki])
        return np.roots([m, self.kd, self.kp])

    def discrete_closed_loop(self, dt: float) -> np.ndarray:
        ad, bd = _sampled_double_integrator(dt, self.model.mass)
        if self.ki == 0.0:     # the integral does not act: the loop is the PD's
            return ad - bd @ np.array([[self.kp, self.kd]])
        # state (y, v, I) with r = 0: u = -kp y - kd v + ki I, I_k+1 = I_k - dt y_k
        m = np.zeros((3, 3))
        m[:2, :2] = ad - bd @ np.array([[self.kp, self.kd]])
        m[:2, 2] = bd[:, 0] * self.ki
        m[2, 0], m[2, 2] = -dt, 1.0
        return m

    @property
    def equivalent_eigenvalue(self) -> float:
        if self.values['lambda'] != 0.0:
            return self.values['lambda']
        return float(np.max(np.real(np.roots([self.model.mass, self.kd, self.kp]))))

    @property
    def linear_in_reference(self) -> bool:
        return not np.any(np.asarray(self.i_limit) > 0.0)

    def gains(self) -> dict[str, float]:
        return {'kp': float(self.kp), 'ki': float(self.ki), 'kd': float(self.kd),
                'i_limit': float(self.i_limit)}

    def reset(self, rows: int | None = None, dt: float = plant.DT) -> None:
        super().reset(rows, dt)
        self.integral = 0.0 if rows is None else np.zeros(rows)

    def thrust_sum(self, y, v, r, v_ref, a_ref):
        e = r - y
        total = self.model.hover_thrust + self.kp * e + self.ki * self.integral - self.kd * v
        self.integral = _clamp(self.integral + self.dt * e, self.i_limit)
        return total


def _clamp(x, limit):
    """X clamped to [-limit, limit] where limit > 0 (elementwise for arrays)."""
    if np.ndim(limit) == 0 and np.ndim(x) == 0:
        return min(max(x, -limit), limit) if limit > 0.0 else x
    return np.where(limit > 0.0, np.clip(x, -limit, limit), x)


#: Built-in laws by name (user laws join through the ``altitude_lqr.laws`` entry points).
BUILTIN_LAWS = {cls.name: cls for cls in (LqrPoles, LqrWeights, Pid, LqrFeedforward)}
DEFAULT_LAW = LqrPoles.name

__all__ = ['BUILTIN_LAWS', 'DEFAULT_LAW', 'LqrFeedforward', 'LqrPoles', 'LqrWeights', 'Pid']
