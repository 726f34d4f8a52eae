"""Stepping rules of one simulator flight (lockstep and realtime), without a graph."""
import math

import numpy as np
import pytest

from quad_sim import flight, plant

HOVER = 0.5 * plant.MASS * plant.GRAVITY


def lockstep(duration=0.005):
    return flight.Flight(1, flight.FlightConfig(mode=flight.LOCKSTEP, duration=duration))


def test_lockstep_uses_only_the_command_stamped_for_the_current_step():
    fl = lockstep()
    assert fl.steps == 5 and fl.running and fl.stamp_ns == 0
    assert fl.command(1_000_000, HOVER, HOVER) == flight.IGNORED        # stamped t_1, at t_0
    assert fl.command(0, math.nan, HOVER) == flight.REJECTED
    assert fl.command(0, HOVER, math.inf) == flight.REJECTED
    assert fl.k == 0 and np.all(fl.state == 0.0)                        # nothing integrated
    for k in range(5):
        assert fl.command(flight.step_ns(k), HOVER + 0.1, HOVER + 0.1) == flight.STEPPED
    assert not fl.running and fl.status == 'ok' and fl.stamp_ns == 5_000_000
    assert fl.command(flight.step_ns(5), HOVER, HOVER) == flight.IGNORED  # after the end
    summary = fl.summary(0.01)
    assert (summary['steps'], summary['commands_used'], summary['rejected_commands'],
            summary['ignored_commands'], summary['stale_commands']) == (5, 5, 2, 1, 0)
    expected = plant.initial_state()
    for _ in range(5):
        expected, _ = plant.step(expected, HOVER + 0.1, HOVER + 0.1)
    np.testing.assert_array_equal(fl.state, expected)


def test_realtime_holds_the_last_command_and_counts_stale_steps():
    fl = flight.Flight(2, flight.FlightConfig(mode=flight.REALTIME, duration=0.004))
    fl.start_tick(10.0)
    fl.tick(10.001)                                   # no command yet: hover, stale
    assert fl.command(flight.step_ns(1), HOVER + 0.2, HOVER + 0.2) == flight.HELD
    fl.tick(10.002)                                   # fresh
    fl.tick(10.0035)                                  # held, stale
    assert fl.command(flight.step_ns(3), HOVER, math.nan) == flight.REJECTED
    fl.tick(10.004)                                   # still the held one, stale
    assert fl.status == 'ok'
    s = fl.summary(0.004)
    assert (s['commands_used'], s['stale_commands'], s['rejected_commands']) == (1, 3, 1)
    # periods 1.0, 1.0, 1.5, 0.5 ms: errors 0, 0, 0.5, 0.5 ms
    assert s['period_max_ms'] == pytest.approx(1.5, rel=1e-6)
    assert s['period_p50_ms'] == pytest.approx(1.0, rel=1e-6)
    assert s['period_error_p50_ms'] == pytest.approx(0.25, rel=1e-5)
    assert s['period_error_max_ms'] == pytest.approx(0.5, rel=1e-5)
    expected = plant.initial_state()
    for u in (HOVER, HOVER + 0.2, HOVER + 0.2, HOVER + 0.2):
        expected, _ = plant.step(expected, u, u)
    np.testing.assert_array_equal(fl.state, expected)


def test_end_keeps_the_first_status():
    fl = lockstep()
    fl.end('timeout')
    fl.end('stopped')
    assert fl.status == 'timeout' and not fl.running
    assert fl.command(0, HOVER, HOVER) == flight.IGNORED


@pytest.mark.parametrize('kwargs, reason', [
    ({'mode': 'fast'}, 'mode'),
    ({'dt': 0.0}, 'dt'),
    ({'dt': math.nan}, 'dt'),
    ({'duration': -1.0}, 'duration'),
    ({'duration': 1e-5}, 'shorter than one step'),
])
def test_bad_flight_configuration_is_refused(kwargs, reason):
    with pytest.raises(ValueError, match=reason):
        flight.FlightConfig(**kwargs)


@pytest.mark.parametrize('dt', [1e-3, 1e-4, 2.5e-3, 1.0 / 3000.0, 0.1])
def test_step_times_ns_equal_step_ns_for_every_step(dt):
    count = 20001
    np.testing.assert_array_equal(flight.step_times_ns(count, dt),
                                  [flight.step_ns(k, dt) for k in range(count)])
