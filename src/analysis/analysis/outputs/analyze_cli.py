"""``analyze BAG... --out DIR``: the study's numbers, figures and report from MCAP bags alone.

Reads every flight of the bags (:func:`analysis.bags.bag_reader.read_bag`), computes per flight the
design point (Eq. 32, checked against the recorded Path) and the actual point (Eq. 11 and the
actual error), per controller the fronts, best compromise and spring (Eq. 34), the paper's
Results 1-3, re-flies every recorded reference offline (graph vs offline difference), and
writes summary.json, front_<poles>.csv, figures (PNG+SVG) and report.md into DIR. Damaged
input is named, what is intact is used, and the summary says it is incomplete.
"""
import argparse
import math
import pathlib
import sys

import numpy as np
from pareto_planner.planning import design_problem

from analysis.bags.flight_record import FlightRecord
from analysis.outputs import figures, report
from analysis.paper import offline_flights
from analysis.paper.frontier import (
    FlightMetrics,
    analyse_controller,
    flight_metrics,
    group_by_controller,
)
from analysis.paper.paper_results import evaluate_by_law
from quad_sim import plant, tracking


def graph_vs_offline(records: list[FlightRecord], metrics: list[FlightMetrics]) -> dict:
    """Re-fly every recorded reference offline; the largest differences to the recording."""
    if not records:
        return {'flights': 0}
    refs, laws = [], []
    for rec in records:
        idx = np.clip(np.searchsorted(rec.reference_t_ns, rec.t_ns), 0,
                      rec.reference_t_ns.size - 1)
        ch = np.zeros((idx.size, 3))
        ch[:, 0] = rec.reference_z[idx]
        if rec.reference_rates is not None:
            ch[:, 1:] = rec.reference_rates[idx]
        refs.append(ch)
        laws.append(rec.law())
    lengths = {r.shape[0] for r in refs}
    out = {'flights': len(records), 'max_cost_diff': 0.0, 'max_error_diff': 0.0,
           'max_state_diff': 0.0, 'max_thrust_diff': 0.0}
    for length in lengths:
        rows = [i for i, r in enumerate(refs) if r.shape[0] == length]
        groups: dict = {}
        for i in rows:      # one batch per controller model (the split uses its mass)
            groups.setdefault(laws[i].model, []).append(i)
        for model_rows in groups.values():
            _refly(records, metrics, refs, laws, model_rows, out)
    return out


def _refly(records, metrics, refs, laws, rows, out) -> None:
    """Re-fly ``rows`` in one batch and fold their differences into ``out``."""
    if rows:
        flown = offline_flights.fly_references(np.stack([refs[i] for i in rows]),
                                             [laws[i] for i in rows])
        for j, i in enumerate(rows):
            dt = (records[i].t_ns[1] - records[i].t_ns[0]) * 1e-9
            cost = float(tracking.actual_cost(flown.acc[j], dt))
            err = float(tracking.actual_error(flown.reference[j], flown.state[j, :, plant.Y],
                                              dt))
            out['max_cost_diff'] = max(out['max_cost_diff'], abs(cost - metrics[i].actual_J))
            out['max_error_diff'] = max(out['max_error_diff'], abs(err - metrics[i].actual_E))
            out['max_state_diff'] = max(out['max_state_diff'], float(np.max(np.abs(
                flown.state[j] - records[i].state))))
            out['max_thrust_diff'] = max(out['max_thrust_diff'], float(np.max(np.abs(
                flown.thrust[j] - records[i].thrust))))


def analyse(records: list[FlightRecord], out_dir: str | pathlib.Path, meta: dict,
            problems: list[str] | None = None, skipped: list[str] | None = None,
            compare_estimators: bool = True, graph_check: bool = True,
            draw: bool = True) -> dict:
    """The whole analysis of a set of flights; writes every output and returns the summary."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    problems = list(problems or [])
    skipped = list(skipped or [])
    metrics, used = [], []
    for rec in records:
        try:
            m = flight_metrics(rec)
        except (ValueError, KeyError) as exc:
            skipped.append(f'{rec.bag}: flight {rec.flight_id} skipped: {exc}')
            continue
        problems += [f'{rec.bag}: flight {rec.flight_id}: {p}' for p in m.problems]
        metrics.append(m)
        used.append(rec)
    controllers = []
    for group in group_by_controller(metrics):
        try:
            controllers.append(analyse_controller(group))
        except ValueError as exc:
            skipped.append(f'controller {group[0].controller_id} skipped: {exc}')
    if not controllers:
        raise ValueError('no analysable flight in the input: ' + '; '.join(skipped + problems))
    results = evaluate_by_law(controllers)
    estimator = sorted({m.estimator for m in metrics if m.estimator})
    first = used[0].design
    meta = {'estimator': estimator[0] if len(estimator) == 1 else estimator,
            'knots': int(float(first.get('knots', 0))) or None,
            'rate_hz': float(first.get('sample_rate', math.nan)), **meta}
    if graph_check:
        meta['graph_vs_offline'] = graph_vs_offline(used, metrics)
    comparison = None
    if compare_estimators:
        demo = figures.demo_controller(controllers)
        demo_record = next(r for r in used if r.controller_id == demo.controller_id)
        law = demo_record.law()
        problem = design_problem(law, knots=meta['knots'] or 60)
        comparison = offline_flights.estimator_comparison(law, problem, demo.mus)
    figs = figures.all_figures(controllers, {(r.bag, r.flight_id): r for r in used}, out,
                               comparison) if draw else {}
    summary = report.build_summary(controllers, results, meta, problems, skipped)
    for c in controllers:
        report.write_csv(c, out)
    report.write_summary(summary, out)
    report.write_report(summary, figs, out)
    return summary


def add_analysis_options(parser: argparse.ArgumentParser) -> None:
    """Options of the analysis that ``analyze`` and ``experiment`` share."""
    parser.add_argument('--no-estimators', action='store_true',
                        help='skip the offline eq24/eq29/eq30 comparison figure')
    parser.add_argument('--no-graph-check', action='store_true',
                        help='skip re-flying the recorded references offline')


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``analyze``."""
    parser = argparse.ArgumentParser(
        prog='analyze', description='Analyse study bags (MCAP): design and pseudo fronts, best '
        'compromise, spring constant (Eq. 34), Results 1-3, figures and report.md.')
    parser.add_argument('bags', nargs='+', metavar='BAG', help='MCAP bag file(s) of the study')
    parser.add_argument('--out', default='results', help='output folder (default: results)')
    add_analysis_options(parser)
    parser.add_argument('--no-figures', action='store_true',
                        help='write summary.json, CSVs and report.md but no figures')
    args = parser.parse_args(argv)
    from analysis.bags.bag_reader import read_bags
    records, problems, skipped, bags = [], [], [], []
    present = []
    for bag in args.bags:          # an MCAP file or a rosbag2 folder (the recorder's default)
        if not pathlib.Path(bag).exists():
            skipped.append(f'{bag}: no such file or folder')
            print(f'analyze: {bag}: no such file or folder, skipped', file=sys.stderr)
        else:
            present.append(bag)
    try:
        read = read_bags(present)      # a bag or a flight given twice is counted once
    except Exception as exc:  # noqa: BLE001 - any unreadable input is named, nothing written
        print(f'analyze: unreadable input: {exc}', file=sys.stderr)
        return 2
    for bag, contents in zip(present, read, strict=True):
        bags.append(str(bag))
        for p in contents.problems:
            problems.append(f'{bag}: {p}')
            print(f'analyze: {bag}: {p}', file=sys.stderr)
        if contents.truncated:
            problems.append(f'{bag}: truncated; intact flights used')
        records += contents.flights
    if not records:
        print('analyze: no usable flight in ' + ', '.join(args.bags) + ': '
              + '; '.join(skipped + problems), file=sys.stderr)
        return 2
    try:
        summary = analyse(records, args.out, {'bags': bags, 'source': 'bags'}, problems,
                          skipped, compare_estimators=not args.no_estimators,
                          graph_check=not args.no_graph_check, draw=not args.no_figures)
    except ValueError as exc:
        print(f'analyze: {exc}', file=sys.stderr)
        return 2
    out = pathlib.Path(args.out)
    state = 'complete' if summary['complete'] else 'INCOMPLETE (see problems in summary.json)'
    print(f'analyze: {len(records)} flights, {len(summary["controllers"])} controllers, '
          f'{state}; report: {out / "report.md"}')
    return 0 if summary['complete'] else 1


if __name__ == '__main__':
    sys.exit(main())
