"""Beyond the paper: the closed loop's response to a design, and the reference that minimises it.

With x = q = 0 the closed loop of an altitude law that is linear in the reference (Eq. 13,
and every built-in law but a PID with anti-windup clamp) with 1 kHz zero-order hold is linear
in the reference samples (r, v_ref, a_ref), which are linear in the knot variables
(reference.py). Flying the zero
reference and one basis reference per knot variable the samples depend on, through
``quad_sim.closed_loop.simulate``, gives exactly to round-off the accelerations and the flown
altitude as affine functions of z (:class:`ClosedLoopResponse`). The actual cost (sum of
dt*acc^2, quad_sim.tracking) of any design is then one matrix product away (superposition of
simulator flights, 5e-14 relative to a direct flight), and the cost plus ``error_weight``
times the actual error (trapezoid over the samples, Eq. 31) is a quadratic in z, minimised on
the same constraints as Eq. (23) for the closed-loop-optimal reference.
"""
import dataclasses
from dataclasses import dataclass

from altitude_lqr.altitude_law import AltitudeLaw
from altitude_lqr.law_batch import ControllerBatch
from altitude_lqr.law_registry import law_from_spec, poles_spec
import numpy as np
from quad_sim.tracking import actual_cost, trapezoid_weights

from pareto_planner.collocation import Design, DesignProblem, TrajectoryDesigner
from pareto_planner.reference import rate_matrices, sample_matrix
from quad_sim import closed_loop, plant


@dataclass(frozen=True)
class BasisReferences:
    """References whose flights span a problem's closed-loop response (row 0: zero reference)."""

    sample: np.ndarray     # (K+1, n): reference samples = sample @ z
    columns: np.ndarray    # knot variables the samples depend on (non-zero columns of sample)
    references: np.ndarray  # (1 + len(columns), K+1[, 3]): zero, then the samples (r, or
    #                         r, v_ref, a_ref) of the unit vector of column j


def _check_level(acc: np.ndarray, state: np.ndarray) -> None:
    """Refuse flights that left level flight: superposition needs the linear closed loop."""
    if (np.count_nonzero(acc[..., 0]) or np.count_nonzero(acc[..., 2])
            or np.count_nonzero(state[..., plant.Q]) or np.count_nonzero(state[..., plant.X])):
        raise ValueError('the flights left level flight (x or q not zero): the closed loop is '
                         'not linear in the reference and superposition does not hold')


def basis_references(problem: DesignProblem, rate_hz: float = 1000.0,
                     rates: bool = True) -> BasisReferences:
    """The zero reference and the samples of each unit knot vector the samples depend on.

    With ``rates`` the references carry (r, v_ref, a_ref), else the altitude r alone (for
    laws that do not use the rates: the same flights, a third of the data).
    """
    _, s = sample_matrix(problem, rate_hz)
    sv, sa = rate_matrices(problem, rate_hz)
    columns = np.flatnonzero(np.any(s != 0.0, axis=0) | np.any(sv != 0.0, axis=0)
                             | np.any(sa != 0.0, axis=0))
    if not rates:
        refs = np.vstack([np.zeros(s.shape[0]), s[:, columns].T])
        return BasisReferences(s, columns, refs)
    channels = np.stack([s[:, columns].T, sv[:, columns].T, sa[:, columns].T], axis=-1)
    refs = np.concatenate([np.zeros((1,) + channels.shape[1:]), channels])
    return BasisReferences(s, columns, refs)


def as_law(controller: AltitudeLaw | tuple) -> AltitudeLaw:
    """A law, or the paper's law of a pole pair (p1, p2)."""
    if isinstance(controller, AltitudeLaw):
        return controller
    return law_from_spec(poles_spec(*controller))


@dataclass(frozen=True)
class ClosedLoopResponse:
    """Accelerations and flown altitude of one controller as affine functions of the knots z.

    ``yddot(z) = acc_base + G (z - z_base)[columns]`` and likewise the altitude, by
    superposition of the basis flights; the level closed loop is linear and xddot = qddot = 0,
    which :meth:`from_flights` checks. The base is the zero reference; :meth:`rebased` moves
    it to a design flown directly, which keeps the round-off of candidates near that design
    at the level of a direct flight (the unit-knot basis sums large, cancelling responses).
    """

    dt: float
    basis: BasisReferences
    g_acc: np.ndarray      # (K, m) response of yddot to each basis column
    g_alt: np.ndarray      # (K+1, m) response of the altitude to each basis column
    acc0: np.ndarray       # (K,) yddot flown on the zero reference
    alt0: np.ndarray       # (K+1,) altitude flown on the zero reference
    z_base: np.ndarray     # (n,) knots of the base flight
    acc_base: np.ndarray   # (K,) yddot flown on the base
    alt_base: np.ndarray   # (K+1,) altitude flown on the base

    @classmethod
    def from_flights(cls, basis: BasisReferences, acc: np.ndarray, state: np.ndarray,
                     dt: float) -> 'ClosedLoopResponse':
        """Build it from the flights of ``basis.references`` (acc (R, K, 3), state (R, K+1, 6))."""
        _check_level(acc, state)
        ydd = acc[..., 1]
        alt = state[..., plant.Y]
        return cls(dt=float(dt), basis=basis, g_acc=(ydd[1:] - ydd[0]).T,
                   g_alt=(alt[1:] - alt[0]).T, acc0=ydd[0], alt0=alt[0],
                   z_base=np.zeros(basis.sample.shape[1]), acc_base=ydd[0], alt_base=alt[0])

    def rebased(self, z: np.ndarray, acc: np.ndarray, state: np.ndarray
                ) -> 'ClosedLoopResponse':
        """The same response around the direct flight of knots z: acc (K, 3), state (K+1, 6)."""
        _check_level(acc, state)
        return dataclasses.replace(self, z_base=np.asarray(z, dtype=float).copy(),
                                   acc_base=np.asarray(acc, dtype=float)[..., 1],
                                   alt_base=np.asarray(state, dtype=float)[..., plant.Y])

    def _delta(self, z: np.ndarray) -> np.ndarray:
        return (np.asarray(z, dtype=float) - self.z_base)[..., self.basis.columns]

    def accelerations(self, z: np.ndarray) -> np.ndarray:
        """Accelerations flown on the reference of knots z (n,) or (B, n): (..., K, 3)."""
        ydd = self.acc_base + self._delta(z) @ self.g_acc.T
        acc = np.zeros(ydd.shape + (3,))
        acc[..., 1] = ydd
        return acc

    def altitude(self, z: np.ndarray) -> np.ndarray:
        """Altitude flown at the samples on the reference of knots z: (..., K+1)."""
        return self.alt_base + self._delta(z) @ self.g_alt.T

    def cost(self, z: np.ndarray) -> np.ndarray:
        """Actual cost (quad_sim.tracking.actual_cost) of the flight of knots z."""
        return actual_cost(self.accelerations(z), self.dt)

    def quadratic(self, error_weight: float = 0.0) -> tuple[np.ndarray, np.ndarray, float]:
        """(H, c, r) with actual cost + w * actual error = 1/2 z'Hz + c'z + r.

        Built from the zero-reference flight whatever the base (the same numbers after
        :meth:`rebased`).
        """
        if not (np.isfinite(error_weight) and error_weight >= 0.0):
            raise ValueError(f'error_weight must be finite and >= 0, got {error_weight!r}')
        cols, s, dt = self.basis.columns, self.basis.sample, self.dt
        n = s.shape[1]
        g_acc = np.zeros((self.g_acc.shape[0], n))
        g_acc[:, cols] = self.g_acc
        g_alt = np.zeros((self.g_alt.shape[0], n))
        g_alt[:, cols] = self.g_alt
        acc0, alt0 = self.acc0, self.alt0                     # yddot = acc0 + G z
        d = s - g_alt                                        # reference - y = d z - alt0
        w = trapezoid_weights(s.shape[0] - 1, dt)
        h = 2.0 * dt * g_acc.T @ g_acc + 2.0 * error_weight * d.T @ (w[:, None] * d)
        c = 2.0 * dt * g_acc.T @ acc0 - 2.0 * error_weight * d.T @ (w * alt0)
        r = dt * acc0 @ acc0 + error_weight * (w * alt0) @ alt0
        return 0.5 * (h + h.T), c, float(r)


def check_superposable(law: AltitudeLaw) -> None:
    """Refuse a law whose closed loop is not linear in the reference (no superposition)."""
    if not law.linear_in_reference:
        raise ValueError(f'law {law.spec} is not linear in the reference: its closed-loop '
                         'response is not a superposition of basis flights')


def closed_loop_response(problem: DesignProblem, controller: AltitudeLaw | tuple,
                         rate_hz: float = 1000.0) -> ClosedLoopResponse:
    """Fly the basis references of ``problem`` with the controller (one batch)."""
    law = as_law(controller)
    check_superposable(law)
    basis = basis_references(problem, rate_hz, law.uses_reference_rates)
    dt = 1.0 / rate_hz
    flown = closed_loop.simulate(
        basis.references, ControllerBatch([law] * basis.references.shape[0], dt), dt=dt)
    return ClosedLoopResponse.from_flights(basis, flown.acc, flown.state, dt)


def closed_loop_quadratic(problem: DesignProblem, controller: AltitudeLaw | tuple,
                          error_weight: float = 0.0, rate_hz: float = 1000.0
                          ) -> tuple[np.ndarray, np.ndarray, float]:
    """Return (H, c, r) with actual cost + w * actual error = 1/2 z'Hz + c'z + r."""
    return closed_loop_response(problem, controller, rate_hz).quadratic(error_weight)


def closed_loop_optimal(problem: DesignProblem, controller: AltitudeLaw | tuple,
                        error_weight: float = 0.0, rate_hz: float = 1000.0,
                        designer: TrajectoryDesigner | None = None,
                        response: ClosedLoopResponse | None = None) -> Design:
    """The reference with the constraints of Eq. (23) minimising actual cost (+ w * error).

    ``response`` (of this problem and controller, at ``rate_hz``) saves flying the basis.
    """
    if response is None:
        response = closed_loop_response(problem, controller, rate_hz)
    h, c, _ = response.quadratic(error_weight)
    designer = designer if designer is not None else TrajectoryDesigner(problem)
    z, status, path = designer.solve_quadratic(h, c)
    mu = float(error_weight) if error_weight > 0.0 else None
    return designer._design(z, mu, status, path, kind='closed_loop_optimal')
