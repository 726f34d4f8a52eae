"""One flight of the simulator: lockstep and realtime stepping rules, counters, no rclpy.

The simulator node converts messages and publishes; every decision about which command a step
uses, and every plant step (:func:`quad_sim.plant.step`, Eqs. 7-9 with zero-order hold), is
made here, so it is testable without a graph.

Lockstep: step k+1 is taken only with the command stamped t_k (``interface.step_ns(k)``);
commands with another stamp are ignored and counted, non-finite commands are rejected and
never integrated. Realtime: a wall-clock tick steps the plant with the last valid command
received (hover thrust before the first one) and counts steps that had no fresh command.
"""
from dataclasses import dataclass, field
import math

import numpy as np

from quad_sim import plant

LOCKSTEP = 'lockstep'
REALTIME = 'realtime'
MODES = (LOCKSTEP, REALTIME)

#: Outcomes of :meth:`Flight.command`.
STEPPED = 'stepped'      # lockstep: the command was used and the plant advanced one step
HELD = 'held'            # realtime: stored as the command to hold from the next tick on
IGNORED = 'ignored'      # lockstep: stamped for another step (or flight not running)
REJECTED = 'rejected'    # NaN or infinite thrust: never integrated


def step_ns(k: int, dt: float = plant.DT) -> int:
    """Simulation time of step k in integer nanoseconds (k*dt, rounded to the ns)."""
    return int(round(k * dt * 1e9))


def step_times_ns(count: int, dt: float = plant.DT) -> np.ndarray:
    """:func:`step_ns` of steps 0..count-1 at once (same float products, same rounding)."""
    return np.rint(np.arange(count) * dt * 1e9).astype(np.int64)


@dataclass
class FlightConfig:
    """What a flight needs to know: mode, step length, number of steps, plant parameters."""

    mode: str = LOCKSTEP
    dt: float = plant.DT
    duration: float = 1.0
    params: plant.PlantParams = field(default_factory=plant.PlantParams)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f'mode must be one of {MODES}, got {self.mode!r}')
        if not (math.isfinite(self.dt) and self.dt > 0.0):
            raise ValueError(f'dt must be finite and > 0, got {self.dt!r}')
        if not (math.isfinite(self.duration) and self.duration > 0.0):
            raise ValueError(f'flight duration must be finite and > 0, got {self.duration!r}')
        if self.steps < 1:
            raise ValueError(f'flight duration {self.duration} is shorter than one step {self.dt}')

    @property
    def steps(self) -> int:
        """Number of zero-order-hold steps of the flight, round(duration / dt)."""
        return int(round(self.duration / self.dt))


class Flight:
    """State and bookkeeping of one flight, from the spec's start state (rest, origin, level)."""

    def __init__(self, flight_id: int, config: FlightConfig) -> None:
        self.flight_id = flight_id
        self.config = config
        self.state = plant.initial_state()
        self.k = 0
        self.steps = config.steps
        self.commands_used = 0
        self.stale_commands = 0
        self.rejected_commands = 0
        self.ignored_commands = 0
        self.status = ''
        self._dt = config.dt
        self._params = config.params
        self._expected_ns = 0
        hover = 0.5 * config.params.hover_thrust
        self._held = (hover, hover)
        self._held_ns = -1
        self._tick_times = np.empty(self.steps + 1) if config.mode == REALTIME else None

    @property
    def running(self) -> bool:
        """True until the last step is taken or the flight is ended."""
        return not self.status

    @property
    def stamp_ns(self) -> int:
        """Simulation time of the current state, integer ns."""
        return self._expected_ns

    def end(self, status: str) -> None:
        """End the flight with ``status`` ('ok', 'timeout', 'stopped', 'error')."""
        if not self.status:
            self.status = status

    def _advance(self, u1: float, u2: float) -> None:
        self.state, _ = plant.step(self.state, u1, u2, self._dt, self._params)
        self.k += 1
        self._expected_ns = step_ns(self.k, self._dt)
        if self.k >= self.steps:
            self.status = 'ok'

    def command(self, stamp_ns: int, u1: float, u2: float) -> str:
        """Handle a thrust command stamped ``stamp_ns``; return what was done with it."""
        if not (math.isfinite(u1) and math.isfinite(u2)):
            self.rejected_commands += 1
            return REJECTED
        if self.status:
            return IGNORED
        if self.config.mode == REALTIME:
            self._held = (u1, u2)
            self._held_ns = stamp_ns
            return HELD
        if stamp_ns != self._expected_ns:
            self.ignored_commands += 1
            return IGNORED
        self.commands_used += 1
        self._advance(u1, u2)
        return STEPPED

    def tick(self, wall_time: float) -> None:
        """Realtime: one wall-clock step with the held command (fresh if stamped t_k)."""
        self._tick_times[self.k + 1] = wall_time
        if self._held_ns == self._expected_ns:
            self.commands_used += 1
        else:
            self.stale_commands += 1
        self._advance(*self._held)

    def start_tick(self, wall_time: float) -> None:
        """Realtime: the wall time at which the state t_0 went out (start of period 1)."""
        if self._tick_times is not None:
            self._tick_times[0] = wall_time

    def period_stats(self) -> dict[str, float]:
        """Realtime: wall-clock period error statistics over the flight's steps [ms]."""
        if self._tick_times is None or self.k < 2:
            return {}
        periods = np.diff(self._tick_times[:self.k + 1]) * 1e3
        err = np.abs(periods - self._dt * 1e3)
        return {'period_p50_ms': float(np.percentile(periods, 50)),
                'period_p99_ms': float(np.percentile(periods, 99)),
                'period_max_ms': float(periods.max()),
                'period_error_p50_ms': float(np.percentile(err, 50)),
                'period_error_p99_ms': float(np.percentile(err, 99)),
                'period_error_max_ms': float(err.max())}

    def summary(self, wall_duration: float) -> dict:
        """The values of the FLIGHT_END marker."""
        values = {'flight_id': self.flight_id, 'mode': self.config.mode, 'steps': self.k,
                  'commands_used': self.commands_used, 'stale_commands': self.stale_commands,
                  'rejected_commands': self.rejected_commands,
                  'ignored_commands': self.ignored_commands,
                  'status': self.status or 'running', 'duration': float(wall_duration),
                  'dt': float(self._dt), 'sim_time': self.k * self._dt}
        values.update(self.period_stats())
        return values
