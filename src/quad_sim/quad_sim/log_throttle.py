"""Throttle for repeated log lines: at most one line per kind and period, no rclpy.

A rogue or broken publisher can send a malformed command every millisecond; logging each
one would flood the log (and slow the node down). A node asks :meth:`LogThrottle.admit`
before logging a line of a kind; the line that is let through says how many of its kind
were held back since the previous one.
"""


class LogThrottle:
    """At most one line per ``period`` seconds for each kind, counting the suppressed ones."""

    def __init__(self, period: float = 2.0) -> None:
        if not period >= 0.0:
            raise ValueError(f'throttle period must be >= 0 s, got {period!r}')
        self.period = period
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def admit(self, kind: str, now: float) -> int | None:
        """Return None to hold the line back, else how many of ``kind`` were held back.

        ``now`` is a monotonic time in seconds; the first line of a kind always passes, the
        next one only ``period`` seconds after the last one that passed.
        """
        last = self._last.get(kind)
        if last is not None and now - last < self.period:
            self._suppressed[kind] = self._suppressed.get(kind, 0) + 1
            return None
        self._last[kind] = now
        return self._suppressed.pop(kind, 0)

    def suppressed(self, kind: str) -> int:
        """Lines of ``kind`` held back since the last one that passed."""
        return self._suppressed.get(kind, 0)


def with_suppressed(text: str, suppressed: int) -> str:
    """``text`` followed by the count of lines of its kind held back (none: unchanged)."""
    if not suppressed:
        return text
    return f'{text} [{suppressed} more of this kind suppressed since the last one logged]'
