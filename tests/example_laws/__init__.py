"""A user's altitude law, registered from outside the four packages (entry point).

``tests/setup.py`` registers it in the ``altitude_lqr.laws`` entry-point group; the controller
node, the offline simulator and ``experiment`` find it by name (``smooth_pd``).
"""
import math

from altitude_lqr.altitude_law import AltitudeLaw, LawParameter
import numpy as np


class SmoothPD(AltitudeLaw):
    """PD whose position term saturates: M g + kp e_max tanh((r - y) / e_max) - kd v.

    Not linear in the reference (the tanh), no batch fields: the offline simulator flies it
    row by row in plain floats, as the controller node does.
    """

    name = 'smooth_pd'
    parameters = (
        LawParameter('kp', 2160.0, 'stiffness for small errors [N/m]', 1e-6, 1e9),
        LawParameter('kd', 118.8, 'damping on the measured climb rate [N s/m]', 0.0, 1e9),
        LawParameter('e_max', 0.5, 'altitude error at which the pull saturates [m]', 1e-6, 1e3),
    )

    def configure(self) -> None:
        """Gains from the parameters."""
        self.kp, self.kd, self.e_max = (self.values[k] for k in ('kp', 'kd', 'e_max'))

    def thrust_sum(self, y, v, r, v_ref, a_ref):
        """The saturating PD's u1 + u2."""
        return (self.model.hover_thrust + self.kp * self.e_max * math.tanh((r - y) / self.e_max)
                - self.kd * v)

    def closed_loop_poles(self) -> np.ndarray:
        """Poles of the loop linearised at zero error: M s^2 + kd s + kp."""
        return np.roots([self.model.mass, self.kd, self.kp])

    @property
    def linear_in_reference(self) -> bool:
        """The tanh makes the loop non-linear in the reference."""
        return False

    def gains(self) -> dict[str, float]:
        """The gains in force."""
        return {'kp': self.kp, 'kd': self.kd, 'e_max': self.e_max}
