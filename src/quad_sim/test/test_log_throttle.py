"""Throttling of repeated log lines (quad_sim.log_throttle), without a node."""
import pytest

from quad_sim import log_throttle


def test_first_line_passes_and_repeats_within_the_period_are_held_back():
    throttle = log_throttle.LogThrottle(2.0)
    assert throttle.admit('malformed', 100.0) == 0
    assert [throttle.admit('malformed', t) for t in (100.001, 100.5, 101.999)] == [None] * 3
    assert throttle.suppressed('malformed') == 3


def test_next_line_after_the_period_reports_how_many_were_held_back():
    throttle = log_throttle.LogThrottle(2.0)
    throttle.admit('malformed', 10.0)
    for i in range(999):
        throttle.admit('malformed', 10.0 + i * 1e-3)
    assert throttle.admit('malformed', 12.0) == 999
    assert throttle.suppressed('malformed') == 0
    assert throttle.admit('malformed', 12.5) is None
    assert throttle.admit('malformed', 14.0) == 1


def test_kinds_are_throttled_independently():
    throttle = log_throttle.LogThrottle(2.0)
    assert throttle.admit('malformed', 0.0) == 0
    assert throttle.admit('non-finite', 0.1) == 0
    assert throttle.admit('malformed', 0.2) is None
    assert throttle.admit('non-finite', 0.3) is None
    assert (throttle.suppressed('malformed'), throttle.suppressed('non-finite')) == (1, 1)


def test_suppressed_count_is_appended_to_the_line():
    assert log_throttle.with_suppressed('bad command', 0) == 'bad command'
    assert log_throttle.with_suppressed('bad command', 41) == (
        'bad command [41 more of this kind suppressed since the last one logged]')


def test_negative_period_is_refused():
    with pytest.raises(ValueError, match='period must be >= 0 s'):
        log_throttle.LogThrottle(-1.0)
