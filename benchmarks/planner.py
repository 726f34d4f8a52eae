"""Benchmark of the trajectory design (issue 3): every method side by side in one run.

Methods, all on the study's problem (N = 60, eq29, lambda = -20) and the same 200 weights
(mu = 0 plus 199 log-spaced in 1e-2..1e6):
  floor   reduced null-space solve with precomputed factors (Cholesky of A + mu B per mu)
  kkt     dense solve of the full KKT system per mu (numpy)
  opti    CasADi Opti + ipopt built and solved per mu (what a user would write)
  solve   TrajectoryDesigner.solve(mu), one design per call (pencil, bound check, metrics)
  sweep   TrajectoryDesigner.sweep(all 200 mu) in one call
plus solve(mu) on a variant whose interior upper bound binds (bounded QP path).
Prints times per design and ratios against the floor, and the largest difference between
the methods' trajectories. Not run by the tests.

Run: python benchmarks/planner.py [--repeats 5] [--opti-mus 200]
"""
import argparse
import statistics
import sys
import time

import casadi as ca
import numpy as np
from pareto_planner.collocation import DesignProblem, TrajectoryDesigner
from pareto_planner.estimators import eq29
from quad_sim.tracking import trapezoid_weights
import scipy.linalg


def _timed(fn, repeats):
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _floor(designer, mus):
    a, b, ga, ge = designer.reduced
    zb, zp = designer.space.basis, designer.space.particular
    out = []
    for mu in mus:
        w = scipy.linalg.cho_solve(scipy.linalg.cho_factor(a + mu * b), -(ga + mu * ge))
        out.append(zp + zb @ w)
    return np.array(out)


def _kkt(designer, mus):
    qp = designer.qp
    n, m = qp.a_eq.shape[1], qp.a_eq.shape[0]
    out = []
    for mu in mus:
        kkt = np.block([[qp.h_a + mu * qp.h_e, qp.a_eq.T], [qp.a_eq, np.zeros((m, m))]])
        rhs = np.concatenate([-(qp.c_a + mu * qp.c_e), qp.b_eq])
        out.append(np.linalg.solve(kkt, rhs)[:n])
    return np.array(out)


def _opti(problem, mus):
    n, h = problem.knots, problem.step
    w = trapezoid_weights(n, h)
    L = eq29(n, h, problem.lam)
    out = []
    for mu in mus:
        opti = ca.Opti()
        y, v, a = opti.variable(n + 1), opti.variable(n + 1), opti.variable(n + 1)
        e = ca.mtimes(ca.DM(L), v)
        opti.minimize(ca.dot(ca.DM(w), a * a) + mu * ca.dot(ca.DM(w), e * e))
        opti.subject_to(y[1:] - y[:-1] == h / 2 * (v[1:] + v[:-1]))
        opti.subject_to(v[1:] - v[:-1] == h / 2 * (a[1:] + a[:-1]))
        opti.subject_to([y[0] == 0, v[0] == 0, a[0] == 0, y[n] == problem.target])
        opti.subject_to(opti.bounded(problem.lower, y, problem.upper))
        opti.solver('ipopt', {'print_time': False},
                    {'print_level': 0, 'sb': 'yes', 'tol': 1e-12})
        sol = opti.solve()
        out.append(np.concatenate([sol.value(y), sol.value(v), sol.value(a)]))
    return np.array(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=5, help='timing rounds (median)')
    parser.add_argument('--opti-mus', type=int, default=200,
                        help='how many of the 200 weights Opti + ipopt solves (it is slow)')
    args = parser.parse_args(argv)
    if args.repeats < 1 or not 1 <= args.opti_mus <= 200:
        parser.error('--repeats must be >= 1 and --opti-mus in 1..200')
    problem = DesignProblem()
    mus = np.concatenate([[0.0], np.logspace(-2, 6, 199)])
    t0 = time.perf_counter()
    designer = TrajectoryDesigner(problem)
    build = time.perf_counter() - t0

    t_floor, z_floor = _timed(lambda: _floor(designer, mus), args.repeats)
    t_kkt, z_kkt = _timed(lambda: _kkt(designer, mus), args.repeats)
    t_solve, d_solve = _timed(lambda: [designer.solve(mu) for mu in mus], args.repeats)
    t_sweep, d_sweep = _timed(lambda: designer.sweep(mus), args.repeats)
    opti_mus = mus[np.linspace(0, 199, args.opti_mus).astype(int)]
    t_opti, z_opti = _timed(lambda: _opti(problem, opti_mus), 1)

    upper = np.where(problem.times <= 0.6, 2.0, 5.0)
    bound_designer = TrajectoryDesigner(DesignProblem(upper=upper))
    bound_designer.solve(10.0)      # first call builds the qrqp instance
    t_bound, d_bound = _timed(lambda: bound_designer.solve(10.0), max(args.repeats, 20))

    z_solve = np.array([d.z for d in d_solve])
    z_sweep = np.array([d.z for d in d_sweep])
    idx = np.linspace(0, 199, args.opti_mus).astype(int)
    diffs = {'kkt': np.max(np.abs(z_kkt - z_floor)),
             'solve': np.max(np.abs(z_solve - z_floor)),
             'sweep': np.max(np.abs(z_sweep - z_floor)),
             'opti': np.max(np.abs(z_opti - z_floor[idx]))}
    per = {'floor': t_floor / 200, 'kkt': t_kkt / 200, 'solve': t_solve / 200,
           'opti': t_opti / len(opti_mus)}
    print(f'problem: N={problem.knots}, {3 * (problem.knots + 1)} variables, estimator '
          f'{problem.estimator}, lambda={problem.lam}; designer build {build * 1e3:.1f} ms')
    print(f'{"method":<34}{"per design":>14}{"vs floor":>10}{"max |dz| vs floor":>20}')
    rows = [('floor: reduced Cholesky per mu', per['floor'], 0.0),
            ('dense full KKT solve per mu', per['kkt'], diffs['kkt']),
            ('CasADi Opti + ipopt built per mu', per['opti'], diffs['opti']),
            ('TrajectoryDesigner.solve(mu)', per['solve'], diffs['solve'])]
    for name, t, dz in rows:
        print(f'{name:<34}{t * 1e6:>11.1f} us{t / per["floor"]:>9.2f}x{dz:>20.2e}')
    print(f'{"sweep(200 mu), whole sweep":<34}{t_sweep * 1e3:>11.3f} ms'
          f'{t_sweep / t_floor:>9.2f}x{diffs["sweep"]:>20.2e}')
    print(f'sweep vs Opti+ipopt for the same 200 mu: {per["opti"] * 200 / t_sweep:.0f}x faster')
    print(f'solve(mu) with a binding bound ({d_bound.solver_path}): {t_bound * 1e6:.0f} us')
    ok = max(diffs.values()) <= 1e-8
    print(f'same numbers to 1e-8: {"yes" if ok else "NO"}')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
