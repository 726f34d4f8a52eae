"""System test: the installed `sim` and `controller` fly lockstep flights over DDS.

The two executables run in their own processes on a reserved domain; this test process runs a
real rclpy node (analysis.graph.flight_client.FlightClient) that publishes the reference,
starts the flights and records state and thrust. The recorded flight must equal the offline
closed loop (quad_sim.closed_loop.simulate with altitude_lqr.control_laws.rotor_thrusts) to
1e-9.
"""

from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from altitude_lqr import control_laws, gains
from quad_sim import closed_loop, interface, plant

T = np.arange(1001) * plant.DT
RAMP = 5.0 * T                                            # constant-velocity 5 m ramp
MIN_JERK = 5.0 * (10 * T**3 - 15 * T**4 + 6 * T**5)       # smooth rest-to-rest 5 m



def offline(reference: np.ndarray, poles=(-20.0, -200.0)) -> closed_loop.ClosedLoopResult:
    law = gains.gains_from_poles(*poles)
    return closed_loop.simulate(reference[None],
                                lambda s, r: control_laws.rotor_thrusts(s, r, law))


def check_flight(rec, reference: np.ndarray, poles=(-20.0, -200.0)) -> None:
    end = rec.end
    assert end['status'] == 'ok', end
    assert end['mode'] == 'lockstep'
    assert int(end['steps']) == 1000
    assert int(end['commands_used']) == 1000
    assert int(end['stale_commands']) == 0
    assert int(end['rejected_commands']) == 0
    # ignored: at most a late reply to the previous flight's final state (the controller
    # answers every state), plus replies to a resent state t_0 (start-up discovery race)
    assert int(end['ignored_commands']) <= 1 + int(end['resent_initial_states'])
    assert rec.start['flight_id'] == end['flight_id']
    # 1001 states t = 0 .. 1 s, each stamp once; a command for each of the first 1000
    assert rec.state.shape == (1001, 6)
    np.testing.assert_array_equal(rec.state_ns, [interface.step_ns(k) for k in range(1001)])
    assert rec.thrust.shape[0] >= 1000
    np.testing.assert_array_equal(rec.thrust_ns[:1000], rec.state_ns[:1000])
    ref = offline(reference, poles)
    np.testing.assert_allclose(rec.state, ref.state[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(rec.thrust[:1000], ref.thrust[0], rtol=0, atol=1e-9)
    # nominal flight: x and q stay exactly zero, the altitude reaches the ramp's neighbourhood
    assert np.all(rec.state[:, plant.X] == 0.0) and np.all(rec.state[:, plant.Q] == 0.0)
    assert abs(rec.state[-1, plant.Y] - reference[-1]) < 0.5


def _sim_and_controller(graph, client, sim_args: list[str] = ()) -> None:
    graph.start('sim', 'quad_sim', 'sim', ros_args=list(sim_args))
    graph.start('controller', 'altitude_lqr', 'controller')
    client.wait_for_graph()
    graph.check_alive()


def test_before_any_reference_the_controller_holds_hover(graph, client):
    _sim_and_controller(graph, client)
    assert client.wait_controller('none')['reference_poses'] == '0'
    hold = client.fly(timeout=60.0)
    assert hold.end['status'] == 'ok' and int(hold.end['commands_used']) == 1000
    assert np.all(hold.state == 0.0)
    np.testing.assert_array_equal(hold.thrust[:1000], 0.5 * plant.MASS * plant.GRAVITY)


def test_lockstep_flights_equal_offline(graph, client):
    _sim_and_controller(graph, client)
    for reference in (RAMP, MIN_JERK):
        digest = client.publish_reference(T, reference)
        status = client.wait_controller(digest, values={'param.p1': -20.0,
                                                        'param.p2': -200.0})
        assert int(status['reference_poses']) == 1001
        check_flight(client.fly(timeout=60.0), reference)


def test_pole_changes_are_validated_then_flown(graph, client):
    _sim_and_controller(graph, client)
    digest = client.publish_reference(T, MIN_JERK)
    client.wait_controller(digest)
    # a pole pair whose loop is unstable at 1 kHz is refused with its poles named
    set_params = client.create_client(SetParameters, '/controller/set_parameters')
    client.spin_until(set_params.service_is_ready, 10.0, 'controller set_parameters')
    bad = SetParameters.Request(parameters=[
        Parameter('lqr_poles.p1', value=-5000.0).to_parameter_msg()])
    result = client.call(set_params, bad).results[0]
    assert not result.successful
    assert 'unstable when sampled at 1000 Hz (poles [-5000, -200]' in result.reason
    out_of_range = SetParameters.Request(parameters=[Parameter('mass', value=5000.0)
                                                     .to_parameter_msg()])
    result = client.call(set_params, out_of_range).results[0]
    assert not result.successful and 'mass out of range' in result.reason
    good = SetParameters.Request(parameters=[
        Parameter('lqr_poles.p1', value=-30.0).to_parameter_msg(),
        Parameter('lqr_poles.p2', value=-300.0).to_parameter_msg()])
    assert client.call(set_params, good).results[0].successful
    status = client.wait_controller(digest, values={'param.p1': -30.0, 'param.p2': -300.0})
    law = gains.gains_from_poles(-30.0, -300.0)
    assert float(status['gain.k1']) == law.k1 and float(status['gain.k2']) == law.k2
    assert float(status['lambda']) == -30.0
    check_flight(client.fly(timeout=60.0), MIN_JERK, poles=(-30.0, -300.0))


def test_realtime_flight_steps_on_the_wall_clock(graph, client):
    _sim_and_controller(graph, client, ['-p', 'mode:=realtime', '-p', 'flight_duration:=0.3'])
    digest = client.publish_reference(T, MIN_JERK)
    client.wait_controller(digest)
    rt = client.fly(timeout=30.0)
    assert rt.end['status'] == 'ok' and rt.end['mode'] == 'realtime', rt.end
    assert int(rt.end['steps']) == 300 and int(rt.end['rejected_commands']) == 0
    assert int(rt.end['commands_used']) + int(rt.end['stale_commands']) == 300
    assert int(rt.end['commands_used']) > 0
    assert 'period_p50_ms' in rt.end and 'period_error_p99_ms' in rt.end   # timing reported
    np.testing.assert_array_equal(rt.state_ns, [interface.step_ns(k) for k in range(301)])
    assert rt.state[-1, plant.Y] > 0.05  # it climbs along MIN_JERK (1.9 m at t = 0.3 s)


@pytest.mark.parametrize('bad_index, bad_value, logged', [
    (plant.YDOT, float('nan'), 'NaN or infinite values at stamp 7.000000000 rejected'),
    (plant.Y, 1e306, 'gave a non-finite thrust at stamp 7000000000 ns'),
])
def test_controller_sends_no_command_for_a_bad_state(graph, client, bad_index, bad_value,
                                                     logged):
    # a NaN state, or one whose command overflows (altitude 1e306 m), gets no command: the
    # controller never publishes a non-finite thrust
    graph.start('controller', 'altitude_lqr', 'controller')
    state_pub = client.create_publisher(Odometry, interface.STATE_TOPIC, interface.STREAM_QOS)
    client.spin_until(lambda: state_pub.get_subscription_count() >= 2, 10.0,
                      'the controller to subscribe the test state publisher')
    client.spin_until(lambda: client.count_publishers(interface.THRUST_TOPIC) >= 1, 10.0,
                      'the controller thrust publisher')
    bad_state = plant.initial_state()
    bad_state[bad_index] = bad_value
    state_pub.publish(interface.state_to_odometry(bad_state, 7_000_000_000))
    state_pub.publish(interface.state_to_odometry(plant.initial_state(), 8_000_000_000))
    client.spin_until(lambda: any(interface.ns_from_time(m.header.stamp) == 8_000_000_000
                                  for m in client._thrusts), 10.0, 'the command for t = 8 s')
    stamps = [interface.ns_from_time(m.header.stamp) for m in client._thrusts]
    assert 7_000_000_000 not in stamps and stamps.count(8_000_000_000) == 1
    assert all(np.isfinite(m.effort).all() for m in client._thrusts)
    assert logged in graph.log('controller')
    graph.check_alive()


def test_nan_command_rejected_and_flight_times_out_without_controller(graph, client):
    graph.start('sim', 'quad_sim', 'sim', ros_args=['-p', 'command_timeout:=0.5'])
    client.wait_for_graph(controller=False)
    thrust_pub = client.create_publisher(JointState, interface.THRUST_TOPIC, interface.STREAM_QOS)
    client.spin_until(lambda: thrust_pub.get_subscription_count() >= 2, 10.0,
                      'the sim to subscribe the thrust topic')
    hover = 0.5 * plant.PlantParams().hover_thrust

    client._states.clear()
    flight_id = client.start_flight()
    client.spin_until(lambda: len(client._states) >= 1, 5.0, 'the state at t = 0')
    thrust_pub.publish(interface.thrust_to_joint_state(float('nan'), hover, 0))  # rejected
    thrust_pub.publish(interface.thrust_to_joint_state(hover, hover, 123))        # wrong stamp
    thrust_pub.publish(interface.thrust_to_joint_state(hover + 0.1, hover + 0.1, 0))  # used
    client.spin_until(lambda: len(client._states) >= 2, 5.0, 'the state at t = 1 ms')
    thrust_pub.publish(interface.thrust_to_joint_state(hover, float('inf'), interface.step_ns(1)))
    client.spin_until(lambda: client._event(interface.FLIGHT_END, flight_id) is not None,
                      10.0, 'the timeout flight_end')
    end = client._event(interface.FLIGHT_END, flight_id)
    # one step (t_0 -> t_1) with the used command: the rejected ones were never integrated
    assert end['status'] == 'timeout', end
    assert int(end['steps']) == 1
    assert int(end['commands_used']) == 1
    assert int(end['rejected_commands']) == 2
    assert int(end['ignored_commands']) == 1
    t1 = [m for m in client._states if interface.ns_from_time(m.header.stamp) == 1_000_000]
    y1 = interface.odometry_to_state(t1[0])[plant.Y]
    expected, _ = plant.step(plant.initial_state(), hover + 0.1, hover + 0.1)
    assert y1 == pytest.approx(expected[plant.Y], abs=1e-15) and y1 > 0.0
    log = graph.log('sim')
    assert 'non-finite values rejected' in log and 'command_timeout' in log
    thrust_pub.destroy()


def test_stop_flight_aborts_a_running_flight(graph, client):
    graph.start('sim', 'quad_sim', 'sim', ros_args=['-p', 'command_timeout:=30.0'])
    client.wait_for_graph(controller=False)
    flight_id = client.start_flight()
    with pytest.raises(RuntimeError, match='is running'):
        client.start_flight()
    stop = client.stop_flight()
    assert stop.success and f'flight_id={flight_id}' in stop.message
    client.spin_until(lambda: client._event(interface.FLIGHT_END, flight_id) is not None,
                      10.0, 'the stopped flight_end')
    assert client._event(interface.FLIGHT_END, flight_id)['status'] == 'stopped'
    assert not client.stop_flight().success


def test_sim_parameters_are_validated_with_the_reason(graph, client):
    graph.start('sim', 'quad_sim', 'sim')
    client.wait_for_graph(controller=False)
    set_params = client.create_client(SetParameters, '/sim/set_parameters')
    client.spin_until(set_params.service_is_ready, 10.0, 'sim set_parameters')
    for name, value, reason in (('mode', 'fast', 'mode must be one of'),
                                ('dt', -1.0, 'dt out of range'),
                                ('flight_duration', 1e-5, 'flight_duration out of range')):
        request = SetParameters.Request(parameters=[Parameter(name, value=value)
                                                    .to_parameter_msg()])
        result = client.call(set_params, request).results[0]
        assert not result.successful and reason in result.reason, (name, result.reason)
    graph.check_alive()


def test_older_reference_delivered_late_is_ignored(graph, client):
    """A latched Path that arrives after a newer one (DDS redelivery) does not replace it."""
    graph.start('controller', 'altitude_lqr', 'controller')
    client.spin_until(lambda: client.count_subscribers(interface.REFERENCE_TOPIC) >= 1, 20.0,
                      'the controller to subscribe the reference')
    digest_a = client.publish_reference(T, RAMP, issued_ns=1_000)
    client.wait_controller(digest_a)
    digest_b = client.publish_reference(T, MIN_JERK, issued_ns=2_000)
    client.wait_controller(digest_b)
    client.publish_reference(T, RAMP, issued_ns=1_000)        # the old plan, again
    client.spin_until(lambda: 'arrived late: ignored' in graph.log('controller'), 20.0,
                      'the controller to refuse the late plan')
    assert client.controller_status['reference_digest'] == digest_b
    # the same reference issued anew is a new plan and is tracked
    assert client.publish_reference(T, RAMP, issued_ns=3_000) == digest_a
    client.wait_controller(digest_a)
