"""Where laws are found by name, and the one controller SPEC syntax ``law:name=value,...``.

The built-in laws (:mod:`altitude_lqr.laws`) and every law a Python package registers in the
entry-point group ``altitude_lqr.laws`` (``name = module:Class``, the class an
:class:`~altitude_lqr.altitude_law.AltitudeLaw`). The controller node, the offline simulator
and the study all build laws here, so a user law needs no change to this workspace.
"""
from importlib import metadata
import math
from typing import Mapping

from altitude_lqr.altitude_law import AltitudeLaw, format_value
from altitude_lqr.laws import BUILTIN_LAWS, DEFAULT_LAW
from quad_sim import plant

ENTRY_POINT_GROUP = 'altitude_lqr.laws'

__all__ = ['DEFAULT_LAW', 'ENTRY_POINT_GROUP', 'available_laws', 'build_law', 'law_class',
           'law_from_spec', 'parse_pole_pairs', 'parse_spec', 'poles_spec']


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def available_laws() -> list[str]:
    """Names of every law: built-in and registered."""
    return sorted(set(BUILTIN_LAWS) | set(_entry_points()))


def law_class(name: str) -> type[AltitudeLaw]:
    """The law class registered as ``name``; ValueError naming the known laws otherwise."""
    if name in BUILTIN_LAWS:
        return BUILTIN_LAWS[name]
    ep = _entry_points().get(name)
    if ep is None:
        raise ValueError(f'unknown law {name!r}; available: {", ".join(available_laws())}')
    try:
        cls = ep.load()
    except Exception as exc:   # a user package may fail in any way: name it, never crash
        raise ValueError(f'law {name!r} ({ep.value}) failed to load: {exc}') from None
    if not (isinstance(cls, type) and issubclass(cls, AltitudeLaw)):
        raise ValueError(f'law {name!r} ({ep.value}) is not an AltitudeLaw subclass')
    if cls.name != name:
        raise ValueError(f'law {name!r} ({ep.value}) calls itself {cls.name!r}')
    return cls


def build_law(name: str, values: Mapping[str, float] | None = None,
              model: plant.PlantParams = plant.PlantParams(), dt: float = plant.DT,
              ) -> AltitudeLaw:
    """Build and validate the law ``name`` with ``values`` (unnamed ones at their default)."""
    return law_class(name)(values or {}, model, dt)


def parse_spec(text: str) -> tuple[str, dict[str, float]]:
    """Parse ``law:name=value,...`` (or ``law`` alone); ValueError naming what does not parse."""
    text = str(text).strip()
    name, sep, rest = text.partition(':')
    name = name.strip()
    if not name or not name.replace('_', '').isalnum():
        raise ValueError(f'controller {text!r} does not parse: expected law:name=value,... '
                         f'(e.g. pid:kp=2160,ki=500,kd=118.8)')
    values: dict[str, float] = {}
    for item in (rest.split(',') if sep and rest.strip() else []):
        key, eq, value = item.partition('=')
        key = key.strip()
        if not eq or not key:
            raise ValueError(f'controller {text!r} does not parse: {item!r} is not name=value')
        if key in values:
            raise ValueError(f'controller {text!r}: parameter {key!r} given twice')
        try:
            values[key] = float(value)
        except ValueError:
            raise ValueError(f'controller {text!r}: {key}={value.strip()!r} is not a number'
                             ) from None
    return name, values


def law_from_spec(text: str, model: plant.PlantParams = plant.PlantParams(),
                  dt: float = plant.DT) -> AltitudeLaw:
    """The law of a controller SPEC; every required parameter must be named in it."""
    name, values = parse_spec(text)
    cls = law_class(name)
    missing = [p.name for p in cls.parameters if p.required and p.name not in values]
    if missing:
        raise ValueError(f'controller {text!r}: missing parameter {missing[0]!r} of law '
                         f'{name} (needs {", ".join(p.name for p in cls.parameters)})')
    return cls(values, model, dt)


def parse_pole_pairs(text: str) -> list[tuple[float, float]]:
    """Parse the one pole-pair syntax ``P1,P2[,P1,P2...]`` (finite, negative); ValueError."""
    try:
        flat = [float(v) for v in str(text).replace(' ', ',').split(',') if v]
    except ValueError:
        raise ValueError(f'pole pairs {text!r} are not "P1,P2[,P1,P2...]" '
                         '(e.g. -20,-200)') from None
    if not flat or len(flat) % 2:
        raise ValueError(f'pole pairs {text!r} need an even number of values')
    if not all(math.isfinite(p) and p < 0.0 for p in flat):
        raise ValueError(f'poles {text!r} must all be finite and negative')
    return [(flat[i], flat[i + 1]) for i in range(0, len(flat), 2)]


def poles_spec(p1: float, p2: float) -> str:
    """The SPEC of the paper's law for a pole pair: ``lqr_poles:p1=-20,p2=-200``."""
    for v in (p1, p2):
        if not math.isfinite(float(v)):
            raise ValueError(f'pole {v!r} is not finite')
    return f'lqr_poles:p1={format_value(p1)},p2={format_value(p2)}'
