"""The study, written once: mu sweep, exact best-mu search, closed-loop optimum per controller.

For every controller (an altitude law, :mod:`altitude_lqr.law_registry`): the designs of the
mu sweep (Eq. 23) are flown, the least actual cost is located in log mu by scipy's bounded
Brent search to ``search_tol`` relative in mu (each candidate costed by the backend), and the
refined best (when no flight of it exists yet) and the closed-loop-optimal reference (for a
law linear in the reference) are flown. A flight backend does the flying: the live graph
(:mod:`analysis.study.graph_backend`, every evaluation a flight through DDS) or the offline batch
simulator (:mod:`analysis.study.offline_study`). Both return
:class:`~analysis.bags.flight_record.FlightRecord`, the bag reader's record, so one analysis
serves all.
"""
from dataclasses import dataclass, field
import math
import time
from typing import Callable, Protocol, Sequence

from altitude_lqr.altitude_law import AltitudeLaw
from altitude_lqr.law_registry import law_from_spec, poles_spec
import numpy as np
from pareto_planner.collocation import DesignProblem
from pareto_planner.planning import design_problem
from pareto_planner.sweep import default_mus
from scipy.optimize import minimize_scalar

from analysis.bags.flight_record import FlightRecord

#: The study's four eigenvalue pairs (experiment spec).
STUDY_POLES = ((-10.0, -100.0), (-20.0, -200.0), (-30.0, -300.0), (-50.0, -500.0))


def pole_specs(pairs) -> tuple[str, ...]:
    """SPECs of the paper's law ``lqr_poles`` at each pole pair (p1, p2)."""
    return tuple(poles_spec(*p) for p in pairs)


#: The paper's controllers as SPECs: ``lqr_poles`` at each pair.
PAPER_CONTROLLERS = pole_specs(STUDY_POLES)
RATE_HZ = 1000.0
WEIGHTED_SUM = 'weighted_sum'
CLOSED_LOOP_OPTIMAL = 'closed_loop_optimal'


@dataclass
class StudySettings:
    """Open choices of one study run (defaults: the experiment spec)."""

    controllers: tuple = PAPER_CONTROLLERS   # SPECs law:name=value,...
    mus: tuple | None = None          # None: pareto_planner.sweep.default_mus()
    search_tol: float = 1e-6          # relative precision of the best mu (inf: no search)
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

    def laws(self) -> list[AltitudeLaw]:
        """The controllers' laws, built and validated (ValueError names a bad SPEC)."""
        return [law_from_spec(s, dt=1.0 / self.rate_hz) for s in self.controllers]

    def problem(self, law: AltitudeLaw) -> DesignProblem:
        """The trajectory-design problem of a controller (the planner's factory)."""
        return design_problem(law, self.knots, self.horizon, self.target, self.estimator)


@dataclass(frozen=True)
class FlightRequest:
    """One flight to fly: the weighted-sum design of mu (Eq. 23) or the closed-loop optimum."""

    kind: str
    mu: float | None = None


@dataclass
class Flown:
    """A flight a backend flew: its record and its actual cost (Eq. 11)."""

    record: FlightRecord
    cost: float


class FlightBackend(Protocol):
    """What the study needs from the live graph or the offline simulator."""

    def fly(self, batches: Sequence[tuple[AltitudeLaw, list[FlightRequest]]],
            basis: bool = False) -> list[list[Flown]]:
        """Fly every request of every controller; ``basis``: prepare the cost of candidates."""

    def cost_of_mu(self, index: int) -> Callable[[float], float]:
        """Actual cost of the weighted-sum design of mu for controller ``index`` of the sweep."""

    def searched(self, index: int) -> list[Flown]:
        """Flights the search of controller ``index`` flew (none where it costs without)."""


@dataclass
class StudyRun:
    """Every flight of a study, its best-mu searches and its timing."""

    records: list[FlightRecord]
    controllers: list[AltitudeLaw] = field(default_factory=list)
    best_mu: dict = field(default_factory=dict)       # controller_id -> refined mu
    evaluations: dict = field(default_factory=dict)   # controller_id -> search evaluations
    seconds: float = 0.0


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
    evaluated mu with its cost.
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


def run_study(backend: FlightBackend, settings: StudySettings,
              laws: list[AltitudeLaw] | None = None,
              log: Callable[[str], None] | None = None) -> StudyRun:
    """The whole study on ``backend``: sweep, best-mu search, refined best and optimum.

    Three phases, each one call of the backend over every controller (so the offline
    simulator flies each phase in one batch): the sweep (with the basis flights the
    candidates' cost needs), the searches, the final flights.
    """
    start = time.perf_counter()
    laws = settings.laws() if laws is None else laws
    mus = settings.sweep_mus()
    sweep = backend.fly([(law, [FlightRequest(WEIGHTED_SUM, float(mu)) for mu in mus])
                         for law in laws], basis=True)
    run = StudyRun(records=[f.record for flown in sweep for f in flown], controllers=laws)
    finals = []
    for c, law in enumerate(laws):
        costs = np.array([f.cost for f in sweep[c]])
        evaluated = {float(m): float(j) for m, j in zip(mus, costs, strict=True)}
        searched = search_best_mu(backend.cost_of_mu(c), bracket_around_best(mus, costs),
                                  settings.search_tol) if math.isfinite(
                                      settings.search_tol) else {}
        run.records += [f.record for f in backend.searched(c)]
        evaluated.update(searched)
        best = min(evaluated, key=evaluated.get)
        run.best_mu[law.controller_id] = best
        run.evaluations[law.controller_id] = len(searched)
        if log is not None:
            log(f'{law.spec}: best mu {best:.9g} after {len(searched)} search evaluations')
        flown_mus = set(mus.tolist()) | {f.record.mu for f in backend.searched(c)}
        requests = [] if best in flown_mus else [FlightRequest(WEIGHTED_SUM, best)]
        if settings.optimal and law.linear_in_reference:
            requests.append(FlightRequest(CLOSED_LOOP_OPTIMAL))
        finals.append((law, requests))
    for flown in backend.fly(finals):
        run.records += [f.record for f in flown]
    run.seconds = time.perf_counter() - start
    return run
