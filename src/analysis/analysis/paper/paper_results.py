"""The paper's Results 1-3 (Section VI) evaluated with numbers across the controllers of a law.

Results are checked within each law family (all ``lqr_poles`` controllers, all ``pid``
ones, ...), controllers ordered by their speed |lambda| (lambda = the equivalent first-order
eigenvalue, Eq. 28; the slower pole for the paper's law). Each result is a measure per
controller and a monotonicity check across the ordered controllers:

- Result 1, 'the designed cost becomes closer to the real cost': the mean relative cost gap
  ``|actual_J - J_design| / J_design`` over the mu flown for every controller (the common
  sweep; all weighted-sum flights if fewer than three are common); holds when it decreases
  strictly with pole speed.
- Result 2, 'the best compromise lies closer to the head of the design front': the best
  point's relative design-cost sacrifice ``(J_design(best) - J_design(0)) / J_design(0)``,
  i.e. its normalised distance from the head (mu = 0) along the design front; holds when it
  decreases strictly with pole speed.
- Result 3, 'the spring becomes more stubborn': the spring constant k of Eq. (34); holds
  when it increases strictly with pole speed.

'By how much' is the smallest ratio between neighbouring controllers (> 1 where it holds).
"""
import math

from analysis.paper.frontier import ControllerAnalysis


def cost_gap(c: ControllerAnalysis, mus: set | None = None) -> float:
    """Result 1 measure: mean relative gap between actual and designed cost over the sweep.

    ``mus`` restricts the mean to those mu (the sweep common to every controller).
    """
    gaps = [abs(f.actual_J - f.J_design) / f.J_design for f in c.sweep
            if f.J_design > 0.0 and (mus is None or f.mu in mus)]
    return sum(gaps) / len(gaps) if gaps else math.nan


def head_distance(c: ControllerAnalysis) -> float:
    """Result 2 measure: relative design-cost sacrifice of the best compromise vs mu = 0."""
    if c.head is None or not c.head.J_design > 0.0:
        return math.nan
    return (c.best.J_design - c.head.J_design) / c.head.J_design


def spring_k(c: ControllerAnalysis) -> float:
    """Result 3 measure: the spring constant k of Eq. (34) (NaN when not available)."""
    return c.spring.k if c.spring is not None else math.nan


def _trend(values: list[float], increasing: bool) -> dict:
    """Monotonicity of ``values`` (ordered by pole speed) and its smallest neighbour ratio."""
    finite = all(math.isfinite(v) for v in values)
    ratios = []
    for lo, hi in zip(values, values[1:], strict=False):
        if increasing:
            ratios.append(hi / lo if lo != 0.0 else math.inf)
        else:
            ratios.append(lo / hi if hi != 0.0 else math.inf)
    holds = finite and len(values) >= 2 and all(r > 1.0 for r in ratios)
    return {'holds': bool(holds), 'min_ratio': min(ratios) if ratios else math.nan,
            'ratios': ratios}


def evaluate_by_law(controllers: list[ControllerAnalysis]) -> dict[str, dict]:
    """Results 1-3 of each law family: {law: :func:`evaluate_results` of its controllers}."""
    families: dict[str, list[ControllerAnalysis]] = {}
    for c in controllers:
        families.setdefault(c.law, []).append(c)
    return {law: evaluate_results(cs) for law, cs in families.items()}


def evaluate_results(controllers: list[ControllerAnalysis]) -> dict:
    """Results 1-3 with their numbers; ``controllers`` in any order (sorted by |lambda|)."""
    ordered = sorted(controllers, key=lambda c: (abs(c.lam), c.controller_id))
    lambdas = [c.lam for c in ordered]
    common = set.intersection(*(set(c.mus.tolist()) for c in ordered))
    common = common if len(common) >= 3 else None
    out = {}
    for key, measure, increasing, name, text in (
            ('result1', lambda c: cost_gap(c, common), False, 'mean_relative_cost_gap',
             'design front closer to the pseudo front for faster poles'),
            ('result2', head_distance, False, 'best_relative_design_cost_sacrifice',
             'best compromise closer to the head (mu = 0) of the design front'),
            ('result3', spring_k, True, 'spring_k', 'spring constant k grows with pole speed')):
        values = [measure(c) for c in ordered]
        trend = _trend(values, increasing)
        out[key] = {'holds': trend['holds'], 'statement': text, 'measure': name,
                    'law': ordered[0].law, 'lambda': lambdas,
                    'controller_ids': [c.controller_id for c in ordered], 'values': values,
                    'direction': 'increasing' if increasing else 'decreasing',
                    'min_neighbour_ratio': trend['min_ratio'],
                    'neighbour_ratios': trend['ratios']}
    return out


def per_controller_results(c: ControllerAnalysis, by_law: dict) -> dict:
    """The slice of its family's results (:func:`evaluate_by_law`) for controller ``c``."""
    out = {}
    for key, res in by_law.get(c.law, {}).items():
        ids = res['controller_ids']
        idx = ids.index(c.controller_id) if c.controller_id in ids else None
        out[key] = {'holds': res['holds'], 'measure': res['measure'],
                    'value': res['values'][idx] if idx is not None else math.nan,
                    'min_neighbour_ratio': res['min_neighbour_ratio']}
    return out
