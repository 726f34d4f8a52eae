"""The paper's study computed offline: design with the planner core, fly with the batch simulator.

For every pole pair: the mu sweep (Eq. 23 by the planner core), all references flown in one
batch through :func:`quad_sim.closed_loop.simulate` with the controller's own law
(:func:`altitude_lqr.control_laws.rotor_thrusts`, Eqs. 13-16), the best mu refined by a
bounded, batched scalar search in log mu, then the closed-loop-optimal reference. Every
flight is handed back as a :class:`~analysis.flight_record.FlightRecord`, the same record
the bag reader produces, so the offline and the recorded study share one analysis.
"""
import dataclasses
from dataclasses import dataclass, field
import functools
import math
import time

from altitude_lqr.gains import AltitudeGains, gains_from_poles
import numpy as np
from pareto_planner.closed_loop_optimal import closed_loop_optimal
from pareto_planner.collocation import Design, DesignProblem, TrajectoryDesigner
from pareto_planner.reference import sample_matrix
from pareto_planner.sweep import default_mus

from altitude_lqr import control_laws
from analysis.flight_record import FlightRecord
from analysis.frontier import CLOSED_LOOP_OPTIMAL, WEIGHTED_SUM
from quad_sim import closed_loop, interface, plant, tracking

#: The study's four eigenvalue pairs (experiment spec).
STUDY_POLES = ((-10.0, -100.0), (-20.0, -200.0), (-30.0, -300.0), (-50.0, -500.0))
RATE_HZ = 1000.0


@dataclass
class StudySettings:
    """Open choices of one study run (defaults: the experiment spec)."""

    poles: tuple = STUDY_POLES
    mus: tuple | None = None          # None: pareto_planner.sweep.default_mus()
    search_tol: float = 1e-6          # relative precision of the best mu
    search_points: int = 24           # evaluations per batched search round (24: fastest measured)
    estimator: str = 'eq29'
    knots: int = 60
    horizon: float = 1.0
    target: float = 5.0
    rate_hz: float = RATE_HZ
    optimal: bool = True              # also fly the closed-loop-optimal reference

    def sweep_mus(self) -> np.ndarray:
        """The mu values of the sweep, ascending, with mu = 0 first."""
        mus = np.asarray(default_mus() if self.mus is None else self.mus, dtype=float)
        if mus.size == 0 or np.any(~np.isfinite(mus)) or np.any(mus < 0.0):
            raise ValueError(f'mu values must be finite and >= 0, got {mus.tolist()}')
        return np.unique(np.concatenate([[0.0], mus]))


@dataclass
class StudyRun:
    """Every flight of a study, its best-mu searches and its timing."""

    records: list[FlightRecord]
    best_mu: dict = field(default_factory=dict)       # poles -> refined mu
    evaluations: dict = field(default_factory=dict)   # poles -> search flights
    seconds: float = 0.0


def design_problem(poles: tuple, settings: StudySettings) -> DesignProblem:
    """The trajectory-design problem for a pole pair: lambda = the slower pole (spec)."""
    lam = gains_from_poles(*poles).equivalent_eigenvalue
    return DesignProblem(knots=settings.knots, horizon=settings.horizon, target=settings.target,
                         lam=lam, estimator=settings.estimator, lower=0.0,
                         upper=settings.target)


@functools.lru_cache(maxsize=32)
def _designer(knots: int, horizon: float, target: float, lam: float,
              estimator: str) -> TrajectoryDesigner:
    return TrajectoryDesigner(DesignProblem(knots=knots, horizon=horizon, target=target,
                                            lam=lam, estimator=estimator, lower=0.0,
                                            upper=target))


def designer_for(poles: tuple, settings: StudySettings) -> TrajectoryDesigner:
    """The planner core's designer for a pole pair (built once per process and problem)."""
    p = design_problem(poles, settings)
    return _designer(p.knots, p.horizon, p.target, p.lam, p.estimator)


def batch_gains(poles_per_row: list[tuple]) -> AltitudeGains:
    """Gains of Eq. (13) with one entry per batch row (each row's own pole pair)."""
    rows = [gains_from_poles(*p) for p in poles_per_row]
    return AltitudeGains(p1=np.array([g.p1 for g in rows]), p2=np.array([g.p2 for g in rows]),
                         k1=np.array([g.k1 for g in rows]), k2=np.array([g.k2 for g in rows]))


def fly_references(references: np.ndarray, poles_per_row: list[tuple],
                   dt: float = plant.DT) -> closed_loop.ClosedLoopResult:
    """Fly every row of ``references`` with its own controller, all rows in one batch."""
    gains = batch_gains(poles_per_row)

    def law(state, ref):
        return control_laws.rotor_thrusts(state, ref, gains)
    return closed_loop.simulate(references, law, dt)


def design_values(design: Design, poles: tuple, plan_id: int, rate_hz: float) -> dict:
    """The design metrics of a design, as the planner node publishes them."""
    p = design.problem
    mu = math.nan if design.mu is None else float(design.mu)
    return {'plan_id': plan_id, 'design': design.kind, 'mu': mu,
            'J_design': float(design.J), 'E_design': float(design.E),
            'estimator': p.estimator, 'lambda': float(p.lam), 'p1': float(poles[0]),
            'p2': float(poles[1]), 'knots': int(p.knots), 'horizon': float(p.horizon),
            'target': float(p.target), 'sample_rate': float(rate_hz), 'status': design.status,
            'solver_path': design.solver_path}


def sample_designs(designs: list[Design], rate_hz: float = RATE_HZ
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Reference samples of many designs of one horizon: (t, (B, K+1)), one product per problem.

    The samples are linear in the knot variables (:func:`pareto_planner.reference.sample_matrix`),
    so all designs of a problem are sampled by one matrix product.
    """
    refs = [None] * len(designs)
    t = None
    groups: dict[int, list[int]] = {}
    for i, d in enumerate(designs):
        groups.setdefault(id(d.problem), []).append(i)
    for rows in groups.values():
        t, s = sample_matrix(designs[rows[0]].problem, rate_hz)
        z = np.stack([designs[i].z for i in rows]) @ s.T
        for j, i in enumerate(rows):
            refs[i] = z[j]
    return t, np.stack(refs)


def fly_designs(designs: list[Design], poles_per_row: list[tuple], rate_hz: float = RATE_HZ,
                first_id: int = 0, bag: str = 'offline') -> list[FlightRecord]:
    """Fly designs (any mix of pole pairs) in one batch; one FlightRecord per design."""
    if not designs:
        return []
    _, refs = sample_designs(designs, rate_hz)
    result = fly_references(refs, poles_per_row, 1.0 / rate_hz)
    return [_record(design, poles_per_row[i], first_id + i, refs[i].copy(), result.state[i],
                    result.thrust[i], rate_hz, bag) for i, design in enumerate(designs)]


def _record(design: Design, poles: tuple, flight_id: int, reference: np.ndarray,
            state: np.ndarray, thrust: np.ndarray, rate_hz: float,
            bag: str = 'offline') -> FlightRecord:
    """The FlightRecord of one offline flight (samples at k / rate_hz, as the graph's)."""
    t_ns = np.array([interface.step_ns(k, 1.0 / rate_hz) for k in range(reference.size)],
                    dtype=np.int64)
    return FlightRecord(flight_id=flight_id, bag=bag,
                        design=design_values(design, poles, flight_id, rate_hz),
                        poles=tuple(poles), reference_t_ns=t_ns.copy(), reference_z=reference,
                        t_ns=t_ns, state=state, thrust=thrust)


def bracket_around_best(mus: np.ndarray, costs: np.ndarray) -> tuple[float, float]:
    """Log-mu bracket around the sweep's least cost: its neighbours (mu = 0 -> a decade)."""
    i = int(np.argmin(costs))
    pos = mus[mus > 0.0]
    lo = mus[i - 1] if i > 0 and mus[i - 1] > 0.0 else (mus[i] if mus[i] > 0 else pos[0]) / 10.0
    hi = mus[i + 1] if i + 1 < mus.size else mus[i] * 10.0
    return math.log(lo), math.log(hi)


def refine_best_mu(designers: list[TrajectoryDesigner], poles: list[tuple],
                   brackets: list[tuple[float, float]], start: list[tuple[float, float]],
                   tol: float, points: int = 48, rate_hz: float = RATE_HZ,
                   flown: dict | None = None) -> tuple[list[float], int]:
    """Bounded scalar search of the least actual cost in log mu, all controllers batched.

    Each round flies ``points`` interior points of every bracket in one batch and shrinks the
    bracket to the two neighbours of the round's best, until the bracket spans at most
    ``tol`` in log mu (a relative precision ``tol`` in mu). ``start`` holds each controller's
    best (cost, mu) so far. Returns the best mu per controller and the number of flights.
    If ``flown`` is a dict, it receives per controller index the best flight the search flew
    itself, ``(design, reference, state, thrust)``, so it need not be flown again.
    """
    best = list(start)
    brackets = list(brackets)
    flights = 0
    while max(hi - lo for lo, hi in brackets) > tol:
        grids = [np.linspace(lo, hi, points + 2) for lo, hi in brackets]
        designs, rows, spans = [], [], []
        for c, grid in enumerate(grids):
            ds = designers[c].sweep(np.exp(grid[1:-1]))
            spans.append((len(designs), len(ds)))
            designs += ds
            rows += [poles[c]] * len(ds)
        refs = sample_designs(designs, rate_hz)[1]
        result = fly_references(refs, rows, 1.0 / rate_hz)
        costs = result.cost
        flights += len(designs)
        for c, (first, count) in enumerate(spans):
            j = first + int(np.argmin(costs[first:first + count]))
            if costs[j] < best[c][0]:
                best[c] = (float(costs[j]), float(designs[j].mu))
                if flown is not None:
                    flown[c] = (designs[j], refs[j].copy(), result.state[j].copy(),
                                result.thrust[j].copy())
            log_mu = math.log(designs[j].mu)
            grid = grids[c]
            k = int(np.clip(np.argmin(np.abs(grid - log_mu)), 1, grid.size - 2))
            brackets[c] = (grid[k - 1], grid[k + 1])
    return [mu for _, mu in best], flights


def run_offline_study(settings: StudySettings = StudySettings()) -> StudyRun:
    """The whole study offline: sweep, refined best mu, closed-loop-optimal reference."""
    start = time.perf_counter()
    poles = [tuple(float(v) for v in p) for p in settings.poles]
    mus = settings.sweep_mus()
    designers = [designer_for(p, settings) for p in poles]
    problems = [d.problem for d in designers]
    designs, rows = [], []
    for c, designer in enumerate(designers):
        ds = designer.sweep(mus)
        designs += ds
        rows += [poles[c]] * len(ds)
    records = fly_designs(designs, rows, settings.rate_hz)
    costs = _costs(records, 1.0 / settings.rate_hz).reshape(len(poles), mus.size)
    brackets = [bracket_around_best(mus, costs[c]) for c in range(len(poles))]
    initial = [(float(costs[c].min()), float(mus[int(np.argmin(costs[c]))]))
               for c in range(len(poles))]
    flown: dict = {}
    best, flights = refine_best_mu(designers, poles, brackets, initial, settings.search_tol,
                                   settings.search_points, settings.rate_hz, flown)
    # the refined best was flown by the search itself (same batch math): record that flight
    for c in sorted(flown):
        design, ref, state, thrust = flown[c]
        records.append(_record(design, poles[c], len(records), ref, state, thrust,
                               settings.rate_hz))
    missing = [c for c in range(len(poles)) if c not in flown]   # the sweep's best stood
    extra = [designers[c].solve(best[c]) for c in missing]
    extra_rows = [poles[c] for c in missing]
    if settings.optimal:
        extra += [closed_loop_optimal(problems[c], poles[c], rate_hz=settings.rate_hz,
                                      designer=designers[c]) for c in range(len(poles))]
        extra_rows += list(poles)
    records += fly_designs(extra, extra_rows, settings.rate_hz, first_id=len(records))
    return StudyRun(records=records, best_mu=dict(zip(poles, best, strict=True)),
                    evaluations={p: flights // len(poles) for p in poles},
                    seconds=time.perf_counter() - start)


def _costs(records: list[FlightRecord], dt: float) -> np.ndarray:
    """Actual cost of each record (Eq. 11 on the plant's accelerations under its thrust)."""
    state = np.stack([r.state[:-1] for r in records])
    thrust = np.stack([r.thrust for r in records])
    acc = plant.accelerations(state, thrust[..., 0], thrust[..., 1])
    return tracking.actual_cost(acc, dt)


def estimator_comparison(poles: tuple, settings: StudySettings) -> dict:
    """Beyond the paper: design and pseudo fronts of one pole pair for eq24, eq29 and eq30."""
    mus = settings.sweep_mus()
    out = {}
    for name in ('eq24', 'eq29', 'eq30'):
        s = dataclasses.replace(settings, estimator=name)
        designs = designer_for(poles, s).sweep(mus)
        result = fly_references(sample_designs(designs, settings.rate_hz)[1],
                                [poles] * len(designs), 1.0 / settings.rate_hz)
        out[name] = {'mu': mus.tolist(), 'J_design': [float(d.J) for d in designs],
                     'E_design': [float(d.E) for d in designs],
                     'actual_J': result.cost.tolist(), 'actual_E': result.error.tolist()}
    return out


__all__ = ['CLOSED_LOOP_OPTIMAL', 'WEIGHTED_SUM', 'STUDY_POLES', 'StudySettings', 'StudyRun',
           'run_offline_study', 'fly_designs', 'fly_references', 'estimator_comparison']
