"""Vectorised offline closed-loop simulator: many references flown at once.

Each step is one numpy operation over the whole batch, using the same plant step
(:func:`quad_sim.plant.step`) as the simulator node and whatever control law the caller
passes (the study passes an :class:`altitude_lqr.law_batch.ControllerBatch` of the same laws
the controller node runs), so the offline and the graph's numbers agree to round-off.
"""
from dataclasses import dataclass
from typing import Callable

import numpy as np

from quad_sim import plant, tracking

#: ``control(state[B, 6], reference_sample[B] or [B, C]) -> (u1[B], u2[B])``; for a batch of
#: one flight it is called with ``state[6]`` and float sample(s) (as the controller node is).
ControlLaw = Callable[[np.ndarray, np.ndarray], tuple]


@dataclass
class ClosedLoopResult:
    """States at the sample times, thrusts and plant accelerations per step, and the metrics."""

    t: np.ndarray          # (K+1,) sample times
    reference: np.ndarray  # (B, K+1) reference samples
    state: np.ndarray      # (B, K+1, 6)
    thrust: np.ndarray     # (B, K, 2) u1, u2 applied over each step
    acc: np.ndarray        # (B, K, 3) xddot, yddot, qddot in each step
    dt: float

    @property
    def cost(self) -> np.ndarray:
        """Actual cost per flight (experiment spec)."""
        return tracking.actual_cost(self.acc, self.dt)

    @property
    def error(self) -> np.ndarray:
        """Actual dynamic state error per flight (experiment spec)."""
        return tracking.actual_error(self.reference, self.state[..., plant.Y], self.dt)


def simulate(reference: np.ndarray, control: ControlLaw, dt: float = plant.DT,
             params: plant.PlantParams = plant.PlantParams(),
             x0: np.ndarray | None = None) -> ClosedLoopResult:
    """Fly every row of ``reference`` (samples at t_k = k*dt, k = 0..K) for K steps.

    ``reference`` is (B, K+1) altitude samples, or (B, K+1, C) samples of the altitude and
    C - 1 more channels (the reference's velocity and acceleration) that the control law
    receives as a (B, C) array per step. The command of step k is computed from the state and
    the reference sample at t_k and held over [t_k, t_k+1) (zero-order hold), exactly as the
    simulator node applies it.
    """
    ref = np.asarray(reference, dtype=float)
    if ref.ndim == 1:
        ref = ref[None, :]
    if ref.ndim not in (2, 3):
        raise ValueError(f'reference must be (B, K+1) or (B, K+1, C), got shape {ref.shape}')
    if not np.all(np.isfinite(ref)):
        raise ValueError('reference contains NaN or infinite samples')
    batch, samples = ref.shape[:2]
    steps = samples - 1
    if steps < 1:
        raise ValueError('reference needs at least two samples')
    # time-major buffers (each step writes contiguous rows); returned as (batch, time) views
    state = np.empty((samples, batch, plant.STATE_SIZE))
    thrust = np.empty((steps, batch, 2))
    acc = np.empty((steps, batch, 3))
    state[0] = plant.initial_state((batch,)) if x0 is None else x0
    ref_by_step = np.ascontiguousarray(np.swapaxes(ref, 0, 1))
    # one flight: the single-state path (state (6,), float reference samples), as the nodes
    # call the same functions; several times faster than 1-row arrays
    rows, ref_k = ((state[:, 0], ref_by_step[:, 0].tolist()) if batch == 1
                   else (state, ref_by_step))
    for k in range(steps):
        u1, u2 = control(rows[k], ref_k[k])
        rows[k + 1], acc[k] = plant.step(rows[k], u1, u2, dt, params)
        thrust[k, :, 0] = u1
        thrust[k, :, 1] = u2
    altitude_ref = ref if ref.ndim == 2 else ref[..., 0]
    return ClosedLoopResult(np.arange(samples) * dt, altitude_ref, state.transpose(1, 0, 2),
                            thrust.transpose(1, 0, 2), acc.transpose(1, 0, 2), dt)
