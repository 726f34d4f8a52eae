"""One flight of the simulator: lockstep and realtime stepping rules, counters, no rclpy.

The simulator node converts messages and publishes; every decision about which command a step
uses, and every plant step (:func:`quad_sim.plant.step`, Eqs. 7-9 with zero-order hold), is
made here, so it is testable without a graph.

Lockstep: step k+1 is taken only with the command stamped t_k (``interface.step_ns(k)``);
commands with another stamp are ignored and counted, non-finite commands are rejected and
never integrated. Realtime: a wall-clock tick steps the plant with the last valid command
received (hover thrust before the first one) and counts steps that had no fresh command.

Command authority (both modes): a flight is commanded by one publisher only, the first whose
command it uses (its *commander*). The node passes each command's ``source``, an opaque
identity of the publisher that sent it, or :class:`Unattributed` when it cannot tell which
publisher that was (:class:`CommandSources` decides that from the subscription's matched
counts). A command from any other source while the flight runs ends the flight with status
``command_conflict``; nothing from it is integrated.
"""
from collections.abc import Callable, Hashable, Sequence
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
REJECTED = 'rejected'    # NaN or infinite thrust, or a malformed message: never integrated
CONFLICT = 'conflict'    # from a publisher other than the flight's commander: flight ended

#: Status of a flight ended by a command from a second publisher.
COMMAND_CONFLICT = 'command_conflict'


def step_ns(k: int, dt: float = plant.DT) -> int:
    """Simulation time of step k in integer nanoseconds (k*dt, rounded to the ns)."""
    return int(round(k * dt * 1e9))


def step_times_ns(count: int, dt: float = plant.DT) -> np.ndarray:
    """:func:`step_ns` of steps 0..count-1 at once (same float products, same rounding)."""
    return np.rint(np.arange(count) * dt * 1e9).astype(np.int64)


@dataclass(frozen=True)
class Unattributed:
    """Source of a command whose publisher cannot be told: any of ``publishers`` may have.

    Never a flight's commander: while a flight runs, such a command ends it as a conflict
    (with two publishers on the thrust topic either one may have sent it).
    """

    publishers: int
    listed: tuple[str, ...] = ()   # the GIDs among them, as the graph listed them

    def __str__(self) -> str:
        if not self.publishers:
            return 'unattributed (its publisher left the thrust topic before the flight)'
        text = f'unattributed (one of {self.publishers} publishers on the thrust topic'
        return text + (f': {", ".join(self.listed)})' if self.listed else ')')


class CommandSources:
    """Which publisher sent a thrust message, from what the subscription matched; no rclpy.

    Used where the middleware hands over no publisher id with a message (rclpy 7.1.6). At
    each message the node reports how many publishers are matched now (``count``) and how
    many matches the subscription ever had (``total``, cumulative; the same publisher
    matched again counts again). When ``total`` moved since the last look, the graph is
    asked for the publishers' GIDs (``lookup``, ~80 us, so only then): every publisher seen
    at a look in this flight, and any matched one the graph does not list yet, may have sent
    the message. Exactly one: the message is its, named by its GID. More: the message is
    :class:`Unattributed`. A publisher that comes, sends and leaves between two looks is not
    seen (that needs a publisher id per message).
    """

    def __init__(self) -> None:
        self._total: int | None = None
        self._senders: frozenset[Hashable] = frozenset()
        self._unlisted = 0

    def _look(self, count: int, total: int | None,
              lookup: Callable[[], Sequence[Hashable]], keep: bool) -> None:
        listed = frozenset(lookup())
        self._senders = self._senders | listed if keep else listed
        self._unlisted = max(0, count - len(listed))   # matched, not in the graph yet
        self._total = total

    def restart(self, count: int, total: int | None,
                lookup: Callable[[], Sequence[Hashable]]) -> None:
        """A flight starts: look afresh (publishers that left before it are forgotten)."""
        self._look(count, total, lookup, keep=False)

    def attribute(self, count: int, total: int | None,
                  lookup: Callable[[], Sequence[Hashable]]) -> Hashable:
        """Source of the message being handled; ``lookup()`` lists the publishers' GIDs.

        ``total`` None (the middleware cannot count matches) looks at the graph every time.
        """
        if total is None or total != self._total:
            self._look(count, total, lookup, keep=True)
        candidates = len(self._senders) + self._unlisted
        if candidates != 1:
            return Unattributed(candidates, tuple(sorted(map(str, self._senders))))
        if self._senders:
            return next(iter(self._senders))
        # the graph has not listed the one matched publisher yet: name it by its match
        return f'matched publisher {self._total}'


def parameter_change_refusal(flight: 'Flight | None', names: list[str]) -> str | None:
    """Reason to refuse setting parameters ``names`` now, or None when they may be set.

    Every flight keeps the configuration it started with (mode, dt, duration, the plant
    parameters of Eqs. 7-9, the command timeout): every change applies only between flights,
    so one flight is one plant and one set of rules.
    """
    if flight is None or not flight.running or not names:
        return None
    return (f'flight {flight.flight_id} is running (step {flight.k} of {flight.steps}): '
            f'{", ".join(sorted(names))} can change only between flights; stop the flight '
            'or wait for its flight_end')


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
        self.foreign_commands = 0
        self.commander: Hashable | None = None
        self.foreign_source: Hashable | None = None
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
        """End the flight with ``status`` ('ok', 'timeout', 'stopped', 'command_conflict')."""
        if not self.status:
            self.status = status

    def _advance(self, u1: float, u2: float) -> None:
        self.state, _ = plant.step(self.state, u1, u2, self._dt, self._params)
        self.k += 1
        self._expected_ns = step_ns(self.k, self._dt)
        if self.k >= self.steps:
            self.status = 'ok'

    def is_foreign(self, source: Hashable | None) -> bool:
        """True if a command from ``source`` is not the flight's commander's.

        ``None`` is a caller that tells no sources apart (one publisher by construction);
        an :class:`Unattributed` source is always foreign; before the commander is known
        every attributed source may still become it.
        """
        if source is None:
            return False
        if isinstance(source, Unattributed):
            return True
        return self.commander is not None and source != self.commander

    def _conflict(self, source: Hashable) -> str:
        self.foreign_commands += 1
        self.foreign_source = source
        self.end(COMMAND_CONFLICT)
        return CONFLICT

    def _use(self, source: Hashable | None) -> None:
        if self.commander is None:
            self.commander = source

    def command(self, stamp_ns: int, u1: float, u2: float,
                source: Hashable | None = None) -> str:
        """Handle a thrust command stamped ``stamp_ns`` from ``source``; return the outcome.

        While the flight runs a command from a source other than its commander ends it
        (:data:`CONFLICT`) whatever it carries; the commander is the source of the first
        command used (stepped in lockstep, held in realtime).
        """
        if self.running and self.is_foreign(source):
            return self._conflict(source)
        if not (math.isfinite(u1) and math.isfinite(u2)):
            self.rejected_commands += 1
            return REJECTED
        if self.status:
            return IGNORED
        if self.config.mode == REALTIME:
            self._use(source)
            self._held = (u1, u2)
            self._held_ns = stamp_ns
            return HELD
        if stamp_ns != self._expected_ns:
            self.ignored_commands += 1
            return IGNORED
        self._use(source)
        self.commands_used += 1
        self._advance(u1, u2)
        return STEPPED

    def malformed(self, source: Hashable | None = None) -> str:
        """Handle a thrust message that carries no usable command (names, effort count).

        Counted as rejected while the flight runs; from a foreign source it ends the flight
        like any other command of that source (:meth:`command`).
        """
        if not self.running:
            return IGNORED
        if self.is_foreign(source):
            return self._conflict(source)
        self.rejected_commands += 1
        return REJECTED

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
                  'foreign_commands': self.foreign_commands,
                  'commander': '' if self.commander is None else str(self.commander),
                  'foreign_source': ('' if self.foreign_source is None
                                     else str(self.foreign_source)),
                  'status': self.status or 'running', 'duration': float(wall_duration),
                  'dt': float(self._dt), 'sim_time': self.k * self._dt}
        values.update(self.period_stats())
        return values
