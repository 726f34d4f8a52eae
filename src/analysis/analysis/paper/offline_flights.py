"""Offline flights: designs flown by the batch simulator with each row's own altitude law.

The layer below the study and the outputs: the planner core's designers (built once per
problem), the reference channels (r, v_ref, a_ref) of designs, one batch of
:func:`quad_sim.closed_loop.simulate` with :class:`altitude_lqr.law_batch.ControllerBatch`
(the laws the controller node runs), and the :class:`~analysis.bags.flight_record.FlightRecord` of
each flight, the same record the bag reader produces.
"""
import functools
from typing import Sequence

from altitude_lqr.altitude_law import AltitudeLaw, describe_law
from altitude_lqr.law_batch import ControllerBatch
import numpy as np
from pareto_planner.collocation import Design, DesignProblem, TrajectoryDesigner
from pareto_planner.planning import design_metrics
from pareto_planner.reference import channel_samples

from analysis.bags.flight_record import FlightRecord
from quad_sim import closed_loop, flight

RATE_HZ = 1000.0


@functools.lru_cache(maxsize=64)
def _designer(knots: int, horizon: float, target: float, lam: float, estimator: str,
              lower: float, upper: float) -> TrajectoryDesigner:
    return TrajectoryDesigner(DesignProblem(knots=knots, horizon=horizon, target=target,
                                            lam=lam, estimator=estimator, lower=lower,
                                            upper=upper))


def designer_for(p: DesignProblem) -> TrajectoryDesigner:
    """The planner core's designer of a problem (built once per process and problem)."""
    lower, upper = np.unique(p.lower), np.unique(p.upper)
    if lower.size != 1 or upper.size != 1:       # per-knot bounds: not cached
        return TrajectoryDesigner(p)
    return _designer(p.knots, p.horizon, p.target, p.lam, p.estimator, float(lower[0]),
                     float(upper[0]))


def fly_references(references: np.ndarray, laws: Sequence[AltitudeLaw],
                   rate_hz: float = RATE_HZ) -> closed_loop.ClosedLoopResult:
    """Fly every row of ``references`` (B, K+1, 3: r, v_ref, a_ref) with its own law.

    ``references`` may also be (B, K+1) altitude samples alone (laws without rates); when no
    law uses the rates the simulator gets those (a third of the data per step, the same
    numbers).
    """
    dt = 1.0 / rate_hz
    control = ControllerBatch(list(laws), dt)
    if references.ndim == 3 and not control.uses_reference_rates:
        references = references[..., 0]
    return closed_loop.simulate(references, control, dt)


def channels_of(designs: list[Design], rate_hz: float, rates: bool = True) -> np.ndarray:
    """Samples (r, v_ref, a_ref) of designs (any mix of problems): (B, K+1, 3).

    Without ``rates``, the altitude samples alone: (B, K+1).
    """
    out = [None] * len(designs)
    groups: dict[int, list[int]] = {}
    for i, d in enumerate(designs):
        groups.setdefault(id(d.problem), []).append(i)
    for rows in groups.values():
        ch = channel_samples(designs[rows[0]].problem, np.stack([designs[i].z for i in rows]),
                             rate_hz)
        ch = ch if rates else ch[..., 0]
        for j, i in enumerate(rows):
            out[i] = ch[j]
    return np.stack(out)


def record_of(design: Design, law: AltitudeLaw, flight_id: int, channels: np.ndarray,
              state: np.ndarray, thrust: np.ndarray, rate_hz: float,
              bag: str = 'offline') -> FlightRecord:
    """The FlightRecord of one offline flight (samples at k / rate_hz, as the graph's)."""
    t_ns = flight.step_times_ns(channels.shape[0], 1.0 / rate_hz)
    rates = channels[:, 1:].copy() if channels.ndim == 2 else None
    z = channels[:, 0] if channels.ndim == 2 else channels
    return FlightRecord(flight_id=flight_id, bag=bag,
                        design=design_metrics(design, law, flight_id, rate_hz),
                        controller=describe_law(law), reference_t_ns=t_ns.copy(),
                        reference_z=z.copy(), t_ns=t_ns, state=state,
                        thrust=thrust, reference_rates=rates)


def fly_designs(designs: list[Design], laws: list[AltitudeLaw], rate_hz: float = RATE_HZ,
                first_id: int = 0, bag: str = 'offline') -> list[FlightRecord]:
    """Fly designs (any mix of controllers) in one batch; one FlightRecord per design."""
    if not designs:
        return []
    ch = channels_of(designs, rate_hz)
    result = fly_references(ch, laws, rate_hz)
    return [record_of(d, laws[i], first_id + i, ch[i], result.state[i], result.thrust[i],
                      rate_hz, bag) for i, d in enumerate(designs)]


def estimator_comparison(law: AltitudeLaw, problem: DesignProblem, mus: np.ndarray,
                         rate_hz: float = RATE_HZ) -> dict:
    """Beyond the paper: design and pseudo fronts of one controller for eq24, eq29 and eq30."""
    mus = np.asarray(mus, dtype=float)
    out = {}
    for name in ('eq24', 'eq29', 'eq30'):
        p = DesignProblem(knots=problem.knots, horizon=problem.horizon, target=problem.target,
                          lam=problem.lam, estimator=name, lower=problem.lower,
                          upper=problem.upper)
        designs = designer_for(p).sweep(mus)
        result = fly_references(channels_of(designs, rate_hz), [law] * len(designs), rate_hz)
        out[name] = {'mu': mus.tolist(), 'J_design': [float(d.J) for d in designs],
                     'E_design': [float(d.E) for d in designs],
                     'actual_J': result.cost.tolist(), 'actual_E': result.error.tolist()}
    return out
