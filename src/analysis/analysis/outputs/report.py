"""Outputs of an analysis: summary.json, one front CSV per controller, report.md.

summary.json keys: ``estimator``, ``knots``, ``rate_hz``, ``controllers`` (per controller:
law, params, controller_id, gains, poles (for laws of a pole pair, else null), lambda, k1, k2,
design/actual J and E at mu = 0 and at the best compromise, mu_best, spring a/b/k (Eq. 34),
optimal_reference, flights, results), ``results`` (Results 1-3 of the paper's law family,
``lqr_poles``, when present, else of the first family), ``results_by_law``, plus
``complete`` and ``problems`` so that a partial analysis always says so.
"""
import csv
import json
import math
import os
import pathlib

from analysis.paper.frontier import ControllerAnalysis, FlightMetrics
from analysis.paper.paper_results import per_controller_results

CSV_COLUMNS = ('mu', 'J_design', 'E_design', 'actual_J', 'actual_E', 'J_design_path',
               'E_design_path', 'flight_id', 'bag')


def _clean(value):
    """JSON-safe copy: NaN/inf -> None, tuples -> lists, numpy scalars -> floats."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, 'item') and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _point(f: FlightMetrics | None) -> dict:
    if f is None:
        return {'J_design': math.nan, 'E_design': math.nan, 'actual_J': math.nan,
                'actual_E': math.nan, 'mu': math.nan}
    return {'J_design': f.J_design, 'E_design': f.E_design, 'actual_J': f.actual_J,
            'actual_E': f.actual_E, 'mu': f.mu}


def controller_summary(c: ControllerAnalysis, by_law: dict) -> dict:
    """The summary.json object of one controller."""
    head, best = _point(c.head), _point(c.best)
    spring = c.spring
    gains = c.controller.get('gains', {})
    return {
        'law': c.law, 'params': dict(c.controller.get('params', {})),
        'controller_id': c.controller_id, 'label': c.label, 'gains': dict(gains),
        'poles': list(c.poles) if c.poles else None, 'lambda': c.lam,
        'k1': gains.get('k1', math.nan), 'k2': gains.get('k2', math.nan),
        'design_J0': head['J_design'], 'design_E0': head['E_design'],
        'actual_J0': head['actual_J'], 'actual_E0': head['actual_E'],
        'mu_best': best['mu'], 'actual_J_best': best['actual_J'],
        'actual_E_best': best['actual_E'], 'design_J_best': best['J_design'],
        'design_E_best': best['E_design'],
        'spring_a': spring.a if spring else math.nan,
        'spring_b': spring.b if spring else math.nan,
        'spring_k': spring.k if spring else math.nan,
        'optimal_reference': {
            'actual_J': c.optimal.actual_J if c.optimal else math.nan,
            'actual_E': c.optimal.actual_E if c.optimal else math.nan,
            'J_design': c.optimal.J_design if c.optimal else math.nan},
        'flights': c.flights, 'sweep_points': len(c.sweep),
        'results': per_controller_results(c, by_law),
        'csv': f'front_{c.tag}.csv', 'problems': list(c.problems)}


def build_summary(controllers: list[ControllerAnalysis], by_law: dict, meta: dict,
                  problems: list[str], skipped: list[str]) -> dict:
    """The whole summary: meta (estimator, knots, rate_hz, bags, ...) and per controller."""
    all_problems = list(problems) + [p for c in controllers for p in c.problems]
    main = by_law.get('lqr_poles') or next(iter(by_law.values()), {})
    return _clean({**meta, 'complete': not all_problems and not skipped,
                   'problems': all_problems, 'skipped': list(skipped), 'results': main,
                   'results_by_law': by_law,
                   'controllers': [controller_summary(c, by_law) for c in controllers]})


def write_csv(c: ControllerAnalysis, out_dir: str | os.PathLike) -> str:
    """One CSV of the design and pseudo front of a controller, one row per mu."""
    path = pathlib.Path(out_dir) / f'front_{c.tag}.csv'
    with open(path, 'w', newline='') as fh:
        writer = csv.writer(fh)
        writer.writerow(CSV_COLUMNS)
        for f in c.sweep:
            row = f.as_row()
            writer.writerow([repr(row[k]) if isinstance(row[k], float) else row[k]
                             for k in CSV_COLUMNS])
    return str(path)


def write_summary(summary: dict, out_dir: str | os.PathLike) -> str:
    """Write summary.json (strict JSON: NaN written as null)."""
    path = pathlib.Path(out_dir) / 'summary.json'
    path.write_text(json.dumps(summary, indent=2, allow_nan=False) + '\n')
    return str(path)


def _fmt(v) -> str:
    if v is None:
        return 'n/a'
    if isinstance(v, bool):
        return 'yes' if v else 'no'
    if isinstance(v, float):
        return f'{v:.6g}'
    return str(v)


CAPTIONS = {
    'fig04': 'Fig. 4: designed trajectories for several mu',
    'fig05': 'Fig. 5: actual tracked trajectories',
    'fig06': 'Fig. 6: design front (blue) and pseudo front (red)',
    'fig07': "Fig. 7: the 'neck' of the pseudo front",
    'fig08': 'Fig. 8: best compromise on the design front',
    'fig09': 'Fig. 9: fronts', 'fig10': 'Fig. 10: fronts', 'fig11': 'Fig. 11: fronts',
    'fig12': 'Fig. 12: best compromise', 'fig13': 'Fig. 13: best compromise',
    'fig14': 'Fig. 14: best compromise',
    'fig17': 'Fig. 17: spring model, 2b = actual cost at mu = 0, a = its largest decrease',
    'fig18': 'Fig. 18: spring constant k (Eq. 34) per controller',
    'beyond': 'Beyond the paper',
}


def _caption(stem: str) -> str:
    key = stem.split('_')[0]
    return f'{CAPTIONS.get(key, stem)} ({stem})'


def write_report(summary: dict, figures: dict, out_dir: str | os.PathLike) -> str:
    """report.md: the numbers table, Results 1-3 with their measures, and every figure."""
    out = pathlib.Path(out_dir)
    lines = ['# Pareto-frontier-based stiffness of a controller: study report', '']
    if not summary.get('complete', False):
        lines += ['**This analysis is incomplete.** Problems and skipped input:', '']
        lines += [f'- {p}' for p in summary.get('problems', []) + summary.get('skipped', [])]
        lines.append('')
    lines += [f'Estimator `{summary.get("estimator")}`, knots N = {summary.get("knots")}, '
              f'controller rate {summary.get("rate_hz")} Hz; source: '
              f'{", ".join(summary.get("bags", [])) or summary.get("source", "")}.', '']
    cols = ('label', 'lambda', 'design_J0', 'actual_J0', 'mu_best',
            'design_J_best', 'actual_J_best', 'actual_E_best', 'spring_a', 'spring_b',
            'spring_k', 'flights')
    lines += ['## Numbers per controller', '',
              '| ' + ' | '.join(cols) + ' | optimal ref actual_J |',
              '|' + '---|' * (len(cols) + 1)]
    for c in summary['controllers']:
        lines.append('| ' + ' | '.join(_fmt(c[k]) for k in cols) + ' | '
                     + _fmt(c['optimal_reference']['actual_J']) + ' |')
    lines += ['', '## The paper\'s results, with numbers', '',
              'Per law family, controllers ordered by speed |lambda|. "min neighbour ratio" is '
              'the smallest factor between neighbouring controllers in the claimed direction '
              '(> 1 where the claim holds; a family of one controller has no trend).', '']
    for law, results in summary.get('results_by_law', {}).items():
        lines += [f'### Law `{law}`', '']
        for key, res in results.items():
            vals = ', '.join(f'{_fmt(v)} (lambda {_fmt(lam)})'
                             for v, lam in zip(res['values'], res['lambda'], strict=True))
            lines.append(f'- **{key}** ({res["statement"]}): measure `{res["measure"]}` should '
                         f'be {res["direction"]} with speed: {vals}. '
                         f'**{"holds" if res["holds"] else "does not hold"}**, min neighbour '
                         f'ratio {_fmt(res["min_neighbour_ratio"])}.')
        lines.append('')
    lines += ['', 'Measures: result1 = mean over the sweep mu common to all controllers of '
              '|actual_J - J_design| / J_design; result2 = (J_design(best) - J_design(mu=0)) / '
              'J_design(mu=0), the best point\'s relative distance from the head of the design '
              'front; result3 = spring constant k of Eq. (34) with 2b = actual cost at mu = 0 '
              'and a = 2b - least actual cost.', '']
    gvo = summary.get('graph_vs_offline')
    if gvo:
        lines += ['## Graph vs offline', '',
                  f'Every recorded flight re-flown offline with its recorded reference: '
                  f'largest |difference| in actual cost {_fmt(gvo.get("max_cost_diff"))}, '
                  f'in actual error {_fmt(gvo.get("max_error_diff"))}, in the state '
                  f'trajectory {_fmt(gvo.get("max_state_diff"))} over '
                  f'{gvo.get("flights")} flights.', '']
    lines += ['## Figures', '']
    for name, fig in figures.items():
        png = [f for f in fig['files'] if f.endswith('.png')]
        if png:
            rel = os.path.relpath(png[0], out)
            caption = _caption(pathlib.Path(png[0]).stem)
            lines += [f'### {caption}', '', f'![{name}]({rel})', '']
    path = out / 'report.md'
    path.write_text('\n'.join(lines) + '\n')
    return str(path)
