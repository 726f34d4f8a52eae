"""The study's offline flight backend: design with the planner core, fly with the batch simulator.

Each phase of :func:`analysis.study.run_study` is one batch of
:func:`quad_sim.closed_loop.simulate` with every row's own law
(:class:`altitude_lqr.law_batch.ControllerBatch`, the laws the controller node runs). For a
law linear in the reference the sweep's batch also flies the basis references
(:func:`pareto_planner.closed_loop_optimal.basis_references`), so the search's candidates are
costed by superposition of simulator flights around the sweep's best flight
(:class:`~pareto_planner.closed_loop_optimal.ClosedLoopResponse`, within a direct flight's
round-off); any other law's candidates are flown directly. Every flight is handed back as a
:class:`~analysis.flight_record.FlightRecord`, the same record the bag reader produces.
"""
import dataclasses
import functools
from typing import Callable, Sequence

from altitude_lqr.altitude_law import AltitudeLaw, describe_law
from altitude_lqr.law_batch import ControllerBatch
import numpy as np
from pareto_planner.closed_loop_optimal import (
    ClosedLoopResponse,
    basis_references,
    closed_loop_optimal,
)
from pareto_planner.collocation import Design, DesignProblem, TrajectoryDesigner
from pareto_planner.reference import channel_samples
from threadpoolctl import threadpool_limits

from analysis.flight_record import FlightRecord
from analysis.study import (
    CLOSED_LOOP_OPTIMAL,
    PAPER_CONTROLLERS,
    RATE_HZ,
    STUDY_POLES,
    WEIGHTED_SUM,
    FlightRequest,
    Flown,
    StudyRun,
    StudySettings,
    design_values,
    run_study,
)
from quad_sim import closed_loop, flight, tracking

__all__ = ['CLOSED_LOOP_OPTIMAL', 'PAPER_CONTROLLERS', 'STUDY_POLES', 'WEIGHTED_SUM',
           'OfflineBackend', 'StudyRun', 'StudySettings', 'designer_for', 'estimator_comparison',
           'fly_designs', 'fly_references', 'run_offline_study', 'single_thread_blas']


@functools.lru_cache(maxsize=64)
def _designer(knots: int, horizon: float, target: float, lam: float, estimator: str,
              lower: float, upper: float) -> TrajectoryDesigner:
    return TrajectoryDesigner(DesignProblem(knots=knots, horizon=horizon, target=target,
                                            lam=lam, estimator=estimator, lower=lower,
                                            upper=upper))


def designer_for(law: AltitudeLaw, settings: StudySettings) -> TrajectoryDesigner:
    """The planner core's designer for a controller (built once per process and problem)."""
    p = settings.problem(law)
    return _designer(p.knots, p.horizon, p.target, p.lam, p.estimator, float(p.lower),
                     float(p.upper))


def fly_references(references: np.ndarray, laws: Sequence[AltitudeLaw],
                   rate_hz: float = RATE_HZ) -> closed_loop.ClosedLoopResult:
    """Fly every row of ``references`` (B, K+1, 3: r, v_ref, a_ref) with its own law."""
    dt = 1.0 / rate_hz
    return closed_loop.simulate(references, ControllerBatch(list(laws), dt), dt)


def _channels(designs: list[Design], rate_hz: float) -> np.ndarray:
    """Samples (r, v_ref, a_ref) of designs (any mix of problems): (B, K+1, 3)."""
    out = [None] * len(designs)
    groups: dict[int, list[int]] = {}
    for i, d in enumerate(designs):
        groups.setdefault(id(d.problem), []).append(i)
    for rows in groups.values():
        ch = channel_samples(designs[rows[0]].problem, np.stack([designs[i].z for i in rows]),
                             rate_hz)
        for j, i in enumerate(rows):
            out[i] = ch[j]
    return np.stack(out)


def record_of(design: Design, law: AltitudeLaw, flight_id: int, channels: np.ndarray,
              state: np.ndarray, thrust: np.ndarray, rate_hz: float,
              bag: str = 'offline') -> FlightRecord:
    """The FlightRecord of one offline flight (samples at k / rate_hz, as the graph's)."""
    t_ns = flight.step_times_ns(channels.shape[0], 1.0 / rate_hz)
    return FlightRecord(flight_id=flight_id, bag=bag,
                        design=design_values(design, law, flight_id, rate_hz),
                        controller=describe_law(law), reference_t_ns=t_ns.copy(),
                        reference_z=channels[:, 0].copy(), t_ns=t_ns, state=state,
                        thrust=thrust, reference_rates=channels[:, 1:].copy())


def fly_designs(designs: list[Design], laws: list[AltitudeLaw], rate_hz: float = RATE_HZ,
                first_id: int = 0, bag: str = 'offline') -> list[FlightRecord]:
    """Fly designs (any mix of controllers) in one batch; one FlightRecord per design."""
    if not designs:
        return []
    ch = _channels(designs, rate_hz)
    result = fly_references(ch, laws, rate_hz)
    return [record_of(d, laws[i], first_id + i, ch[i], result.state[i], result.thrust[i],
                      rate_hz, bag) for i, d in enumerate(designs)]


class OfflineBackend:
    """The batch simulator as the study's flight backend (see the module docstring)."""

    def __init__(self, settings: StudySettings) -> None:
        self.settings = settings
        self.rate_hz = settings.rate_hz
        self.dt = 1.0 / settings.rate_hz
        self._next_id = 0
        self._laws: list[AltitudeLaw] = []
        self._responses: list[ClosedLoopResponse | None] = []

    def designer(self, law: AltitudeLaw) -> TrajectoryDesigner:
        """The designer of a controller's problem."""
        return designer_for(law, self.settings)

    def _design(self, law: AltitudeLaw, request: FlightRequest, c: int | None) -> Design:
        designer = self.designer(law)
        if request.kind == CLOSED_LOOP_OPTIMAL:
            response = self._responses[c] if c is not None and c < len(self._responses) else None
            return closed_loop_optimal(designer.problem, law, rate_hz=self.rate_hz,
                                       designer=designer, response=response)
        return designer.solve(request.mu)

    def fly(self, batches, basis: bool = False) -> list[list[Flown]]:
        """One simulator batch: every request (and, with ``basis``, the basis flights)."""
        designs, laws, owner = [], [], []
        for c, (law, requests) in enumerate(batches):
            if all(r.kind == WEIGHTED_SUM for r in requests):
                ds = self.designer(law).sweep(np.array([r.mu for r in requests]))
            else:
                ds = [self._design(law, r, self._index(law)) for r in requests]
            designs += ds
            laws += [law] * len(ds)
            owner += [c] * len(ds)
        ch = _channels(designs, self.rate_hz) if designs else np.zeros((0, 2, 3))
        refs, bases = [ch], []
        if basis:
            self._laws = [law for law, _ in batches]
            for law, _ in batches:
                b = (basis_references(self.settings.problem(law), self.rate_hz)
                     if law.linear_in_reference else None)
                bases.append(b)
                if b is not None:
                    refs.append(b.references)
                    laws += [law] * b.references.shape[0]
        allrefs = np.concatenate(refs)
        if allrefs.shape[0] == 0:
            return [[] for _ in batches]
        flown = fly_references(allrefs, laws, self.rate_hz)
        n = len(designs)
        costs = tracking.actual_cost(flown.acc[:n], self.dt)
        out: list[list[Flown]] = [[] for _ in batches]
        for i, d in enumerate(designs):
            rec = record_of(d, laws[i], self._next_id, ch[i], flown.state[i], flown.thrust[i],
                            self.rate_hz)
            self._next_id += 1
            out[owner[i]].append(Flown(rec, float(costs[i])))
        if basis:
            self._responses = []
            first = n
            for c, b in enumerate(bases):
                if b is None:
                    self._responses.append(None)
                    continue
                rows = slice(first, first + b.references.shape[0])
                first = rows.stop
                response = ClosedLoopResponse.from_flights(b, flown.acc[rows], flown.state[rows],
                                                           self.dt)
                rows_c = [i for i in range(n) if owner[i] == c]
                i = min(rows_c, key=lambda i: costs[i])        # the sweep's best flight
                self._responses.append(response.rebased(designs[i].z, flown.acc[i],
                                                        flown.state[i]))
        return out

    def _index(self, law: AltitudeLaw) -> int | None:
        for c, known in enumerate(self._laws):
            if known is law:
                return c
        return None

    def cost_of_mu(self, index: int) -> Callable[[float], float]:
        """Superposition of the basis flights, or a direct flight for a non-linear law."""
        law = self._laws[index]
        designer = self.designer(law)
        response = self._responses[index]
        if response is not None:
            return lambda mu: float(response.cost(designer.solve(mu).z))

        def direct(mu: float) -> float:
            d = designer.solve(mu)
            flown = fly_references(_channels([d], self.rate_hz), [law], self.rate_hz)
            return float(flown.cost[0])
        return direct

    def searched(self, index: int) -> list[Flown]:
        """The offline search flies no records (candidates are costed, the best is flown)."""
        return []


def single_thread_blas() -> threadpool_limits:
    """Context in which BLAS/LAPACK run on one thread (the engine's matrices are small).

    On the 2-core development machine one thread made the designer set-up about 2x and the
    study about 1.1-1.5x faster, and both far steadier under load (docs/performance.md).
    """
    return threadpool_limits(limits=1, user_api='blas')


def run_offline_study(settings: StudySettings = StudySettings()) -> StudyRun:
    """The whole study offline (:func:`analysis.study.run_study` on :class:`OfflineBackend`).

    Two simulator batches carry the work: the sweep with every linear controller's basis
    flights, then the refined bests and the closed-loop optima. All of it runs with
    single-threaded BLAS (:func:`single_thread_blas`).
    """
    with single_thread_blas():
        return run_study(OfflineBackend(settings), settings)


def estimator_comparison(law: AltitudeLaw, settings: StudySettings) -> dict:
    """Beyond the paper: design and pseudo fronts of one controller for eq24, eq29 and eq30."""
    mus = settings.sweep_mus()
    out = {}
    for name in ('eq24', 'eq29', 'eq30'):
        s = dataclasses.replace(settings, estimator=name)
        designs = designer_for(law, s).sweep(mus)
        result = fly_references(_channels(designs, settings.rate_hz), [law] * len(designs),
                                settings.rate_hz)
        out[name] = {'mu': mus.tolist(), 'J_design': [float(d.J) for d in designs],
                     'E_design': [float(d.E) for d in designs],
                     'actual_J': result.cost.tolist(), 'actual_E': result.error.tolist()}
    return out
