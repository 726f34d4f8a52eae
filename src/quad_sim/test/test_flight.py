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


CONTROLLER = '01.0f.aa.01'   # opaque publisher identities, as the node passes them
ROGUE = '01.0f.bb.02'


def test_first_used_command_makes_its_source_the_commander():
    fl = lockstep()
    assert fl.command(1_000_000, HOVER, HOVER, ROGUE) == flight.IGNORED   # not used: no say
    assert fl.commander is None
    assert fl.command(0, HOVER, HOVER, CONTROLLER) == flight.STEPPED
    assert fl.commander == CONTROLLER
    assert fl.command(flight.step_ns(1), HOVER, HOVER, CONTROLLER) == flight.STEPPED
    assert fl.k == 2 and fl.running and fl.foreign_commands == 0


def test_command_from_a_second_source_ends_the_flight_and_is_not_integrated():
    fl = lockstep()
    for k in range(2):
        assert fl.command(flight.step_ns(k), HOVER + 0.1, HOVER + 0.1, CONTROLLER) \
            == flight.STEPPED
    before = fl.state.copy()
    assert fl.command(flight.step_ns(2), 1e30, 1e30, ROGUE) == flight.CONFLICT
    assert fl.status == flight.COMMAND_CONFLICT and not fl.running
    assert fl.k == 2 and fl.commands_used == 2
    np.testing.assert_array_equal(fl.state, before)
    # the commander's own command for that step comes too late: the flight is over
    assert fl.command(flight.step_ns(2), HOVER, HOVER, CONTROLLER) == flight.IGNORED
    s = fl.summary(0.01)
    assert (s['status'], s['steps'], s['foreign_commands']) == ('command_conflict', 2, 1)
    assert (s['commander'], s['foreign_source']) == (CONTROLLER, ROGUE)


def test_foreign_command_with_any_stamp_or_value_is_a_conflict():
    for stamp, u in ((flight.step_ns(7), HOVER), (flight.step_ns(1), math.nan)):
        fl = lockstep()
        fl.command(0, HOVER, HOVER, CONTROLLER)
        assert fl.command(stamp, u, u, ROGUE) == flight.CONFLICT
        assert fl.rejected_commands == 0 and fl.ignored_commands == 0
        assert fl.foreign_commands == 1 and fl.k == 1


def test_unattributed_command_ends_the_flight_even_before_a_commander():
    fl = lockstep()
    source = flight.Unattributed(2)
    assert fl.command(0, -100.0, -100.0, source) == flight.CONFLICT
    assert fl.k == 0 and np.all(fl.state == 0.0) and fl.commander is None
    s = fl.summary(0.0)
    assert s['foreign_source'] == 'unattributed (one of 2 publishers on the thrust topic)'
    assert s['commander'] == '' and s['foreign_commands'] == 1


def test_malformed_message_counts_as_rejected_from_the_commander_and_conflicts_otherwise():
    fl = lockstep()
    fl.command(0, HOVER, HOVER, CONTROLLER)
    assert fl.malformed(CONTROLLER) == flight.REJECTED
    assert fl.rejected_commands == 1 and fl.running
    assert fl.malformed(ROGUE) == flight.CONFLICT
    assert fl.status == flight.COMMAND_CONFLICT and fl.foreign_commands == 1
    assert fl.malformed(ROGUE) == flight.IGNORED and fl.foreign_commands == 1


def test_realtime_held_command_makes_the_commander_and_a_foreign_one_is_never_held():
    fl = flight.Flight(3, flight.FlightConfig(mode=flight.REALTIME, duration=0.003))
    fl.start_tick(0.0)
    assert fl.command(0, HOVER + 0.2, HOVER + 0.2, CONTROLLER) == flight.HELD
    fl.tick(0.001)
    assert fl.command(flight.step_ns(1), 0.0, 0.0, ROGUE) == flight.CONFLICT
    assert fl.status == flight.COMMAND_CONFLICT and fl.k == 1
    expected, _ = plant.step(plant.initial_state(), HOVER + 0.2, HOVER + 0.2)
    np.testing.assert_array_equal(fl.state, expected)


def test_source_none_keeps_the_single_publisher_behaviour():
    fl = lockstep(duration=0.002)
    assert fl.command(0, HOVER, HOVER) == flight.STEPPED
    assert fl.command(flight.step_ns(1), HOVER, HOVER, CONTROLLER) == flight.STEPPED
    assert fl.status == 'ok' and fl.commander == CONTROLLER and fl.foreign_commands == 0


def test_parameter_changes_are_refused_naming_the_running_flight():
    fl = flight.Flight(4, flight.FlightConfig(duration=0.01))
    fl.command(0, HOVER, HOVER)
    reason = flight.parameter_change_refusal(fl, ['mass', 'dt'])
    assert reason == ('flight 4 is running (step 1 of 10): dt, mass can change only between '
                      'flights; stop the flight or wait for its flight_end')


def test_parameter_changes_are_allowed_between_flights():
    fl = lockstep()
    assert flight.parameter_change_refusal(None, ['dt']) is None
    fl.end('stopped')
    assert flight.parameter_change_refusal(fl, ['dt', 'flight_duration']) is None


class Graph:
    """Stand-in for the graph lookup of CommandSources: the GIDs, and how often it was asked."""

    def __init__(self, *gids):
        self.gids = list(gids)
        self.calls = 0

    def __call__(self):
        self.calls += 1
        return self.gids


def test_sole_publisher_is_named_by_its_gid_and_the_graph_asked_at_start_only():
    sources, graph = flight.CommandSources(), Graph(CONTROLLER)
    sources.restart(1, 1, graph)
    assert [sources.attribute(1, 1, graph) for _ in range(3)] == [CONTROLLER] * 3
    assert graph.calls == 1


def test_two_matched_publishers_make_a_message_unattributed():
    sources, graph = flight.CommandSources(), Graph(CONTROLLER)
    sources.restart(1, 1, graph)
    graph.gids.append(ROGUE)
    source = sources.attribute(2, 2, graph)
    assert source == flight.Unattributed(2, (CONTROLLER, ROGUE))
    assert str(source) == ('unattributed (one of 2 publishers on the thrust topic: '
                           '01.0f.aa.01, 01.0f.bb.02)')
    assert graph.calls == 2


def test_same_publisher_matched_again_is_still_the_one_source():
    # discovery can unmatch and match one writer again: the total moves, the GID does not
    sources, graph = flight.CommandSources(), Graph(CONTROLLER)
    sources.restart(0, 0, Graph())
    assert sources.attribute(1, 3, graph) == CONTROLLER
    assert sources.attribute(1, 4, graph) == CONTROLLER


def test_commander_replaced_between_two_messages_is_unattributed():
    sources = flight.CommandSources()
    sources.restart(1, 1, Graph(CONTROLLER))
    assert sources.attribute(1, 1, Graph(CONTROLLER)) == CONTROLLER
    # the old one may still have a message queued: either may have sent this one
    assert sources.attribute(1, 2, Graph(ROGUE)) == flight.Unattributed(2, (CONTROLLER, ROGUE))


def test_publisher_seen_once_in_the_flight_keeps_messages_unattributed():
    sources = flight.CommandSources()
    sources.restart(1, 1, Graph(CONTROLLER))
    both = flight.Unattributed(2, (CONTROLLER, ROGUE))
    assert sources.attribute(2, 2, Graph(CONTROLLER, ROGUE)) == both
    assert sources.attribute(1, 3, Graph(CONTROLLER)) == both


def test_message_queued_after_its_publisher_left_is_still_its():
    sources = flight.CommandSources()
    sources.restart(1, 1, Graph(CONTROLLER))
    assert sources.attribute(0, 1, Graph()) == CONTROLLER


def test_restart_at_flight_start_forgets_the_publishers_that_left_before():
    sources = flight.CommandSources()
    sources.restart(2, 2, Graph(CONTROLLER, ROGUE))
    sources.restart(1, 3, Graph(CONTROLLER))       # the rogue left between flights
    assert sources.attribute(1, 3, Graph(CONTROLLER)) == CONTROLLER


def test_publisher_not_yet_in_the_graph_is_named_by_its_match():
    sources = flight.CommandSources()
    sources.restart(0, 0, Graph())
    assert sources.attribute(1, 1, Graph()) == 'matched publisher 1'


def test_matched_publisher_beside_a_listed_one_makes_two():
    sources = flight.CommandSources()
    sources.restart(1, 1, Graph(CONTROLLER))
    assert sources.attribute(2, 2, Graph(CONTROLLER)) == flight.Unattributed(2, (CONTROLLER,))


def test_message_of_a_publisher_gone_before_the_flight_is_unattributed():
    sources = flight.CommandSources()
    sources.restart(0, 1, Graph())
    source = sources.attribute(0, 1, Graph())
    assert source == flight.Unattributed(0)
    assert str(source) == 'unattributed (its publisher left the thrust topic before the flight)'


def test_without_a_match_total_the_graph_is_asked_every_time():
    sources, graph = flight.CommandSources(), Graph(CONTROLLER)
    sources.restart(1, None, graph)
    assert [sources.attribute(1, None, graph) for _ in range(2)] == [CONTROLLER] * 2
    assert graph.calls == 3


def test_setting_no_parameter_is_never_refused():
    fl = lockstep()
    assert fl.running and flight.parameter_change_refusal(fl, []) is None
