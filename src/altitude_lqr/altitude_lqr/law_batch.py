"""Many controllers flown at once: per-row laws for the offline batch simulator.

:class:`ControllerBatch` is the ``control(state, reference)`` callable of
:func:`quad_sim.closed_loop.simulate`: row i of the batch is flown by ``laws[i]``. Rows of
one law class are stacked into one law with per-row gain arrays (:func:`stack_laws`), so a
batch costs one numpy call per law class and step; a law without ``batch_fields`` is flown
row by row in plain floats, as the controller node flies it. The thrust split and the PD of
Eqs. (15)-(16) are the controller node's (:func:`altitude_lqr.control_laws.thrusts_from_sum`).
"""
import copy
from typing import Sequence

import numpy as np

from altitude_lqr.altitude_law import AltitudeLaw
from altitude_lqr.control_laws import PDGains, thrusts_from_sum
from quad_sim import plant

#: Columns of the reference handed to a law: altitude r, velocity v_ref, acceleration a_ref.
R, V_REF, A_REF = range(3)


def stack_laws(laws: Sequence[AltitudeLaw]) -> AltitudeLaw:
    """One law of the class of ``laws`` whose ``batch_fields`` hold one entry per law."""
    first = laws[0]
    if any(type(law) is not type(first) for law in laws):
        raise ValueError('stack_laws needs laws of one class')
    if not first.batch_fields:
        raise ValueError(f'law {first.name} has no batch_fields: it cannot be stacked')
    stacked = copy.copy(first)
    for name in first.batch_fields:
        setattr(stacked, name, np.array([float(getattr(law, name)) for law in laws]))
    return stacked


class ControllerBatch:
    """Rotor thrusts for a batch of flights, row i flown by ``laws[i]`` (reset at creation)."""

    def __init__(self, laws: Sequence[AltitudeLaw], dt: float = plant.DT,
                 pd: PDGains = PDGains(), model: plant.PlantParams | None = None) -> None:
        if not laws:
            raise ValueError('a controller batch needs at least one law')
        self.model = laws[0].model if model is None else model
        if any(law.model != self.model for law in laws):
            raise ValueError('every law of a batch must use the same controller model')
        self.pd = pd
        self.rows = len(laws)
        self.single = None
        self._groups: list[tuple[np.ndarray | slice, AltitudeLaw]] = []
        self._rowwise: list[tuple[int, AltitudeLaw]] = []
        self._whole: AltitudeLaw | None = None
        self._zeros = np.zeros(self.rows)
        self._zeros.flags.writeable = False
        if self.rows == 1:
            self.single = copy.deepcopy(laws[0])
            self.single.reset(None, dt)
            return
        by_class: dict[type, list[int]] = {}
        for i, law in enumerate(laws):
            by_class.setdefault(type(law), []).append(i)
        for cls, rows in by_class.items():
            if cls.batch_fields:
                law = stack_laws([laws[i] for i in rows])
                law.reset(len(rows), dt)
                index = slice(None) if len(rows) == self.rows else np.array(rows)
                self._groups.append((index, law))
                if len(rows) == self.rows:
                    self._whole = law
            else:
                for i in rows:
                    law = copy.deepcopy(laws[i])
                    law.reset(None, dt)
                    self._rowwise.append((i, law))

    @property
    def uses_reference_rates(self) -> bool:
        """Whether any law of the batch needs v_ref and a_ref (else altitude samples do)."""
        laws = [self.single] if self.single is not None else (
            [law for _, law in self._groups] + [law for _, law in self._rowwise])
        return any(law.uses_reference_rates for law in laws)

    def __call__(self, state: np.ndarray, reference) -> tuple:
        """(u1, u2) for the batch's states (B, 6) and reference samples (B, 3) or (B,).

        A batch of one takes the state (6,) and the sample (r, v_ref, a_ref) as floats.
        Altitude samples alone ((B,), or one float) mean v_ref = a_ref = 0.
        """
        if self.single is not None:
            r, v_ref, a_ref = (reference, 0.0, 0.0) if isinstance(reference, float) else reference
            total = self.single.thrust_sum(float(state[plant.Y]), float(state[plant.YDOT]),
                                           r, v_ref, a_ref)
            return thrusts_from_sum(state, float(total), self.pd, self.model)
        y, v = state[:, plant.Y], state[:, plant.YDOT]
        if reference.ndim == 1:
            r, v_ref, a_ref = reference, self._zeros, self._zeros
        else:
            r, v_ref, a_ref = reference[:, R], reference[:, V_REF], reference[:, A_REF]
        if self._whole is not None:          # one law class for every row: one call
            total = self._whole.thrust_sum(y, v, r, v_ref, a_ref)
            return thrusts_from_sum(state, total, self.pd, self.model)
        total = np.empty(self.rows)
        for index, law in self._groups:
            total[index] = law.thrust_sum(y[index], v[index], r[index], v_ref[index],
                                          a_ref[index])
        for i, law in self._rowwise:
            total[i] = law.thrust_sum(float(y[i]), float(v[i]), float(r[i]), float(v_ref[i]),
                                      float(a_ref[i]))
        return thrusts_from_sum(state, total, self.pd, self.model)


def replay_law(law: AltitudeLaw, state: np.ndarray, reference: np.ndarray,
               dt: float = plant.DT, pd: PDGains = PDGains()) -> tuple[np.ndarray, np.ndarray]:
    """The commands (u1, u2) the law gives along recorded states (K, 6) and samples (K, 3).

    Its memory starts at flight start and is fed by the recorded states, as in the node. A
    memoryless law that stacks is evaluated in one vectorised call over the K samples.
    """
    state = np.asarray(state, dtype=float)
    reference = np.asarray(reference, dtype=float)
    if not law.has_memory and law.batch_fields:
        fresh = copy.copy(law)
        fresh.reset(state.shape[0], dt)
        total = fresh.thrust_sum(state[:, plant.Y], state[:, plant.YDOT], reference[:, R],
                                 reference[:, V_REF], reference[:, A_REF])
        total = np.broadcast_to(np.asarray(total, dtype=float), (state.shape[0],))
        return thrusts_from_sum(state, total, pd, law.model)
    batch = ControllerBatch([law], dt, pd)
    u = np.array([batch(s, tuple(r)) for s, r in zip(state, reference.tolist(), strict=True)])
    return u[:, 0], u[:, 1]
