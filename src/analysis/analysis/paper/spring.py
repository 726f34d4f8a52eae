"""The spring model of the pseudo front's 'neck', Eqs. (33)-(34).

A rope of length 2b, fixed at both ends and pulled in its middle by 1 N, sags by a; Hooke's
law (Eq. 33) gives its spring constant, Eq. (34):
``k = 1 / (4 a (1 - (1 + (a/b)^2)^(-1/2)))``. The study maps the pseudo front onto it
(experiment spec): 2b = actual cost at mu = 0 (the head), a = that cost minus the least
actual cost.
"""
from dataclasses import dataclass
import math


@dataclass(frozen=True)
class SpringModel:
    """Spring parameters of one pseudo front: sag a, half length b, constant k (Eq. 34)."""

    a: float
    b: float
    k: float


def spring_constant(a: float, b: float) -> float:
    """Spring constant k of Eq. (34) for sag ``a`` > 0 and half length ``b`` > 0.

    ``1 - (1 + r^2)^(-1/2)`` is evaluated as ``r^2 / (s (1 + s))`` with ``s = sqrt(1 + r^2)``,
    which is exact algebraically and keeps full precision when a << b (k ~ b^2 / (2 a^3)).
    """
    a, b = float(a), float(b)
    if not (math.isfinite(a) and a > 0.0):
        raise ValueError(f'spring sag a must be finite and > 0, got {a!r}')
    if not (math.isfinite(b) and b > 0.0):
        raise ValueError(f'spring half length b must be finite and > 0, got {b!r}')
    r2 = (a / b) ** 2
    s = math.sqrt(1.0 + r2)
    return 1.0 / (4.0 * a * (r2 / (s * (1.0 + s))))


def spring_from_front(head_cost: float, least_cost: float) -> SpringModel:
    """Spring model of a pseudo front: 2b = ``head_cost`` (mu = 0), a = head - least cost.

    Raises ValueError when the least cost is not below the head cost (no neck: a <= 0).
    """
    head_cost, least_cost = float(head_cost), float(least_cost)
    a = head_cost - least_cost
    if not a > 0.0:
        raise ValueError(f'pseudo front has no neck: least actual cost {least_cost!r} is not '
                         f'below the cost at mu = 0 ({head_cost!r})')
    b = 0.5 * head_cost
    return SpringModel(a=a, b=b, k=spring_constant(a, b))
