"""The study's offline flight backend: design with the planner core, fly with the batch simulator.

Each phase of :func:`analysis.study.sequence.run_study` is one batch of
:func:`quad_sim.closed_loop.simulate` with every row's own law
(:class:`altitude_lqr.law_batch.ControllerBatch`, the laws the controller node runs). For a
law linear in the reference the sweep's batch also flies the basis references
(:func:`pareto_planner.closed_loop_optimal.basis_references`), so the search's candidates are
costed by superposition of simulator flights around the sweep's best flight
(:class:`~pareto_planner.closed_loop_optimal.ClosedLoopResponse`, within a direct flight's
round-off); any other law's candidates are flown directly. Every flight is handed back as a
:class:`~analysis.bags.flight_record.FlightRecord`, the same record the bag reader produces.
"""
from typing import Callable

from altitude_lqr.altitude_law import AltitudeLaw
import numpy as np
from pareto_planner.closed_loop_optimal import (
    ClosedLoopResponse,
    basis_references,
    closed_loop_optimal,
)
from pareto_planner.collocation import Design, TrajectoryDesigner
from threadpoolctl import threadpool_limits

from analysis.paper.offline_flights import (
    channels_of,
    designer_for,
    fly_designs,
    fly_references,
    record_of,
)
from analysis.study.sequence import (
    CLOSED_LOOP_OPTIMAL,
    PAPER_CONTROLLERS,
    STUDY_POLES,
    WEIGHTED_SUM,
    FlightRequest,
    Flown,
    StudyRun,
    StudySettings,
    run_study,
)
from quad_sim import tracking

__all__ = ['CLOSED_LOOP_OPTIMAL', 'PAPER_CONTROLLERS', 'STUDY_POLES', 'WEIGHTED_SUM',
           'OfflineBackend', 'StudyRun', 'StudySettings', 'designer_for', 'fly_designs',
           'fly_references', 'run_offline_study', 'single_thread_blas']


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
        return designer_for(self.settings.problem(law))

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
        # the rate channels only where a law of the batch uses them (same flights otherwise)
        rates = any(law.uses_reference_rates for law, _ in batches)
        ch = (channels_of(designs, self.rate_hz, rates) if designs
              else np.zeros((0, 2, 3) if rates else (0, 2)))
        refs, bases = [ch], []
        if basis:
            self._laws = [law for law, _ in batches]
            for law, _ in batches:
                b = (basis_references(self.settings.problem(law), self.rate_hz, rates)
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
            flown = fly_references(channels_of([d], self.rate_hz, law.uses_reference_rates),
                                   [law], self.rate_hz)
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
    """The whole study offline: :func:`analysis.study.sequence.run_study`, offline backend.

    Two simulator batches carry the work: the sweep with every linear controller's basis
    flights, then the refined bests and the closed-loop optima. All of it runs with
    single-threaded BLAS (:func:`single_thread_blas`).
    """
    with single_thread_blas():
        return run_study(OfflineBackend(settings), settings)
