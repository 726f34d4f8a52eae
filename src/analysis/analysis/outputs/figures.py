"""Figures of the study: the paper's Figs. 4-8, 9-14, 17-18 and the beyond-the-paper ones.

Every function draws with matplotlib's Agg backend, writes PNG and SVG into ``out_dir`` and
returns ``{'files': [...], 'data': {...}}``: the numbers it plotted, so tests check data, not
pixels.
"""
import math
import os
import pathlib

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from analysis.bags.flight_record import FlightRecord  # noqa: E402
from analysis.paper.frontier import ControllerAnalysis  # noqa: E402
from quad_sim import plant  # noqa: E402

#: Paper figure numbers per pole pair: (fronts, best compromise on the design front).
PAPER_FIGURES = {(-20.0, -200.0): (6, 8), (-10.0, -100.0): (9, 12),
                 (-30.0, -300.0): (10, 13), (-50.0, -500.0): (11, 14)}
DEMO_POLES = (-20.0, -200.0)


def _paper_name(c: ControllerAnalysis, slot: int, stem: str) -> str:
    """File name of a per-controller figure: 'figNN_' (the paper's, for its law) + stem_tag."""
    paper = PAPER_FIGURES.get(tuple(c.poles), (None, None)) if (
        c.law == 'lqr_poles' and c.poles) else (None, None)
    num = paper[slot]
    return (f'fig{num:02d}_' if num else '') + f'{stem}_{c.tag}'


def _save(fig, out_dir: str | os.PathLike, name: str) -> list[str]:
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for ext in ('png', 'svg'):
        path = out / f'{name}.{ext}'
        fig.savefig(path, dpi=110 if ext == 'png' else None, bbox_inches='tight')
        files.append(str(path))
    plt.close(fig)
    return files


def demo_controller(controllers: list[ControllerAnalysis]) -> ControllerAnalysis:
    """The paper's demo controller (lqr_poles -20, -200) if analysed, else the first one."""
    for c in controllers:
        if c.law == 'lqr_poles' and c.poles == DEMO_POLES:
            return c
    return controllers[0]


def _pick_mus(c: ControllerAnalysis, count: int = 6) -> list[float]:
    """Pick mu = 0, the best compromise and log-spread sweep values, at most ``count``."""
    mus = c.mus
    pos = mus[mus > 0.0]
    picks = {0.0, float(c.best.mu)} if 0.0 in mus else {float(c.best.mu)}
    if pos.size:
        for target in np.geomspace(pos[0], pos[-1], max(count - len(picks), 1)):
            picks.add(float(pos[np.argmin(np.abs(np.log(pos) - np.log(target)))]))
    return sorted(picks)[:count + 1]


def _records_for(c: ControllerAnalysis, records: dict, mus: list[float]) -> list[FlightRecord]:
    by_mu = {f.mu: f for f in c.sweep}
    return [records[(by_mu[mu].bag, by_mu[mu].flight_id)] for mu in mus
            if (by_mu[mu].bag, by_mu[mu].flight_id) in records]


def trajectories(c: ControllerAnalysis, records: dict, out_dir, actual: bool) -> dict:
    """Fig. 4 (designed references) or Fig. 5 (actual altitudes) for several mu."""
    mus = _pick_mus(c)
    recs = _records_for(c, records, mus)
    fig, ax = plt.subplots(figsize=(6, 4))
    data = {'controller': c.label, 'mu': [], 't': [], 'z': []}
    for rec in recs:
        if actual:
            t, z = rec.t_ns * 1e-9, rec.state[:, plant.Y]
        else:
            t, z = rec.reference_t_ns * 1e-9, rec.reference_z
        ax.plot(t, z, label=f'mu = {rec.mu:.3g}')
        data['mu'].append(rec.mu)
        data['t'].append(np.asarray(t).tolist())
        data['z'].append(np.asarray(z).tolist())
    ax.set_xlabel('t [s]')
    ax.set_ylabel('actual altitude y [m]' if actual else 'designed altitude y [m]')
    ax.set_title(f'{"Actual tracked" if actual else "Designed"} trajectories, {c.label}')
    ax.legend(fontsize=7)
    name = 'fig05_actual_trajectories' if actual else 'fig04_designed_trajectories'
    return {'files': _save(fig, out_dir, name), 'data': data}


def fronts(c: ControllerAnalysis, out_dir) -> dict:
    """Figs. 6, 9-11: design front (blue) and pseudo front (red) of one controller."""
    d, p = c.design_front, c.pseudo_front
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(d[:, 0], d[:, 1], 'b.-', label='design front (J_design, E_design)')
    ax.plot(p[:, 0], p[:, 1], 'r.-', label='pseudo front (actual cost, actual error)')
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.set_xlabel('cost [m^2/s^3]')
    ax.set_ylabel('dynamic state error [m^2 s]')
    ax.set_title(f'Pareto fronts, {c.label}')
    ax.legend(fontsize=7)
    return {'files': _save(fig, out_dir, _paper_name(c, 0, 'fronts')),
            'data': {'controller': c.label, 'mu': c.mus.tolist(), 'design': d.tolist(),
                     'pseudo': p.tolist()}}


def neck(c: ControllerAnalysis, out_dir) -> dict:
    """Fig. 7: the 'neck' of the pseudo front, from the head past the least actual cost."""
    p = c.pseudo_front
    i_best = int(np.argmin(p[:, 0]))
    head = p[0, 0]
    keep = [i for i in range(len(p)) if p[i, 0] <= head * 1.02 or i <= i_best]
    zoom = p[keep]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(zoom[:, 0], zoom[:, 1], 'r.-')
    ax.plot([p[i_best, 0]], [p[i_best, 1]], 'k*', ms=12, label='least actual cost')
    ax.set_xlabel('actual cost')
    ax.set_ylabel('actual error')
    ax.set_title(f'Neck of the pseudo front, {c.label}')
    ax.legend(fontsize=7)
    return {'files': _save(fig, out_dir, 'fig07_pseudo_front_neck'),
            'data': {'controller': c.label, 'pseudo': zoom.tolist(),
                     'best': p[i_best].tolist()}}


def best_on_design(c: ControllerAnalysis, out_dir) -> dict:
    """Figs. 8, 12-14: the best compromise marked on the design front."""
    d = c.design_front
    best = [c.best.J_design, c.best.E_design]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(d[:, 0], d[:, 1], 'b.-', label='design front')
    ax.plot([best[0]], [best[1]], 'k*', ms=12, label=f'best compromise, mu = {c.best.mu:.6g}')
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.set_xlabel('J_design')
    ax.set_ylabel('E_design')
    ax.set_title(f'Best compromise on the design front, {c.label}')
    ax.legend(fontsize=7)
    return {'files': _save(fig, out_dir, _paper_name(c, 1, 'best')),
            'data': {'controller': c.label, 'design': d.tolist(), 'best': best,
                     'mu_best': c.best.mu}}


def spring_geometry(c: ControllerAnalysis, out_dir) -> dict:
    """Fig. 17: 2b = actual cost at mu = 0, a = its largest decrease (Eq. 34)."""
    p = c.pseudo_front
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(p[:, 0], p[:, 1], 'r.-', label='pseudo front')
    data = {'controller': c.label, 'pseudo': p.tolist(), 'a': math.nan, 'two_b': math.nan}
    if c.spring is not None and c.head is not None:
        ax.axvline(c.head.actual_J, color='g', ls='--', label=f'2b = {2 * c.spring.b:.6g}')
        ax.axvline(c.best.actual_J, color='m', ls=':', label=f'2b - a, a = {c.spring.a:.6g}')
        data.update(a=c.spring.a, two_b=2.0 * c.spring.b, k=c.spring.k)
    margin = 0.5 * (data['a'] if math.isfinite(data['a']) else 1.0)
    ax.set_xlim(c.best.actual_J - margin, (c.head.actual_J if c.head else p[0, 0]) + margin)
    ax.set_xlabel('actual cost')
    ax.set_ylabel('actual error')
    ax.set_title(f'Spring model geometry, {c.label}')
    ax.legend(fontsize=7)
    return {'files': _save(fig, out_dir, 'fig17_spring_geometry'), 'data': data}


def spring_constants(controllers: list[ControllerAnalysis], out_dir) -> dict:
    """Fig. 18: spring constant k (Eq. 34) against |lambda|, one series per law family."""
    cs = sorted(controllers, key=lambda c: abs(c.lam))
    families: dict[str, list[ControllerAnalysis]] = {}
    for c in cs:
        families.setdefault(c.law, []).append(c)
    fig, ax = plt.subplots(figsize=(6, 4))
    series = {}
    for law, members in families.items():
        lam = [abs(c.lam) for c in members]
        k = [c.spring.k if c.spring else math.nan for c in members]
        ax.plot(lam, k, 'o-', label=law)
        series[law] = {'abs_lambda': lam, 'k': k, 'controllers': [c.label for c in members]}
    ax.set_yscale('log')
    ax.set_xlabel('|lambda| (equivalent eigenvalue, Eq. 28)')
    ax.set_ylabel('spring constant k')
    ax.set_title('Spring model of the pseudo fronts (Eq. 34)')
    ax.legend(fontsize=7)
    return {'files': _save(fig, out_dir, 'fig18_spring_constants'),
            'data': {'abs_lambda': [abs(c.lam) for c in cs],
                     'k': [c.spring.k if c.spring else math.nan for c in cs],
                     'controllers': [c.label for c in cs], 'by_law': series}}


def optimal_reference(controllers: list[ControllerAnalysis], out_dir) -> dict:
    """Beyond the paper: the closed-loop-optimal reference on each pseudo front."""
    fig, axes = plt.subplots(1, len(controllers), figsize=(4 * len(controllers), 3.6),
                             squeeze=False)
    data = []
    for ax, c in zip(axes[0], controllers, strict=True):
        p = c.pseudo_front
        ax.plot(p[:, 0], p[:, 1], 'r.-', label='pseudo front')
        ax.plot([c.best.actual_J], [c.best.actual_E], 'k*', ms=10, label='best compromise')
        entry = {'controller': c.label, 'best': [c.best.actual_J, c.best.actual_E],
                 'optimal': None}
        if c.optimal is not None:
            ax.plot([c.optimal.actual_J], [c.optimal.actual_E], 'gD', label='closed-loop optimal')
            entry['optimal'] = [c.optimal.actual_J, c.optimal.actual_E]
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_title(f'{c.label}', fontsize=8)
        ax.set_xlabel('actual cost')
        ax.legend(fontsize=6)
        data.append(entry)
    axes[0][0].set_ylabel('actual error')
    return {'files': _save(fig, out_dir, 'beyond_closed_loop_optimal'), 'data': data}


def estimators(comparison: dict, label: str, out_dir) -> dict:
    """Beyond the paper: design and pseudo fronts with the eq24, eq29 and eq30 estimators."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, style in (('eq24', 'g'), ('eq29', 'b'), ('eq30', 'm')):
        if name not in comparison:
            continue
        d = comparison[name]
        ax.plot(d['J_design'], d['E_design'], style + '.-', label=f'{name} design front')
        ax.plot(d['actual_J'], d['actual_E'], style + 'x--', label=f'{name} pseudo front')
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.set_xlabel('cost')
    ax.set_ylabel('error')
    ax.set_title(f'Estimator comparison, {label}')
    ax.legend(fontsize=6)
    return {'files': _save(fig, out_dir, 'beyond_estimators'),
            'data': {'controller': label, **comparison}}


def all_figures(controllers: list[ControllerAnalysis], records: dict, out_dir,
                comparison: dict | None = None) -> dict:
    """Every figure of the report; returns name -> {'files', 'data'}."""
    demo = demo_controller(controllers)
    out = {'fig04': trajectories(demo, records, out_dir, actual=False),
           'fig05': trajectories(demo, records, out_dir, actual=True),
           'fig07': neck(demo, out_dir), 'fig17': spring_geometry(demo, out_dir),
           'fig18': spring_constants(controllers, out_dir),
           'optimal': optimal_reference(controllers, out_dir)}
    for c in controllers:
        out[f'fronts_{c.tag}'] = fronts(c, out_dir)
        out[f'best_{c.tag}'] = best_on_design(c, out_dir)
    if comparison:
        out['estimators'] = estimators(comparison, demo.label, out_dir)
    return out
