#!/usr/bin/env python3
"""Benchmark of the whole study: the offline engine vs the baseline a user would write.

(a) ``experiment --offline``'s engine (analysis.study.offline_study.run_offline_study): the
    paper's four pole pairs, the 41-point mu sweep, the best mu refined to 1e-6 relative,
    the closed-loop-optimal reference; timed end to end (designer set-up included).
(b) the baseline a user would write, in the same run: CasADi Opti + ipopt built per mu
    (trapezoidal collocation, Eq. 27, objective Eq. 23 with Eq. 29) and scipy solve_ivp per
    1 ms zero-order-hold step of Eqs. (7)-(9) for each flight, its own cost and error code.
    It is timed on ``--baseline-flights`` flights spread over the pole pairs and the sweep;
    the full-study baseline time is that per-flight time times the flights the baseline
    study needs (sweep + the scipy bounded-Brent search to 1e-6 in log mu that the engine
    itself runs, same evaluation count; the closed-loop optimum is beyond the paper and not
    in the baseline). ``--full``
    times every sweep flight of the baseline. Engine runs and baseline flights alternate in
    one run, so both see the same machine load; both numbers are compared flight by flight.
(c) optionally (``--graph``) the full study through the live graph (``experiment``):
    wall time and flights per second.

Run after ``source install/setup.bash``:  python benchmarks/study.py [--graph]
"""
import argparse
import json
import math
import pathlib
import re
import subprocess
import sys
import tempfile
import time

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

M, D, G, DT = 0.54, 0.12164, 9.81, 1e-3


def baseline_design(mu: float, lam: float, n: int = 60, horizon: float = 1.0,
                    target: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
    """Opti + ipopt, built for this mu: knot y and v of Eq. (23) with Eq. (29)."""
    h = horizon / n
    opti = ca.Opti()
    y, v, a = opti.variable(n + 1), opti.variable(n + 1), opti.variable(n + 1)
    opti.subject_to(y[1:] - y[:-1] == h / 2 * (v[1:] + v[:-1]))
    opti.subject_to(v[1:] - v[:-1] == h / 2 * (a[1:] + a[:-1]))
    opti.subject_to([y[0] == 0, v[0] == 0, a[0] == 0, y[n] == target])
    opti.subject_to(opti.bounded(0, y, target))
    w = np.full(n + 1, h)
    w[0] = w[-1] = h / 2
    # Eq. (29) by the trapezoid rule over knots 0..k: e = L v
    lag = np.subtract.outer(np.arange(n + 1), np.arange(n + 1))
    big_l = np.where(lag >= 0, h * np.exp(lam * h * np.maximum(lag, 0)), 0.0)
    big_l[:, 0] *= 0.5
    big_l[np.arange(1, n + 1), np.arange(1, n + 1)] *= 0.5
    big_l[0, 0] = 0.0
    e = ca.mtimes(ca.DM(big_l), v)
    opti.minimize(ca.dot(ca.DM(w), a * a) + mu * ca.dot(ca.DM(w), e * e))
    opti.solver('ipopt', {'print_time': False},
                {'print_level': 0, 'tol': 1e-12, 'sb': 'yes'})
    sol = opti.solve()
    return np.array(sol.value(y)).ravel(), np.array(sol.value(v)).ravel()


def baseline_fly(y: np.ndarray, v: np.ndarray, poles: tuple) -> tuple[float, float]:
    """Reference at 1 kHz (quadratic between knots), ZOH control, solve_ivp per step."""
    n = y.size - 1
    h = 1.0 / n
    t = np.arange(1001) * DT
    seg = np.minimum((t / h).astype(int), n - 1)
    tau = t - seg * h
    ref = y[seg] + v[seg] * tau + (v[seg + 1] - v[seg]) * tau ** 2 / (2 * h)
    p1, p2 = poles
    k1, k2 = M * p1 * p2, -M * (p1 + p2)
    s = np.zeros(6)
    cost, alt = 0.0, [0.0]
    for k in range(1000):
        x, yy, q, xd, yd, qd = s
        total = -k1 * yy - k2 * yd + k1 * ref[k] + M * G
        # PD on x and q (Eqs. 15-16) is zero in the nominal study: u1 = u2
        u1 = u2 = total / 2

        def rhs(_t, st, u1=u1, u2=u2):
            return [st[3], st[4], st[5], -math.sin(st[2]) * (u1 + u2) / M,
                    math.cos(st[2]) * (u1 + u2) / M - G, (u2 - u1) / (M * D)]
        acc = rhs(0.0, s)[3:]
        cost += DT * (acc[0] ** 2 + acc[1] ** 2 + acc[2] ** 2)
        s = solve_ivp(rhs, (0.0, DT), s, rtol=1e-11, atol=1e-13).y[:, -1]
        alt.append(s[1])
    err = (ref - np.array(alt)) ** 2
    return cost, float(DT * (err.sum() - 0.5 * (err[0] + err[-1])))


def run_graph(out: pathlib.Path) -> dict:
    from analysis.graph.graph_launch import executable
    start = time.perf_counter()
    proc = subprocess.run([executable('analysis', 'experiment'), '--out', str(out)],
                          capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(proc.stdout[-2000:] + proc.stderr[-2000:])
    flights = int(re.search(r'(\d+) flights through the graph', proc.stdout).group(1))
    return {'wall_s': wall, 'flights': flights, 'flights_per_s': flights / wall}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--baseline-flights', type=int, default=8,
                        help='baseline flights to time (default 8)')
    parser.add_argument('--full', action='store_true', help='run every baseline flight')
    parser.add_argument('--repeats', type=int, default=5,
                        help='warm offline engine runs after the cold one (default 5)')
    parser.add_argument('--graph', action='store_true',
                        help='also run the full study through the live graph')
    args = parser.parse_args()
    from analysis.paper import offline_flights
    from analysis.paper.frontier import flight_metrics
    from analysis.study import offline_study

    start = time.perf_counter()
    run = offline_study.run_offline_study()
    engine_s = time.perf_counter() - start          # cold: first run in this process
    # the planner core's set-up of the four designers (CasADi formulation, null space, pencil)
    offline_flights._designer.cache_clear()
    start = time.perf_counter()
    with offline_study.single_thread_blas():      # as inside run_offline_study
        for law in offline_study.StudySettings().laws():
            offline_study.designer_for(offline_study.StudySettings().problem(law))
    setup_s = time.perf_counter() - start
    settings = offline_study.StudySettings()
    sweep = settings.sweep_mus()
    keys = [(p, float(mu)) for p in offline_study.STUDY_POLES for mu in sweep]
    if not args.full:
        idx = np.linspace(0, len(keys) - 1, args.baseline_flights).round().astype(int)
        keys = [keys[i] for i in idx]
    # warm engine runs and baseline flights alternate, so both see the same machine load
    # (each baseline flight is timed with the default BLAS threads and with one thread, as
    # the engine runs; the faster median is the baseline, so the speed-up is not flattered)
    warm, warm_plain, base_t, base_t1, base_out = [], [], [], [], []
    chunks = np.array_split(np.arange(len(keys)), args.repeats)
    for chunk in chunks:
        start = time.perf_counter()
        run = offline_study.run_offline_study()
        warm.append(time.perf_counter() - start)
        start = time.perf_counter()
        offline_study.run_offline_study(offline_study.StudySettings(optimal=False))
        warm_plain.append(time.perf_counter() - start)
        for i in chunk:
            poles, mu = keys[i]
            start = time.perf_counter()
            y, v = baseline_design(mu, max(poles))
            base_out.append(baseline_fly(y, v, poles))
            base_t.append(time.perf_counter() - start)
            with offline_study.single_thread_blas():
                start = time.perf_counter()
                baseline_fly(*baseline_design(mu, max(poles)), poles)
                base_t1.append(time.perf_counter() - start)
    warm_s, plain_s = float(np.median(warm)), float(np.median(warm_plain))
    metrics = [flight_metrics(r) for r in run.records]
    # flights the baseline study needs: the sweep plus the bounded-Brent search to 1e-6 in
    # log mu, which is the engine's own search (analysis.study.sequence.search_best_mu);
    # counted there
    search_evals = dict(run.evaluations)
    baseline_count = sum(sweep.size + n for n in search_evals.values())

    # baseline numbers against the engine's for the same (poles, mu)
    by_key = {(tuple(m.poles), m.mu): m for m in metrics if m.mu is not None}
    rel_j, rel_e = [], []
    for (poles, mu), (j, e) in zip(keys, base_out, strict=True):
        ref = by_key[(poles, mu)]
        rel_j.append(abs(j - ref.actual_J) / ref.actual_J)
        rel_e.append(abs(e - ref.actual_E) / ref.actual_E)
    per_flight_threads = {'default': float(np.median(base_t)),
                          'one_thread': float(np.median(base_t1))}
    per_flight = min(per_flight_threads.values())
    baseline_s = per_flight * baseline_count
    result = {
        'engine_cold_s': engine_s, 'designer_setup_s': setup_s,
        'engine_warm_s': warm_s, 'engine_warm_runs_s': warm,
        'engine_warm_without_optimum_s': plain_s,
        'engine_flights': len(run.records),
        'baseline_flights_timed': len(keys), 'baseline_s_per_flight': per_flight,
        'baseline_s_per_flight_by_blas_threads': per_flight_threads,
        'baseline_study_flights': baseline_count, 'baseline_search_evals': {
            str(k): v for k, v in search_evals.items()},
        'baseline_study_s': baseline_s, 'speedup_cold': baseline_s / engine_s,
        'speedup_setup_plus_study': baseline_s / (setup_s + plain_s),
        'speedup_warm_same_work': baseline_s / plain_s,
        'max_rel_diff_actual_J': max(rel_j), 'max_rel_diff_actual_E': max(rel_e),
        'best_mu': {str(k): v for k, v in run.best_mu.items()}}
    print(f'offline engine: full study {engine_s:.3f} s cold (first run in the process); '
          f'designer set-up {setup_s:.3f} s; warm {warm_s:.3f} s with the optimum, '
          f'{plain_s:.3f} s without (median of {args.repeats}); {len(run.records)} flights')
    print(f'baseline (Opti+ipopt per mu, solve_ivp per flight): {per_flight:.3f} s per '
          f'flight x {baseline_count} flights = {baseline_s:.1f} s (per flight '
          f'{per_flight_threads["default"]:.3f} s default BLAS threads, '
          f'{per_flight_threads["one_thread"]:.3f} s one thread; the faster is used)')
    print(f'speed-up (same work as the baseline): {result["speedup_warm_same_work"]:.0f}x '
          f'warm, {result["speedup_setup_plus_study"]:.0f}x incl. designer set-up, '
          f'{result["speedup_cold"]:.0f}x cold first run; same numbers: max relative difference '
          f'actual cost {max(rel_j):.2e}, actual error {max(rel_e):.2e} over {len(keys)} '
          'flights')
    if args.graph:
        with tempfile.TemporaryDirectory() as tmp:
            result['graph'] = run_graph(pathlib.Path(tmp))
        g = result['graph']
        print(f'graph: full study {g["wall_s"]:.1f} s, {g["flights"]} flights, '
              f'{g["flights_per_s"]:.2f} flights/s')
    print(json.dumps(result))
    return 0


if __name__ == '__main__':
    sys.exit(main())
