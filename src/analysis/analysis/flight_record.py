"""One recorded flight, as the bag reader hands it to the offline analysis.

This is the contract between :mod:`analysis.bag_reader` (MCAP -> flights) and the frontier
analysis: everything needed to recompute the design metrics from the reference Path and the
actual cost and error (experiment spec) from the recorded states and thrusts.
"""
from dataclasses import dataclass, field

import numpy as np


@dataclass
class FlightRecord:
    """A flight between its ``flight_start`` and ``flight_end`` markers."""

    flight_id: int
    bag: str
    #: Design metrics the planner published for the reference flown (key/values, parsed):
    #: at least mu, J_design, E_design, estimator, status, poles/lambda, design kind.
    design: dict
    #: Controller pole pair (p1, p2) in force during the flight.
    poles: tuple[float, float]
    reference_t_ns: np.ndarray   # (R,) int64 Path pose stamps
    reference_z: np.ndarray      # (R,) Path altitudes
    t_ns: np.ndarray             # (K+1,) int64 state stamps, 0 .. T
    state: np.ndarray            # (K+1, 6) paper state [x, y, q, xdot, ydot, qdot]
    thrust: np.ndarray           # (K, 2) u1, u2 applied over each step
    end_status: str = 'ok'       # the flight_end marker's status
    problems: list[str] = field(default_factory=list)
    #: Parsed values of the flight's markers: {'start': {...}, 'end': {...}} (added by H3).
    markers: dict = field(default_factory=dict)

    @property
    def mu(self) -> float | None:
        """The design weight mu (None for a reference not from the weighted sum)."""
        value = self.design.get('mu')
        return None if value is None else float(value)
