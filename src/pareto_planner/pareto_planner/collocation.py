"""Trajectory design by trapezoidal direct collocation, Eqs. (23), (27), (31)-(32).

Decision variables are the knot values ``z = [y_0..y_N, v_0..v_N, a_0..a_N]``. Constraints
(experiment spec): Eq. (27) on y' = v and v' = a, y(0) = v(0) = a(0) = 0, y(T) = target and
``lower <= y_k <= upper``. Objective, Eq. (23) with the trapezoid rule of Eq. (31):
``sum w_k a_k^2 + mu * sum w_k e_k^2`` with ``e = L v`` from an estimator (Eqs. 24, 29, 30).

The problem is formulated once in CasADi with mu a parameter; that formulation is the single
source of the QP data (Hessians, equality Jacobian, bounds). For one mu the reduced Hessian
is ``A + mu B`` (a pencil): diagonalised once (``B V = A V D``, ``V'AV = I``), every mu then
costs two matrix-vector products, and a sweep over all mu is one matrix product.
"""
from dataclasses import dataclass, field
import math
from typing import Sequence

import casadi as ca
import numpy as np
from quad_sim.tracking import trapezoid_weights
import scipy.linalg
import scipy.sparse

from pareto_planner import estimators, metrics
from pareto_planner.qp import (
    BOUND_TOL,
    BoundedSolver,
    DesignInfeasible,
    ReducedSpace,
    bound_violation,
)

__all__ = ['Design', 'DesignInfeasible', 'DesignProblem', 'QPData', 'TrajectoryDesigner']


def _bound_array(name: str, value, knots: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(knots + 1, float(arr))
    if arr.shape != (knots + 1,):
        raise ValueError(f'{name} must be a scalar or have one value per knot ({knots + 1}), '
                         f'got shape {arr.shape}')
    if np.any(np.isnan(arr)):
        raise ValueError(f'{name} bound contains NaN')
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class DesignProblem:
    """One trajectory-design problem of the experiment spec (mu is chosen per solve)."""

    knots: int = 60            # N segments (N+1 knots)
    horizon: float = 1.0       # T [s]
    target: float = 5.0        # y(T) [m]
    lam: float = -20.0         # equivalent first-order eigenvalue, Eq. (28)
    estimator: str = 'eq29'    # 'eq29' | 'eq30' | 'eq24'
    lower: float | np.ndarray = 0.0   # bound on y at every knot (scalar or per knot)
    upper: float | np.ndarray = 5.0

    def __post_init__(self) -> None:
        knots = self.knots
        if isinstance(knots, bool) or not isinstance(knots, (int, np.integer)) or knots < 2:
            raise ValueError(f'knots (number of segments N) must be an integer >= 2, '
                             f'got {knots!r}')
        object.__setattr__(self, 'knots', int(knots))
        for name in ('horizon', 'target', 'lam'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                                 np.integer)):
                raise ValueError(f'{name} must be a real number, got {value!r}')
            if not math.isfinite(value):
                raise ValueError(f'{name} must be finite, got {value!r}')
            object.__setattr__(self, name, float(value))
        if self.horizon <= 0.0:
            raise ValueError(f'horizon T must be > 0, got {self.horizon!r}')
        if self.lam >= 0.0:
            raise ValueError(f'eigenvalue lambda must be negative, got {self.lam!r}')
        if self.estimator not in estimators.ESTIMATORS:
            raise ValueError(f'unknown estimator {self.estimator!r}; choose one of '
                             f'{", ".join(estimators.ESTIMATORS)}')
        lower = _bound_array('lower', self.lower, self.knots)
        upper = _bound_array('upper', self.upper, self.knots)
        if np.any(lower > upper):
            k = int(np.argmax(lower > upper))
            raise ValueError(f'lower bound exceeds upper bound at knot {k}: '
                             f'{lower[k]!r} > {upper[k]!r}')
        if not lower[0] <= 0.0 <= upper[0]:
            raise ValueError(f'start y(0) = 0 is outside the bounds [{lower[0]}, {upper[0]}]')
        if not lower[-1] <= self.target <= upper[-1]:
            raise ValueError(f'target {self.target!r} is outside the bounds '
                             f'[{lower[-1]}, {upper[-1]}] at the final knot')
        object.__setattr__(self, 'lower', float(lower[0]) if np.all(lower == lower[0])
                           and np.ndim(self.lower) == 0 else lower)
        object.__setattr__(self, 'upper', float(upper[0]) if np.all(upper == upper[0])
                           and np.ndim(self.upper) == 0 else upper)

    @property
    def step(self) -> float:
        """Knot spacing h = T/N."""
        return self.horizon / self.knots

    @property
    def times(self) -> np.ndarray:
        """Knot times t_k = k*h, k = 0..N (the last one exactly T)."""
        t = np.arange(self.knots + 1) * self.step
        t[-1] = self.horizon
        return t

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-knot (lower, upper) bounds on y."""
        return (_bound_array('lower', self.lower, self.knots),
                _bound_array('upper', self.upper, self.knots))

    def replace(self, **changes) -> 'DesignProblem':
        """A copy with some fields changed (validated again)."""
        fields = {k: getattr(self, k) for k in self.__dataclass_fields__}
        fields.update(changes)
        return DesignProblem(**fields)


@dataclass
class Design:
    """One designed trajectory: knot values, design metrics (Eq. 32) and how it was solved."""

    mu: float | None
    t: np.ndarray
    y: np.ndarray
    v: np.ndarray
    a: np.ndarray
    e: np.ndarray
    J: float            # J_design: trapezoid integral of a^2
    E: float            # E_design: trapezoid integral of e^2, Eq. (32)
    status: str         # 'optimal'
    solver_path: str    # 'reduced' | 'qp:<plugin>+polish'
    kind: str = 'weighted_sum'   # or 'closed_loop_optimal'
    problem: DesignProblem = field(default_factory=DesignProblem)

    @property
    def z(self) -> np.ndarray:
        """The decision vector [y; v; a] of the collocation."""
        return np.concatenate([self.y, self.v, self.a])


@dataclass(frozen=True)
class QPData:
    """QP data of Eq. (23) extracted from the CasADi formulation: objective 1/2 z'(Ha+mu He)z."""

    h_a: np.ndarray
    h_e: np.ndarray
    c_a: np.ndarray
    c_e: np.ndarray
    a_eq: np.ndarray
    b_eq: np.ndarray
    lbz: np.ndarray
    ubz: np.ndarray

    def hessian(self, mu: float) -> np.ndarray:
        """Full Hessian of Eq. (23) for weight mu."""
        return self.h_a + mu * self.h_e


def _check_mu(mu) -> float:
    if isinstance(mu, bool) or not isinstance(mu, (int, float, np.floating, np.integer)):
        raise ValueError(f'mu must be a real number, got {mu!r}')
    if not math.isfinite(mu):
        raise ValueError(f'mu must be finite, got {mu!r}')
    if mu < 0.0:
        raise ValueError(f'mu must be >= 0, got {mu!r}')
    return float(mu)


class TrajectoryDesigner:
    """Solve Eq. (23) for any mu >= 0, exactly, from one CasADi formulation."""

    def __init__(self, problem: DesignProblem) -> None:
        self.problem = problem
        n = problem.knots
        self._n1 = n + 1
        self._h = problem.step
        self.estimator_matrix = estimators.operator(problem.estimator, n, self._h, problem.lam)
        self._formulate()
        self.space = ReducedSpace(self.qp.a_eq, self.qp.b_eq)
        hr_a, gr_a = self.space.reduce(self.qp.h_a, self.qp.c_a)
        hr_e, gr_e = self.space.reduce(self.qp.h_e, self.qp.c_e)
        self.reduced = (hr_a, hr_e, gr_a, gr_e)
        # Pencil: (A + mu B) w = -(g_a + mu g_e); B V = A V D with V'AV = I.
        d, vecs = scipy.linalg.eigh(hr_e, hr_a)
        self._d = np.maximum(d, 0.0)
        self._vecs = vecs
        self._ga = vecs.T @ gr_a
        self._ge = vecs.T @ gr_e
        self._zv = self.space.basis @ vecs     # z = z_p - (Z V) s
        self._zp = self.space.particular
        self._lbz, self._ubz = self.qp.lbz, self.qp.ubz
        self._bounded: BoundedSolver | None = None
        self._h_dm: tuple | None = None
        # Variables the equalities fix on their own (y_0, v_0, a_0, y_N) are set exactly.
        nnz = np.count_nonzero(self.qp.a_eq, axis=1)
        rows = np.flatnonzero(nnz == 1)
        cols = np.argmax(self.qp.a_eq[rows] != 0.0, axis=1)
        self._fixed = cols
        self._fixed_values = self.qp.b_eq[rows] / self.qp.a_eq[rows, cols]

    def _formulate(self) -> None:
        p = self.problem
        n1, h = self._n1, self._h
        z = ca.MX.sym('z', 3 * n1)
        mu = ca.MX.sym('mu')
        y, v, a = z[:n1], z[n1:2 * n1], z[2 * n1:]
        root_w = ca.DM(np.sqrt(trapezoid_weights(n1 - 1, h)))
        r_a = root_w * a                                            # sqrt(w_k) a_k
        r_e = root_w * ca.mtimes(ca.DM(self.estimator_matrix), v)   # sqrt(w_k) e_k
        f = ca.sumsqr(r_a) + mu * ca.sumsqr(r_e)                     # Eq. (23) by Eq. (31)
        g = ca.vertcat(y[1:] - y[:-1] - 0.5 * h * (v[1:] + v[:-1]),             # Eq. (27)
                       v[1:] - v[:-1] - 0.5 * h * (a[1:] + a[:-1]),
                       y[0], v[0], a[0], y[n1 - 1] - p.target)
        lower, upper = p.bounds()
        lbz = np.concatenate([lower, np.full(2 * n1, -np.inf)])
        ubz = np.concatenate([upper, np.full(2 * n1, np.inf)])
        self.formulation = {'x': z, 'p': mu, 'f': f, 'g': g, 'lbx': lbz, 'ubx': ubz,
                            'lbg': np.zeros(g.shape[0]), 'ubg': np.zeros(g.shape[0])}
        # The objective is a sum of squares of residuals linear in z, so its Hessian is
        # exactly 2 J'J of the residual Jacobians (cheaper in CasADi than a dense hessian()).
        data = ca.Function('qp_data', [z, mu], [ca.jacobian(r_a, z), ca.jacobian(r_e, z),
                                                ca.gradient(f, z), ca.jacobian(g, z), g])
        j_a, j_e, _, a_eq, g_at0 = (np.array(m, dtype=float) for m in data(0, 0))
        grad_e = np.array(data(0, 1)[2], dtype=float).ravel()
        grad_a = np.array(data(0, 0)[2], dtype=float).ravel()
        h_a, h_e = 2.0 * j_a.T @ j_a, 2.0 * j_e.T @ j_e
        self.hessian_sparsity = ca.DM(scipy.sparse.csc_matrix(
            (np.abs(h_a) + np.abs(h_e)) > 0.0)).sparsity()
        self.qp = QPData(h_a=h_a, h_e=h_e, c_a=grad_a, c_e=grad_e - grad_a, a_eq=a_eq,
                         b_eq=-g_at0.ravel(), lbz=lbz, ubz=ubz)

    # -- solving ---------------------------------------------------------------------------
    def _design(self, z: np.ndarray, mu: float | None, status: str, path: str,
                kind: str = 'weighted_sum') -> Design:
        n1 = self._n1
        y, v, a = z[:n1], z[n1:2 * n1], z[2 * n1:]
        e = self.estimator_matrix @ v
        return Design(mu=mu, t=self.problem.times, y=y, v=v, a=a, e=e,
                      J=metrics.j_design(a, self._h), E=metrics.e_design(e, self._h),
                      status=status, solver_path=path, kind=kind, problem=self.problem)

    def bounded_solver(self) -> BoundedSolver:
        """The casadi QP fallback for this problem (built on first use)."""
        if self._bounded is None:
            self._bounded = BoundedSolver(self.space, self.hessian_sparsity, self._lbz,
                                          self._ubz)
        return self._bounded

    def solve(self, mu: float) -> Design:
        """Design for weight ``mu`` >= 0: reduced solve, bounded QP if a bound is violated."""
        mu = _check_mu(mu)
        s = (self._ga + mu * self._ge) / (1.0 + mu * self._d)
        z = self._zp - self._zv @ s
        z[self._fixed] = self._fixed_values
        if bound_violation(z, self._lbz, self._ubz) <= BOUND_TOL:
            return self._design(z, mu, 'optimal', 'reduced')
        return self._solve_bounded(mu, z)

    def _solve_bounded(self, mu: float, x0: np.ndarray) -> Design:
        qp = self.qp
        if self._h_dm is None:
            self._h_dm = tuple(ca.DM(scipy.sparse.csc_matrix(m)) for m in (qp.h_a, qp.h_e))
        hr_a, hr_e, gr_a, gr_e = self.reduced
        sol = self.bounded_solver().solve(qp.hessian(mu), qp.c_a + mu * qp.c_e, x0,
                                          h_dm=self._h_dm[0] + mu * self._h_dm[1],
                                          reduced=(hr_a + mu * hr_e, gr_a + mu * gr_e))
        z = sol.z.copy()
        z[self._fixed] = self._fixed_values
        return self._design(z, mu, sol.status, sol.solver_path)

    def sweep(self, mus: Sequence[float]) -> list[Design]:
        """Designs for every mu at once (one product with the diagonalised pencil)."""
        mus = np.array([_check_mu(m) for m in mus], dtype=float)
        if mus.size == 0:
            return []
        s = (self._ga[:, None] + self._ge[:, None] * mus) / (1.0 + self._d[:, None] * mus)
        zs = self._zp[:, None] - self._zv @ s
        zs[self._fixed] = self._fixed_values[:, None]
        viol = bound_violation(zs, self._lbz, self._ubz)
        n1, h = self._n1, self._h
        ys, vs, accs = zs[:n1], zs[n1:2 * n1], zs[2 * n1:]
        es = self.estimator_matrix @ vs
        w = metrics.trapezoid_weights(n1 - 1, h)
        js = w @ (accs * accs)
        es2 = w @ (es * es)
        t = self.problem.times
        out = []
        previous = None
        for j, mu in enumerate(mus):
            if viol[j] > BOUND_TOL:
                design = self._solve_bounded(float(mu), zs[:, j] if previous is None
                                             else previous)
                previous = design.z
            else:
                design = Design(mu=float(mu), t=t, y=ys[:, j], v=vs[:, j], a=accs[:, j],
                                e=es[:, j], J=float(js[j]), E=float(es2[j]), status='optimal',
                                solver_path='reduced', problem=self.problem)
            out.append(design)
        return out

    def solve_quadratic(self, h: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, str, str]:
        """Minimise ``1/2 z'Hz + c'z`` on this problem's constraints; (z, status, path)."""
        hr, gr = self.space.reduce(h, c)
        try:
            w = scipy.linalg.cho_solve(scipy.linalg.cho_factor(hr), -gr)
        except np.linalg.LinAlgError as exc:
            raise DesignInfeasible(f'reduced Hessian is not positive definite: {exc}') from exc
        z = self.space.lift(w)
        z[self._fixed] = self._fixed_values
        if bound_violation(z, self._lbz, self._ubz) <= BOUND_TOL:
            return z, 'optimal', 'reduced'
        solver = BoundedSolver(self.space, ca.Sparsity.dense(h.shape[0], h.shape[1]),
                               self._lbz, self._ubz)
        sol = solver.solve(h, c, z)
        z = sol.z.copy()
        z[self._fixed] = self._fixed_values
        return z, sol.status, sol.solver_path
