"""Exact solution of the design QPs: reduced (null-space) form, with a bounded fallback.

The design problems of Eq. (23) (and the closed-loop-optimal problem) are convex QPs
``min 1/2 z'Hz + c'z  s.t.  A z = b,  lb <= z <= ub``. With the equalities eliminated,
``z = z_p + Z w`` (Z an orthonormal null-space basis of A), the bound-free problem is one
symmetric positive definite solve. When that answer violates a bound by more than
:data:`BOUND_TOL`, a QP solver shipped in the casadi wheel (``qrqp``, sparsity passed) solves
the bounded problem, and an active-set polish in the reduced space makes every constraint hold
to round-off and checks the KKT conditions.
"""
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg
import scipy.sparse

#: Largest constraint violation a returned solution may have (issue 3).
BOUND_TOL = 1e-9


class DesignInfeasible(RuntimeError):
    """The design QP has no solution that satisfies the constraints (or the solver failed)."""


@dataclass
class QPSolution:
    """A verified QP answer: primal z, status, solver path and the active bound indices."""

    z: np.ndarray
    status: str
    solver_path: str
    active: tuple = ()


class ReducedSpace:
    """Null-space elimination of ``A z = b``: ``z = z_p + Z w``, Z orthonormal (QR of A')."""

    def __init__(self, a_eq: np.ndarray, b_eq: np.ndarray) -> None:
        self.a_eq = np.asarray(a_eq, dtype=float)
        self.b_eq = np.asarray(b_eq, dtype=float)
        m = self.a_eq.shape[0]
        q, r = scipy.linalg.qr(self.a_eq.T)          # A' = Q R: Z = Q[:, m:] spans null(A)
        diag = np.abs(np.diag(r))
        if diag.size < m or np.min(diag, initial=np.inf) <= 1e-12 * np.max(diag, initial=1.0):
            raise DesignInfeasible('equality constraints are rank deficient')
        self.basis = q[:, m:]
        self.particular = q[:, :m] @ scipy.linalg.solve_triangular(r[:m], self.b_eq,
                                                                   trans='T')
        residual = np.max(np.abs(self.a_eq @ self.particular - self.b_eq), initial=0.0)
        if residual > BOUND_TOL:
            raise DesignInfeasible(f'equality constraints are inconsistent '
                                   f'(residual {residual:.3g})')

    def reduce(self, h: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reduced Hessian ``Z'HZ`` and gradient ``Z'(H z_p + c)``."""
        zb = self.basis
        return zb.T @ h @ zb, zb.T @ (h @ self.particular + c)

    def lift(self, w: np.ndarray) -> np.ndarray:
        """Full variables ``z_p + Z w`` (w may hold one column per problem)."""
        w = np.asarray(w)
        return (self.particular[:, None] if w.ndim == 2 else self.particular) + self.basis @ w


def bound_violation(z: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """Largest violation of ``lb <= z <= ub`` per column (0 when feasible)."""
    z = np.asarray(z)
    if z.ndim == 2:
        lb, ub = lb[:, None], ub[:, None]
    return np.maximum(np.max(lb - z, axis=0, initial=0.0), np.max(z - ub, axis=0, initial=0.0))


class BoundedSolver:
    """Bounded QP: casadi ``qrqp`` on the true sparsity, then an exact active-set polish."""

    def __init__(self, space: ReducedSpace, h_sparsity: ca.Sparsity, lb: np.ndarray,
                 ub: np.ndarray, plugin: str = 'qrqp') -> None:
        self.space = space
        self.lb, self.ub = np.asarray(lb, dtype=float), np.asarray(ub, dtype=float)
        a_dm = ca.DM(_sparse(space.a_eq))
        self._a_dm = a_dm
        self.plugin = plugin
        opts = {'print_iter': False, 'print_header': False, 'print_info': False,
                'constr_viol_tol': 1e-12, 'dual_inf_tol': 1e-12, 'max_iter': 5000,
                'error_on_fail': False} if plugin == 'qrqp' else {'error_on_fail': False}
        b = space.b_eq
        self._fixed_args = dict(lba=ca.DM(b), uba=ca.DM(b), lbx=ca.DM(self.lb),
                                ubx=ca.DM(self.ub))
        self._conic = ca.conic('design_qp', plugin, {'h': h_sparsity, 'a': a_dm.sparsity()}, opts)
        # Bounds on variables fixed by the equalities cannot be imposed twice (rank loss).
        row_norm = np.linalg.norm(space.basis, axis=1)
        self._free = row_norm > 1e-12

    def solve(self, h: np.ndarray, c: np.ndarray, x0: np.ndarray | None = None,
              h_dm: ca.DM | None = None, reduced: tuple | None = None) -> QPSolution:
        """Solve the bounded QP; raise DesignInfeasible when no verified answer is found.

        ``h_dm`` (H as a sparse casadi DM) and ``reduced`` (Z'HZ, Z'(H z_p + c)) may be passed
        when the caller has them already.
        """
        if h_dm is None:
            h_dm = ca.DM(_sparse(h))
        args = dict(h=h_dm, g=ca.DM(c), a=self._a_dm, **self._fixed_args)
        if x0 is not None:
            args['x0'] = ca.DM(x0)
        sol = self._conic(**args)
        stats = self._conic.stats()
        z_qp = np.array(sol['x']).ravel()
        tol = 1e-7 * max(1.0, np.max(np.abs(z_qp)))
        active = {}
        for i in np.flatnonzero(self._free):
            if z_qp[i] <= self.lb[i] + tol:
                active[int(i)] = self.lb[i]
            elif z_qp[i] >= self.ub[i] - tol:
                active[int(i)] = self.ub[i]
        z, active = self._polish(reduced or self.space.reduce(h, c), active)
        status = 'optimal' if stats.get('success', False) else \
            f'optimal (polished; {self.plugin}: {stats.get("return_status", "failed")})'
        return QPSolution(z, status, f'qp:{self.plugin}+polish', tuple(sorted(active)))

    def _polish(self, reduced: tuple, active: dict) -> tuple[np.ndarray, dict]:
        """Primal-dual active-set iterations on the reduced problem until KKT holds exactly.

        ``active`` maps a variable index to the bound it is held at. Stationarity of the
        reduced Lagrangian ``f + lam'(C w - d)``: a lower bound is a valid active constraint
        when its lam <= 0, an upper bound when lam >= 0.
        """
        sp = self.space
        hr, gr = reduced
        zb, zp = sp.basis, sp.particular
        n = hr.shape[0]
        scale = 1e-10 * max(1.0, np.max(np.abs(gr), initial=0.0))
        for _ in range(4 * len(zp) + 10):
            idx = list(active)
            rows = zb[idx]
            m = len(idx)
            kkt = np.block([[hr, rows.T], [rows, np.zeros((m, m))]])
            rhs = np.concatenate([-gr, np.array([active[i] for i in idx]) - zp[idx]])
            try:
                sol = np.linalg.solve(kkt, rhs)
            except np.linalg.LinAlgError:
                sol = np.linalg.lstsq(kkt, rhs, rcond=None)[0]
            z = zp + zb @ sol[:n]
            lam = sol[n:]
            viol = np.where(self._free, np.maximum(self.lb - z, z - self.ub), -np.inf)
            viol[idx] = -np.inf
            worst = int(np.argmax(viol))
            if viol[worst] > 0.1 * BOUND_TOL:
                active[worst] = self.lb[worst] if z[worst] < self.lb[worst] else self.ub[worst]
                continue
            wrong = [lam[j] if active[i] == self.lb[i] else -lam[j] for j, i in enumerate(idx)]
            if wrong and max(wrong) > scale:
                del active[idx[int(np.argmax(wrong))]]
                continue
            return z, active
        raise DesignInfeasible('active-set polish did not converge')


def _sparse(m: np.ndarray) -> scipy.sparse.csc_matrix:
    return scipy.sparse.csc_matrix(np.where(np.abs(m) > 0.0, m, 0.0))
