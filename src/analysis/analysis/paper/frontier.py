"""Per-flight and per-controller frontier analysis (spec: 'Tracking and the pseudo front').

Per flight: the design metrics the planner published, a recomputation of J_design from the
recorded reference Path (the 1 kHz samples of the collocated trajectory, Eq. 27: velocity
linear and position quadratic between knots), and the actual cost (Eq. 11) and actual error
from the recorded states and thrusts. Per controller: the design front (Eq. 32), the pseudo
front, the best compromise (least actual cost) and the spring model (Eq. 34).
"""
from dataclasses import dataclass, field
import functools
import math

from altitude_lqr.law_batch import replay_law
from altitude_lqr.reference import ReferenceSamples
import numpy as np
from pareto_planner.reference import interpolation_matrix

from analysis.bags.flight_record import ControllerNamed, FlightRecord
from analysis.paper.spring import SpringModel, spring_from_front
from pareto_planner import estimators, metrics
from quad_sim import plant, tracking

#: Relative tolerance between recorded design metrics and their recomputation from the Path.
DESIGN_RTOL = 1e-6
#: Largest |recorded thrust - controller law on the recorded state and reference| [N].
THRUST_ATOL = 1e-9
#: Largest |recorded state k+1 - the plant stepped from recorded state k with thrust k|.
STATE_ATOL = 1e-9
WEIGHTED_SUM = 'weighted_sum'
CLOSED_LOOP_OPTIMAL = 'closed_loop_optimal'


def controller_tag(controller: dict) -> str:
    """Short file-name tag of a controller: 'p20_200' for the paper's law, else law + digest."""
    params = controller.get('params', {})
    if controller.get('law') == 'lqr_poles' and 'p1' in params and 'p2' in params:
        return 'p' + '_'.join(f'{abs(params[k]):g}' for k in ('p1', 'p2'))
    return str(controller.get('controller_id', 'unknown')).replace('-', '_')


@dataclass
class FlightMetrics(ControllerNamed):
    """The numbers of one flight: design point (Eq. 32) and actual point (Eq. 11, error)."""

    flight_id: int
    bag: str
    kind: str
    mu: float | None
    controller: dict          # law, params, gains, controller_id, lambda (FlightRecord)
    estimator: str
    J_design: float
    E_design: float
    J_design_path: float
    E_design_path: float
    actual_J: float
    actual_E: float
    steps: int
    problems: list[str] = field(default_factory=list)

    def as_row(self) -> dict:
        """Flat dict for CSV/JSON output."""
        return {'flight_id': self.flight_id, 'bag': self.bag, 'kind': self.kind, 'mu': self.mu,
                'law': self.controller.get('law'), 'controller_id': self.controller_id,
                'estimator': self.estimator,
                'J_design': self.J_design, 'E_design': self.E_design,
                'J_design_path': self.J_design_path, 'E_design_path': self.E_design_path,
                'actual_J': self.actual_J,
                'actual_E': self.actual_E, 'steps': self.steps}


@functools.lru_cache(maxsize=16)
def _knot_fit(t_bytes: bytes, knots: int, horizon: float) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares map from samples to (y_0, v_0..v_N), and y_j as a map of (y_0, v)."""
    t = np.frombuffer(t_bytes, dtype=float)
    n = int(knots)
    h = float(horizon) / n
    # y_j = y_0 + h * sum_{i<j} (v_i + v_{i+1}) / 2 (trapezoid on y' = v, Eq. 27)
    cum = np.zeros((n + 1, n + 2))
    cum[:, 0] = 1.0
    for j in range(1, n + 1):
        cum[j, 1:] = cum[j - 1, 1:]
        cum[j, j] += 0.5 * h
        cum[j, j + 1] += 0.5 * h
    # the planner's interpolation (quadratic between knots), in the unknowns (y_0, v)
    s = interpolation_matrix(t, n, h)
    design = s[:, :n + 1] @ cum
    design[:, 1:] += s[:, n + 1:2 * (n + 1)]
    return np.linalg.pinv(design), cum


def knot_profile_from_samples(t: np.ndarray, z: np.ndarray, knots: int,
                              horizon: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Recover knot position, velocity and acceleration of Eq. (27) from reference samples.

    Between knots the velocity is linear, so ``y(t_j + s) = y_j + v_j s + (v_j+1 - v_j)
    s^2 / (2h)`` with ``y_j+1 = y_j + h (v_j + v_j+1) / 2``: the samples are linear in
    (y_0, v_0..v_N), solved by least squares. The trapezoid rule on v' = a with a(0) = 0
    (task requirement 1) then gives the knot accelerations.
    """
    t = np.ascontiguousarray(t, dtype=float)
    if t.size < int(knots) + 2:
        raise ValueError(f'{t.size} samples cannot determine {int(knots) + 1} knots')
    pinv, cum = _knot_fit(t.tobytes(), int(knots), float(horizon))
    sol = pinv @ np.asarray(z, dtype=float)
    v = sol[1:]
    y = cum @ sol
    h = float(horizon) / int(knots)
    a = np.zeros(v.size)
    for j in range(v.size - 1):
        a[j + 1] = 2.0 * (v[j + 1] - v[j]) / h - a[j]
    return y, v, a


def _reference_at(record: FlightRecord) -> tuple[np.ndarray, list[str]]:
    """Reference samples (r, v_ref, a_ref) at the state stamps, as the controller looks up."""
    rates = record.reference_rates
    samples = ReferenceSamples(record.reference_t_ns, record.reference_z,
                               None if rates is None else rates[:, 0],
                               None if rates is None else rates[:, 1])
    ref, exact = samples.sample_all_many(record.t_ns)
    return ref, [] if exact else ['state stamps not all on reference stamps: '
                                  'reference interpolated']


def _replant_problems(record: FlightRecord, dt: float) -> list[str]:
    """The recorded states must be the plant (Eqs. 7-9) stepped with the recorded thrusts.

    Each state k+1 is recomputed from state k and thrust k in one vectorised step, with the
    sim's plant parameters from its flight_start marker (the spec's without one). A thrust
    integrated by the sim but not recorded (a second publisher) shows here.
    """
    start = record.markers.get('start', {})
    try:
        params = plant.PlantParams(**{k: float(start[k]) for k in ('mass', 'arm', 'gravity')
                                      if k in start})
    except (TypeError, ValueError) as exc:
        return [f'plant parameters of the flight_start marker unusable: {exc}']
    nxt, _ = plant.step(record.state[:-1], record.thrust[:, 0], record.thrust[:, 1], dt,
                        params)
    gap = float(np.max(np.abs(nxt - record.state[1:])))
    if not gap <= STATE_ATOL:
        k = int(np.argmax(np.max(np.abs(nxt - record.state[1:]), axis=-1)))
        return [f'recorded states are not the plant stepped with the recorded thrusts (max '
                f'|difference| {gap:.3g} at step {k}): a command the sim integrated is not in '
                f'the record']
    return []


def flight_metrics(record: FlightRecord) -> FlightMetrics:
    """Design and actual metrics of one recorded flight (experiment spec definitions).

    Actual cost: the plant accelerations of Eqs. (7)-(9) (:func:`quad_sim.plant.accelerations`)
    under the recorded thrust at the recorded state of each step, summed as
    :func:`quad_sim.tracking.actual_cost`; actual error: trapezoid of (reference - y)^2 on the
    1 kHz samples. The recorded thrusts must be the controller law on the recorded states and
    reference (else the reference or poles were paired wrongly). J_design and E_design
    (Eq. 32) are recomputed from the knots recovered from the recorded Path and compared with
    the recorded values; a mismatch beyond ``DESIGN_RTOL`` is listed in ``problems``.
    """
    problems = list(record.problems)
    design = record.design
    kind = str(design.get('design', WEIGHTED_SUM))
    steps = int(record.thrust.shape[0])
    dt_ns = np.diff(record.t_ns)
    if steps < 1 or record.state.shape[0] != steps + 1 or dt_ns.size == 0:
        raise ValueError(f'flight {record.flight_id}: {record.state.shape[0]} states and '
                         f'{steps} thrusts do not form a flight')
    if np.any(dt_ns != dt_ns[0]):
        problems.append('state stamps are not equally spaced')
    dt = float(dt_ns[0]) * 1e-9
    acc = plant.accelerations(record.state[:-1], record.thrust[:, 0], record.thrust[:, 1])
    problems += _replant_problems(record, dt)
    ref, ref_problems = _reference_at(record)
    problems += ref_problems
    law = record.law()
    if law.uses_reference_rates and record.reference_rates is None:
        problems.append(f'law {law.name} uses the reference rates but the plan\'s knots are '
                        'not recorded: thrust check without them')
    u1, u2 = replay_law(law, record.state[:-1], ref[:-1], dt)
    thrust_gap = float(np.max(np.abs(np.stack([u1, u2], axis=-1) - record.thrust)))
    if not thrust_gap <= THRUST_ATOL:
        problems.append(f'recorded thrust is not the controller law {law.spec} with the PD '
                        f'of Eqs. (15)-(16) on the recorded state and reference (max |difference| '
                        f'{thrust_gap:.3g} N): reference or controller do not belong to this '
                        f'flight')
    actual_j = float(tracking.actual_cost(acc, dt))
    actual_e = float(tracking.actual_error(ref[:, 0], record.state[:, plant.Y], dt))
    j_design = float(design.get('J_design', math.nan))
    e_design = float(design.get('E_design', math.nan))
    j_path = e_path = math.nan
    try:
        knots = int(float(design['knots']))
        horizon = float(design['horizon'])
        lam = float(design['lambda'])
        h = horizon / knots
        t = record.reference_t_ns.astype(float) * 1e-9
        _, v, a = knot_profile_from_samples(t, record.reference_z, knots, horizon)
        j_path = metrics.j_design(a, h)
        if kind == WEIGHTED_SUM:
            op = estimators.operator(str(design['estimator']), knots, h, lam)
            e_path = metrics.e_design(op @ v, h)
    except (KeyError, ValueError, np.linalg.LinAlgError) as exc:
        problems.append(f'design metrics not recomputable from the Path: {exc}')
    for name, recorded, recomputed in (('J_design', j_design, j_path),
                                       ('E_design', e_design, e_path)):
        if math.isfinite(recomputed) and not math.isclose(
                recomputed, recorded, rel_tol=DESIGN_RTOL, abs_tol=1e-9):
            problems.append(f'{name} mismatch: recorded {recorded!r}, from the Path '
                            f'{recomputed!r}')
    return FlightMetrics(
        flight_id=record.flight_id, bag=record.bag, kind=kind,
        mu=record.mu if kind == WEIGHTED_SUM else None, controller=dict(record.controller),
        estimator=str(design.get('estimator', '')), J_design=j_design, E_design=e_design,
        J_design_path=j_path, E_design_path=e_path, actual_J=actual_j, actual_E=actual_e,
        steps=steps, problems=problems)


@dataclass
class ControllerAnalysis(ControllerNamed):
    """One controller: design front, pseudo front, best compromise, spring (Eq. 34)."""

    controller: dict                    # law, params, gains, controller_id, lambda
    lam: float
    sweep: list[FlightMetrics]          # weighted-sum flights, one per mu, sorted by mu
    best: FlightMetrics
    head: FlightMetrics | None          # mu = 0
    spring: SpringModel | None
    optimal: FlightMetrics | None       # closed-loop-optimal reference, if flown
    flights: int
    problems: list[str] = field(default_factory=list)

    @property
    def law(self) -> str:
        """The law's name (its family for Results 1-3)."""
        return str(self.controller['law'])

    @property
    def label(self) -> str:
        """Human name: the SPEC without defaulted optional parameters."""
        params = ','.join(f'{k}={v:g}' for k, v in self.controller.get('params', {}).items())
        return f'{self.law}:{params}'

    @property
    def tag(self) -> str:
        """File-name tag (:func:`controller_tag`)."""
        return controller_tag(self.controller)

    @property
    def design_front(self) -> np.ndarray:
        """(n, 2) array of (J_design, E_design) along the sweep, Eq. (32)."""
        return np.array([[f.J_design, f.E_design] for f in self.sweep])

    @property
    def pseudo_front(self) -> np.ndarray:
        """(n, 2) array of (actual cost, actual error) along the sweep."""
        return np.array([[f.actual_J, f.actual_E] for f in self.sweep])

    @property
    def mus(self) -> np.ndarray:
        """The sweep's mu values, ascending."""
        return np.array([f.mu for f in self.sweep])


def analyse_controller(flights: list[FlightMetrics]) -> ControllerAnalysis:
    """Combine the flights of one controller into its fronts, best compromise and spring."""
    if not flights:
        raise ValueError('no flights for this controller')
    controller = flights[0].controller
    name = controller_tag(controller)
    problems: list[str] = []
    by_mu: dict[float, FlightMetrics] = {}
    optimal = None
    for f in flights:
        if f.kind == CLOSED_LOOP_OPTIMAL:
            optimal = f
        elif f.mu is not None and f.mu not in by_mu:
            by_mu[f.mu] = f
    sweep = [by_mu[mu] for mu in sorted(by_mu)]
    if not sweep:
        raise ValueError(f'{name}: no weighted-sum flight')
    best = min(sweep, key=lambda f: f.actual_J)
    head = by_mu.get(0.0)
    spring = None
    if head is None:
        problems.append(f'{name}: no flight at mu = 0: spring model not available')
    else:
        try:
            spring = spring_from_front(head.actual_J, best.actual_J)
        except ValueError as exc:
            problems.append(f'{name}: {exc}')
    return ControllerAnalysis(controller=controller, lam=float(controller['lambda']),
                              sweep=sweep, best=best, head=head, spring=spring,
                              optimal=optimal, flights=len(flights), problems=problems)


def group_by_controller(flights: list[FlightMetrics]) -> list[list[FlightMetrics]]:
    """Flights grouped per controller id; by law, then slowest (smallest |lambda|) first."""
    groups: dict[str, list[FlightMetrics]] = {}
    for f in flights:
        groups.setdefault(f.controller_id, []).append(f)

    def order(cid: str):
        c = groups[cid][0].controller
        return (c['law'] != 'lqr_poles', c['law'], abs(float(c['lambda'])), cid)
    return [groups[c] for c in sorted(groups, key=order)]
