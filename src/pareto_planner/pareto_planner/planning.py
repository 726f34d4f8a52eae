"""One plan from user settings: validation, the design (Eq. 23 or closed-loop optimal), samples.

Shared by the planner node and the ``plan`` CLI, so both refuse the same bad inputs with the
same reasons. Pure: no rclpy.
"""
from dataclasses import dataclass, field
import math

from altitude_lqr.altitude_law import AltitudeLaw
from altitude_lqr.law_registry import law_from_spec, poles_spec
import numpy as np

from pareto_planner.closed_loop_optimal import closed_loop_optimal
from pareto_planner.collocation import Design, DesignProblem, TrajectoryDesigner
from pareto_planner.estimators import ESTIMATORS
from pareto_planner.reference import reference_samples, sample_times

DESIGN_KINDS = ('weighted_sum', 'closed_loop_optimal')
#: Largest N accepted from users: the dense QP data grow as N^2 (N = 960 builds in ~20 s).
MAX_KNOTS = 1000
#: Largest reference a plan samples (horizon x sample rate): 10^6 samples, a 24 MB Path.
MAX_SAMPLES = 1_000_000
#: Altitude bounds of every knot, 0 <= y <= 5 m (experiment spec).
ALTITUDE_BOUNDS = (0.0, 5.0)
DEFAULT_CONTROLLER = poles_spec(-20.0, -200.0)


def design_problem(law: AltitudeLaw, knots: int = 60, horizon: float = 1.0,
                   target: float = 5.0, estimator: str = 'eq29',
                   lam: float = 0.0) -> DesignProblem:
    """The trajectory-design problem of Eq. (23) for a controller: the one factory.

    lambda is the law's equivalent eigenvalue (Eq. 28) unless ``lam`` (< 0) is given; the
    altitude bounds are the spec's [0, 5] m whatever the target.
    """
    return DesignProblem(knots=knots, horizon=horizon, target=target,
                         lam=lam if lam != 0.0 else law.equivalent_eigenvalue,
                         estimator=estimator, lower=ALTITUDE_BOUNDS[0],
                         upper=ALTITUDE_BOUNDS[1])


def _real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f'{name} must be a real number, got {value!r}')
    if not math.isfinite(value):
        raise ValueError(f'{name} must be finite, got {value!r}')
    return float(value)


def design_metrics(design: Design, law: AltitudeLaw, plan_id: int, rate_hz: float) -> dict:
    """The design metrics of a plan, as the planner node publishes them (Eq. 32: J, E).

    The one schema of ``/planner/design_metrics``; the offline study's records carry the same.
    """
    p = design.problem
    return {'plan_id': plan_id, 'design': design.kind,
            'mu': math.nan if design.mu is None else float(design.mu),
            'J_design': float(design.J), 'E_design': float(design.E),
            'estimator': p.estimator, 'lambda': float(p.lam), 'law': law.name,
            'controller': law.spec, 'controller_id': law.controller_id,
            'knots': int(p.knots), 'horizon': float(p.horizon), 'target': float(p.target),
            'sample_rate': float(rate_hz), 'status': design.status,
            'solver_path': design.solver_path}


@dataclass(frozen=True)
class PlanSettings:
    """Everything a plan depends on (the planner node's parameters)."""

    mu: float = 0.0
    controller: str = DEFAULT_CONTROLLER   # SPEC law:name=value,... (altitude_lqr)
    lam: float = 0.0                # 0.0: the law's equivalent eigenvalue (experiment spec)
    estimator: str = 'eq29'
    knots: int = 60
    horizon: float = 1.0
    target: float = 5.0
    sample_rate: float = 1000.0
    design: str = 'weighted_sum'
    error_weight: float = 0.0
    problem: DesignProblem = field(init=False, repr=False, default=None)
    law: AltitudeLaw = field(init=False, repr=False, default=None)

    def __post_init__(self) -> None:
        mu = _real('mu', self.mu)
        if mu < 0.0:
            raise ValueError(f'mu must be >= 0, got {mu!r}')
        law = law_from_spec(self.controller)
        lam = _real('lambda', self.lam)
        if lam > 0.0:
            raise ValueError(f'lambda must be negative (or 0.0 for the slower pole), got {lam!r}')
        if self.design not in DESIGN_KINDS:
            raise ValueError(f'unknown design {self.design!r}; choose one of '
                             f'{", ".join(DESIGN_KINDS)}')
        if self.estimator not in ESTIMATORS:
            raise ValueError(f'unknown estimator {self.estimator!r}; choose one of '
                             f'{", ".join(ESTIMATORS)}')
        weight = _real('error_weight', self.error_weight)
        if weight < 0.0:
            raise ValueError(f'error_weight must be >= 0, got {weight!r}')
        rate = _real('sample_rate', self.sample_rate)
        if isinstance(self.knots, (int, np.integer)) and self.knots > MAX_KNOTS:
            raise ValueError(f'knots must be <= {MAX_KNOTS}, got {self.knots!r}')
        horizon = _real('horizon', self.horizon)
        if horizon > 0.0 and rate > 0.0 and horizon * rate > MAX_SAMPLES:
            raise ValueError(f'horizon {horizon:g} s x sample_rate {rate:g} Hz = '
                             f'{horizon * rate:.4g} samples exceeds {MAX_SAMPLES}')
        if self.design == 'closed_loop_optimal' and not law.linear_in_reference:
            raise ValueError(f'closed_loop_optimal needs a law linear in the reference; '
                             f'{law.spec} is not')
        problem = design_problem(law, self.knots, horizon, self.target, self.estimator, lam)
        sample_times(problem.horizon, rate)
        for name, value in (('mu', mu), ('law', law), ('lam', lam),
                            ('error_weight', weight), ('sample_rate', rate),
                            ('problem', problem)):
            object.__setattr__(self, name, value)


@dataclass
class Plan:
    """A design and its reference samples at the sample rate."""

    settings: PlanSettings
    design: Design
    t: np.ndarray
    z: np.ndarray


class Planner:
    """Makes plans; keeps the designer (the CasADi formulation) while the problem is unchanged."""

    def __init__(self) -> None:
        self._key = None
        self._designer: TrajectoryDesigner | None = None

    def designer(self, problem: DesignProblem) -> TrajectoryDesigner:
        """The designer of ``problem`` (rebuilt only when the problem changes)."""
        key = (problem.knots, problem.horizon, problem.target, problem.lam, problem.estimator)
        if key != self._key:
            self._designer = TrajectoryDesigner(problem)
            self._key = key
        return self._designer

    def plan(self, settings: PlanSettings) -> Plan:
        """Design for ``settings``; raises DesignInfeasible (or ValueError) on failure."""
        designer = self.designer(settings.problem)
        if settings.design == 'closed_loop_optimal':
            design = closed_loop_optimal(settings.problem, settings.law,
                                         settings.error_weight, settings.sample_rate, designer)
        else:
            design = designer.solve(settings.mu)
        t, z = reference_samples(design, settings.sample_rate)
        return Plan(settings, design, t, z)
