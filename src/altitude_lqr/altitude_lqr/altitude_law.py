"""Altitude laws as plug-ins: the interface every law implements, its parameters, its identity.

An altitude law plays the role of Eq. (13): from the altitude y, the climb rate v and the
reference sample (r, and where the law uses them the collocated reference's v_ref and a_ref,
Eq. 27) it computes the thrust sum u1 + u2. The attitude/position PD of Eqs. (15)-(16) and
the thrust split (inverse of Eq. 9) are shared by every law (:mod:`altitude_lqr.control_laws`).

A law declares its parameters (:class:`LawParameter`: default, description, range), is built
from a dict of them with validation (:meth:`AltitudeLaw.__init__`), keeps its own per-flight
memory (:meth:`AltitudeLaw.reset` at flight start), reports the equivalent first-order
eigenvalue lambda the planner's error estimate needs (Eq. 28) and whether it is linear in the
reference (superposition of flights allowed). Its ``thrust_sum`` broadcasts: plain floats in
the controller node, arrays over a batch of flights offline (:mod:`altitude_lqr.law_batch`).
"""
from dataclasses import dataclass
import hashlib
import math
from typing import ClassVar, Mapping

import numpy as np

from quad_sim import plant


@dataclass(frozen=True)
class LawParameter:
    """One parameter of a law: its default (also the ROS default), meaning and closed range."""

    name: str
    default: float
    description: str
    low: float = -math.inf
    high: float = math.inf
    required: bool = True   # must be named in a controller SPEC (``law:name=value,...``)


def format_value(value: float) -> str:
    """Shortest lossless text of a parameter value ('2160', '118.8', '-20')."""
    text = repr(float(value))
    return text[:-2] if text.endswith('.0') else text


class AltitudeLaw:
    """Base class of altitude laws: u1 + u2 from (y, v) and the reference sample.

    Subclasses set :attr:`name`, :attr:`parameters`, and implement :meth:`configure` (derive
    gains from ``self.values``), :meth:`thrust_sum`, :meth:`closed_loop_poles` and
    :meth:`gains`. Laws with memory (an integral, a filter) override :meth:`reset` and
    advance their memory by one controller period in each :meth:`thrust_sum` call.
    ``batch_fields`` names the attributes that :func:`altitude_lqr.law_batch.stack_laws`
    turns into per-row arrays so one call serves many flights; a law without them is flown
    row by row offline.
    """

    name: ClassVar[str] = ''
    parameters: ClassVar[tuple[LawParameter, ...]] = ()
    uses_reference_rates: ClassVar[bool] = False
    has_memory: ClassVar[bool] = False     # per-flight state advanced by each thrust_sum
    batch_fields: ClassVar[tuple[str, ...]] = ()

    def __init__(self, values: Mapping[str, float] | None = None,
                 model: plant.PlantParams = plant.PlantParams(), dt: float = plant.DT) -> None:
        self.values = validate_values(type(self), dict(values or {}))
        self.model = model
        self.configure()
        check_stable(self, dt)
        self.reset(None, dt)

    # -- what a law implements ------------------------------------------------------------------
    def configure(self) -> None:
        """Derive the law's gains from ``self.values`` and ``self.model`` (scalars)."""

    def thrust_sum(self, y, v, r, v_ref, a_ref):
        """Thrust sum u1 + u2 [N] for altitude y, climb rate v and the reference sample."""
        raise NotImplementedError

    def closed_loop_poles(self) -> np.ndarray:
        """Poles of the altitude loop (continuous time) closed by this law on the model."""
        raise NotImplementedError

    def discrete_closed_loop(self, dt: float) -> np.ndarray | None:
        """Matrix of the loop sampled at ``dt`` with zero-order hold, None if not known."""
        return None

    def gains(self) -> dict[str, float]:
        """The gains in force (for the controller status and the summary)."""
        return {}

    @property
    def equivalent_eigenvalue(self) -> float:
        """Equivalent first-order eigenvalue lambda of Eq. (28) (default: slowest pole)."""
        return float(np.max(np.real(self.closed_loop_poles())))

    @property
    def linear_in_reference(self) -> bool:
        """True when the level closed loop is linear in the reference (superposition holds)."""
        return True

    def reset(self, rows: int | None = None, dt: float = plant.DT) -> None:
        """Start a flight: clear the per-flight memory (``rows`` flights at once, or one)."""
        self.dt = float(dt)

    # -- provided -------------------------------------------------------------------------------
    @property
    def spec(self) -> str:
        """The law as a controller SPEC, every parameter named: ``pid:kp=2160,ki=500,...``."""
        return self.name + ':' + ','.join(f'{p.name}={format_value(self.values[p.name])}'
                                          for p in self.parameters)

    @property
    def controller_id(self) -> str:
        """Law name and a digest of its parameters: pairs flights with their controller."""
        return f'{self.name}-{hashlib.sha1(self.spec.encode()).hexdigest()[:10]}'

    def describe(self) -> dict:
        """Law, parameters, gains, lambda and id: what the status and the summary report."""
        return {'law': self.name, 'params': dict(self.values), 'gains': self.gains(),
                'lambda': self.equivalent_eigenvalue, 'controller_id': self.controller_id,
                'spec': self.spec}


def status_values(law: AltitudeLaw) -> dict:
    """The law as status key/values: law, controller_id, lambda, param.<name>, gain.<name>."""
    values = {'law': law.name, 'controller_id': law.controller_id,
              'lambda': float(law.equivalent_eigenvalue)}
    values.update({f'param.{k}': float(v) for k, v in law.values.items()})
    values.update({f'gain.{k}': float(v) for k, v in law.gains().items()})
    values.update({f'model.{k}': float(getattr(law.model, k)) for k in ('mass', 'arm',
                                                                         'gravity')})
    return values


def law_from_status(values: dict) -> dict | None:
    """Inverse of :func:`status_values` on parsed values: law, params, gains, id, lambda."""
    law, cid = values.get('law'), values.get('controller_id')
    if not isinstance(law, str) or not isinstance(cid, str):
        return None
    params = {k[6:]: float(v) for k, v in values.items() if k.startswith('param.')}
    gains = {k[5:]: float(v) for k, v in values.items() if k.startswith('gain.')}
    model = {k[6:]: float(v) for k, v in values.items() if k.startswith('model.')}
    return {'law': law, 'controller_id': cid, 'params': params, 'gains': gains,
            'model': model, 'lambda': float(values.get('lambda', math.nan))}


def describe_law(law: AltitudeLaw) -> dict:
    """:func:`law_from_status` of the law itself (what a record of its flights carries)."""
    return law_from_status(status_values(law))


def validate_values(cls: type, values: dict) -> dict[str, float]:
    """Complete ``values`` with defaults and check them; ValueError naming the first problem."""
    known = {p.name: p for p in cls.parameters}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f'law {cls.name}: unknown parameter {unknown[0]!r} '
                         f'(parameters: {", ".join(known) or "none"})')
    out = {}
    for p in cls.parameters:
        value = values.get(p.name, p.default)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                             np.integer)):
            raise ValueError(f'law {cls.name}: parameter {p.name}={value!r} is not a real number')
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f'law {cls.name}: parameter {p.name}={value!r} is not finite')
        if not p.low <= value <= p.high:
            raise ValueError(f'law {cls.name}: parameter {p.name}={format_value(value)} is out '
                             f'of range [{format_value(p.low)}, {format_value(p.high)}]')
        out[p.name] = value
    return out


def check_stable(law: AltitudeLaw, dt: float) -> None:
    """Refuse a law whose closed loop is unstable, continuous or sampled at ``dt``."""
    poles = np.asarray(law.closed_loop_poles())
    if not np.all(np.isfinite(poles)) or np.any(np.real(poles) >= 0.0):
        raise ValueError(f'law {law.name}: closed loop unstable, poles '
                         f'{_poles_text(poles)}')
    m = law.discrete_closed_loop(dt)
    if m is not None:
        z = np.linalg.eigvals(m)
        if np.any(np.abs(z) >= 1.0):
            raise ValueError(f'law {law.name}: closed loop unstable when sampled at '
                             f'{1.0 / dt:g} Hz (poles {_poles_text(poles)}, sampled '
                             f'eigenvalues of modulus up to {np.max(np.abs(z)):.4g})')


def _poles_text(poles: np.ndarray) -> str:
    return '[' + ', '.join(f'{complex(p).real:.6g}' if abs(complex(p).imag) < 1e-12
                           else f'{complex(p):.6g}' for p in np.atleast_1d(poles)) + ']'
