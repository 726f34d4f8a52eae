"""The study's live flight backend: every flight through the graph, driven by the study driver.

:func:`analysis.study.sequence.run_study` on :class:`GraphBackend` flies each request as one real
flight (:class:`analysis.study.study_driver.StudyDriver`: the planner designs it, the controller
flies it at 1 kHz with the sim, the recorder writes it); each search candidate is a flight.
"""
import time
from typing import Callable

from altitude_lqr.altitude_law import AltitudeLaw

from analysis.study.sequence import WEIGHTED_SUM, FlightRequest, Flown
from analysis.study.study_driver import LiveFlight, StudyDriver


class Progress:
    """Runs done/left and elapsed time, one line per flight."""

    def __init__(self, total: int) -> None:
        self.total = total
        self.done = 0
        self.start = time.monotonic()

    def step(self, text: str, more: int = 0) -> None:
        """Count one run (``more`` adds to the expected total) and print a line."""
        self.done += 1
        self.total = max(self.total + more, self.done)
        print(f'[{self.done}/{self.total}, {self.total - self.done} left, '
              f'{time.monotonic() - self.start:.1f} s] {text}', flush=True)


class GraphBackend:
    """Flies the study's requests through the live graph, one flight each."""

    def __init__(self, driver: StudyDriver, progress: Progress) -> None:
        self.driver = driver
        self.progress = progress
        self.live: list[LiveFlight] = []
        self._laws: list[AltitudeLaw] = []
        self._searched: dict[int, list[Flown]] = {}

    def _fly_one(self, law: AltitudeLaw, request: FlightRequest, what: str,
                 more: int = 0) -> Flown:
        self.driver.configure(law, mu=request.mu or 0.0, design=request.kind)
        f = self.driver.fly()
        self.live.append(f)
        m = f.metrics
        self.progress.step(f'{law.spec} {what}: actual cost {m.actual_J:.12g}, error '
                           f'{m.actual_E:.6g}', more=more)
        return Flown(f.record, m.actual_J)

    def fly(self, batches, basis: bool = False) -> list[list[Flown]]:
        """Fly every request, controller by controller (the sweep also names the laws)."""
        if basis:
            self._laws = [law for law, _ in batches]
        out = []
        for law, requests in batches:
            out.append([self._fly_one(law, r, f'mu {r.mu:.9g}' if r.kind == WEIGHTED_SUM
                                      else r.kind) for r in requests])
        return out

    def cost_of_mu(self, index: int) -> Callable[[float], float]:
        """Each candidate mu a flight (kept as a record of the study)."""
        law = self._laws[index]

        def cost(mu: float) -> float:
            f = self._fly_one(law, FlightRequest(WEIGHTED_SUM, mu), f'search mu {mu:.9g}',
                              more=1)
            self._searched.setdefault(index, []).append(f)
            return f.cost
        return cost

    def searched(self, index: int) -> list[Flown]:
        """The search flights of controller ``index``."""
        return list(self._searched.get(index, []))
