"""The paper's study computed offline: design with the planner core, fly with the batch simulator.

For every pole pair: the mu sweep (Eq. 23 by the planner core), all references flown in one
batch through :func:`quad_sim.closed_loop.simulate` with the controller's own law
(:func:`altitude_lqr.control_laws.rotor_thrusts`, Eqs. 13-16), the best mu refined by the
same bounded scalar search in log mu as the graph's (candidates costed by superposition of
simulator flights), then the refined best and the closed-loop-optimal reference flown. Every
flight is handed back as a :class:`~analysis.flight_record.FlightRecord`, the same record
the bag reader produces, so the offline and the recorded study share one analysis.
"""
import dataclasses
from dataclasses import dataclass, field
import functools
import math
import time
from typing import Callable

from altitude_lqr.gains import AltitudeGains, gains_from_poles
import numpy as np
from pareto_planner.closed_loop_optimal import (
    ClosedLoopResponse,
    basis_references,
    closed_loop_optimal,
)
from pareto_planner.collocation import Design, DesignProblem, TrajectoryDesigner
from pareto_planner.reference import sample_matrix
from pareto_planner.sweep import default_mus
from scipy.optimize import minimize_scalar
from threadpoolctl import threadpool_limits

from altitude_lqr import control_laws
from analysis.flight_record import FlightRecord
from analysis.frontier import CLOSED_LOOP_OPTIMAL, WEIGHTED_SUM
from quad_sim import closed_loop, flight, plant, tracking

#: The study's four eigenvalue pairs (experiment spec).
STUDY_POLES = ((-10.0, -100.0), (-20.0, -200.0), (-30.0, -300.0), (-50.0, -500.0))
RATE_HZ = 1000.0


@dataclass
class StudySettings:
    """Open choices of one study run (defaults: the experiment spec)."""

    poles: tuple = STUDY_POLES
    mus: tuple | None = None          # None: pareto_planner.sweep.default_mus()
    search_tol: float = 1e-6          # relative precision of the best mu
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
    t_ns = flight.step_times_ns(reference.size, 1.0 / rate_hz)
    return FlightRecord(flight_id=flight_id, bag=bag,
                        design=design_values(design, poles, flight_id, rate_hz),
                        poles=tuple(poles), reference_t_ns=t_ns.copy(), reference_z=reference,
                        t_ns=t_ns, state=state, thrust=thrust)


def bracket_around_best(mus: np.ndarray, costs: np.ndarray) -> tuple[float, float]:
    """Log-mu bracket around the sweep's least cost: its neighbours (mu = 0 -> a decade).

    A sweep without a positive mu has no scale to search on: the bracket is empty (0, 0).
    """
    i = int(np.argmin(costs))
    pos = mus[mus > 0.0]
    if pos.size == 0:
        return 0.0, 0.0
    lo = mus[i - 1] if i > 0 and mus[i - 1] > 0.0 else (mus[i] if mus[i] > 0 else pos[0]) / 10.0
    hi = mus[i + 1] if i + 1 < mus.size else mus[i] * 10.0
    return math.log(lo), math.log(hi)


def search_best_mu(cost_of_mu: Callable[[float], float], bracket: tuple[float, float],
                   tol: float, maxiter: int = 200) -> dict[float, float]:
    """Bounded scalar search (scipy's bounded Brent) of the least actual cost in log mu.

    ``bracket`` is in log mu; the search stops when it has located the minimum to ``tol`` in
    log mu, i.e. to ``tol`` relative in mu. Each mu is evaluated once; returns every
    evaluated mu with its cost. The graph (every evaluation a flight) and the offline study
    (every evaluation a superposition of simulator flights) run this same search.
    """
    lo, hi = bracket
    evaluated: dict[float, float] = {}
    if not hi - lo > tol:
        return evaluated

    def cost(log_mu: float) -> float:
        mu = math.exp(log_mu)
        if mu not in evaluated:
            evaluated[mu] = float(cost_of_mu(mu))
        return evaluated[mu]
    minimize_scalar(cost, bounds=(lo, hi), method='bounded',
                    options={'xatol': tol, 'maxiter': maxiter})
    return evaluated


def single_thread_blas() -> threadpool_limits:
    """Context in which BLAS/LAPACK run on one thread (the engine's matrices are small).

    On the 2-core development machine one thread made the designer set-up about 2x and the
    study about 1.1-1.5x faster, and both far steadier under load (docs/performance.md).
    """
    return threadpool_limits(limits=1, user_api='blas')


def run_offline_study(settings: StudySettings = StudySettings()) -> StudyRun:
    """The whole study offline: sweep, refined best mu, closed-loop-optimal reference.

    Two batches of the simulator: (1) the sweep's references together with each controller's
    basis references (:func:`pareto_planner.closed_loop_optimal.basis_references`); (2) the
    refined best and the closed-loop-optimal reference of every controller. Between them the
    best-mu search evaluates the actual cost of each candidate by superposition of the basis
    flights around the sweep's best flight
    (:class:`~pareto_planner.closed_loop_optimal.ClosedLoopResponse`; within the round-off of
    a direct flight, about 5e-15 relative), with the same bounded search the graph runs.
    All of it runs with single-threaded BLAS (:func:`single_thread_blas`).
    """
    with single_thread_blas():
        return _run_offline_study(settings)


def _run_offline_study(settings: StudySettings) -> StudyRun:
    start = time.perf_counter()
    dt = 1.0 / settings.rate_hz
    poles = [tuple(float(v) for v in p) for p in settings.poles]
    mus = settings.sweep_mus()
    designers = [designer_for(p, settings) for p in poles]
    designs, rows = [], []
    for c, designer in enumerate(designers):
        ds = designer.sweep(mus)
        designs += ds
        rows += [poles[c]] * len(ds)
    _, sweep_refs = sample_designs(designs, settings.rate_hz)
    bases = [basis_references(d.problem, settings.rate_hz) for d in designers]
    flown = fly_references(np.vstack([sweep_refs] + [b.references for b in bases]),
                           rows + [p for c, p in enumerate(poles)
                                   for _ in range(bases[c].references.shape[0])], dt)
    n = len(designs)
    records = [_record(d, rows[i], i, sweep_refs[i], flown.state[i], flown.thrust[i],
                       settings.rate_hz) for i, d in enumerate(designs)]
    costs = tracking.actual_cost(flown.acc[:n], dt).reshape(len(poles), mus.size)
    responses, first = [], n
    for basis in bases:
        rows_c = slice(first, first + basis.references.shape[0])
        responses.append(ClosedLoopResponse.from_flights(basis, flown.acc[rows_c],
                                                         flown.state[rows_c], dt))
        first = rows_c.stop
    best, evaluations = [], {}
    for c, designer in enumerate(designers):
        evaluated = {float(m): float(j) for m, j in zip(mus, costs[c], strict=True)}
        i = c * mus.size + int(np.argmin(costs[c]))      # the sweep's best flight
        responses[c] = responses[c].rebased(designs[i].z, flown.acc[i], flown.state[i])
        searched = search_best_mu(
            lambda mu, d=designer, r=responses[c]: float(r.cost(d.solve(mu).z)),
            bracket_around_best(mus, costs[c]), settings.search_tol)
        evaluations[poles[c]] = len(searched)
        evaluated.update(searched)
        best.append(min(evaluated, key=evaluated.get))
    extra = [designers[c].solve(best[c]) for c in range(len(poles))]
    extra_rows = list(poles)
    if settings.optimal:
        extra += [closed_loop_optimal(designers[c].problem, poles[c], rate_hz=settings.rate_hz,
                                      designer=designers[c], response=responses[c])
                  for c in range(len(poles))]
        extra_rows += list(poles)
    records += fly_designs(extra, extra_rows, settings.rate_hz, first_id=len(records))
    return StudyRun(records=records, best_mu=dict(zip(poles, best, strict=True)),
                    evaluations=evaluations, seconds=time.perf_counter() - start)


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
