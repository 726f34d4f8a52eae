"""One recorded flight, as the bag reader hands it to the offline analysis.

This is the contract between :mod:`analysis.bags.bag_reader` (MCAP -> flights) and the frontier
analysis: everything needed to recompute the design metrics from the reference Path and the
actual cost and error (experiment spec) from the recorded states and thrusts.
"""
from dataclasses import dataclass, field

from altitude_lqr.altitude_law import AltitudeLaw
from altitude_lqr.law_registry import build_law
from altitude_lqr.reference import reference_with_rates
import numpy as np

from quad_sim import plant


def rates_from_knots(t_ns: np.ndarray, z: np.ndarray, knots: tuple | None
                     ) -> np.ndarray | None:
    """Reference velocity and acceleration (R, 2) at the Path stamps from the plan's knots.

    ``knots`` is (t, y, v, a); the rates are computed as the controller computes them. None
    without knots.
    """
    if knots is None:
        return None
    samples = reference_with_rates(t_ns, z, knots[0], knots[2])
    return np.stack([samples.v, samples.a], axis=-1)


class ControllerNamed:
    """Views of a ``controller`` dict (law, params, gains, controller_id, lambda)."""

    controller: dict

    @property
    def controller_id(self) -> str:
        """The controller id (law and parameter digest) the flight was flown with."""
        return str(self.controller['controller_id'])

    @property
    def poles(self) -> tuple[float, float] | None:
        """Pole pair (p1, p2) of a law parametrised by poles, else None."""
        params = self.controller.get('params', {})
        if 'p1' in params and 'p2' in params:
            return float(params['p1']), float(params['p2'])
        return None


@dataclass
class FlightRecord(ControllerNamed):
    """A flight between its ``flight_start`` and ``flight_end`` markers."""

    flight_id: int
    bag: str
    #: Design metrics the planner published for the reference flown (key/values, parsed):
    #: at least mu, J_design, E_design, estimator, status, lambda, controller, design kind.
    design: dict
    #: Controller in force: law, params, gains, controller_id, lambda
    #: (:func:`altitude_lqr.altitude_law.law_from_status`).
    controller: dict
    reference_t_ns: np.ndarray   # (R,) int64 Path pose stamps
    reference_z: np.ndarray      # (R,) Path altitudes
    t_ns: np.ndarray             # (K+1,) int64 state stamps, 0 .. T
    state: np.ndarray            # (K+1, 6) paper state [x, y, q, xdot, ydot, qdot]
    thrust: np.ndarray           # (K, 2) u1, u2 applied over each step
    end_status: str = 'ok'       # the flight_end marker's status
    problems: list[str] = field(default_factory=list)
    #: Parsed values of the flight's markers: {'start': {...}, 'end': {...}}.
    markers: dict = field(default_factory=dict)
    #: (R, 2) reference velocity and acceleration at the Path stamps (from the plan's knots),
    #: None where the plan's knots are not known.
    reference_rates: np.ndarray | None = None

    def law(self) -> AltitudeLaw:
        """The altitude law the flight was flown with (ValueError if it cannot be built)."""
        model = plant.PlantParams(**self.controller.get('model', {}))
        return build_law(self.controller['law'], self.controller['params'], model)

    @property
    def mu(self) -> float | None:
        """The design weight mu (None for a reference not from the weighted sum)."""
        value = self.design.get('mu')
        return None if value is None else float(value)
