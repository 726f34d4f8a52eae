"""Message mapping of the graph (REP-103 axes) and its round trips."""
from builtin_interfaces.msg import Time
import numpy as np
import pytest
from sensor_msgs.msg import JointState

from quad_sim import interface, plant


def body_z_axis(msg):
    """Third column of the rotation matrix of the Odometry orientation quaternion."""
    o = msg.pose.pose.orientation
    x, y, z, w = o.x, o.y, o.z, o.w
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def test_state_odometry_round_trip_with_pitch():
    state = np.array([0.3, 4.2, 0.25, -1.5, 2.5, 0.7])
    msg = interface.state_to_odometry(state, 1_234_567_891)
    assert msg.header.frame_id == interface.WORLD_FRAME
    assert msg.child_frame_id == interface.BODY_FRAME
    assert interface.ns_from_time(msg.header.stamp) == 1_234_567_891
    assert msg.pose.pose.position.x == 0.3 and msg.pose.pose.position.z == 4.2
    np.testing.assert_allclose(interface.odometry_to_state(msg), state, rtol=1e-14, atol=1e-15)
    # filling an existing message in place gives the same message
    again = interface.state_to_odometry(np.zeros(6), 5)
    assert interface.state_to_odometry(state, 1_234_567_891, again) == msg


def test_positive_paper_q_tilts_thrust_to_minus_x():
    q = 0.3
    msg = interface.state_to_odometry(np.array([0, 0, q, 0, 0, 0.0]), 0)
    z_axis = body_z_axis(msg)
    np.testing.assert_allclose(z_axis, [-np.sin(q), 0.0, np.cos(q)], atol=1e-15)
    # ... which is where Eq. (7) accelerates the vehicle: xddot = -sin(q) T / M < 0
    acc = plant.accelerations(np.array([0, 0, q, 0, 0, 0.0]), 3.0, 3.0)
    assert acc[0] < 0 and acc[0] == pytest.approx(z_axis[0] * 6.0 / plant.MASS, rel=1e-14)
    # body-frame twist: a purely vertical world velocity has a body x component when tilted
    tilted = interface.state_to_odometry(np.array([0, 0, q, 0, 1.0, 0.0]), 0)
    assert tilted.twist.twist.linear.x == pytest.approx(np.sin(q), rel=1e-14)
    assert tilted.twist.twist.angular.y == 0.0
    spinning = interface.state_to_odometry(np.array([0, 0, 0, 0, 0, 2.0]), 0)
    assert spinning.twist.twist.angular.y == -2.0


def test_thrust_joint_state_round_trip_and_malformed_messages():
    msg = interface.thrust_to_joint_state(2.5, 2.75, 42)
    assert list(msg.name) == ['rotor_left', 'rotor_right']
    assert interface.joint_state_to_thrust(msg) == (2.5, 2.75)
    assert interface.ns_from_time(msg.header.stamp) == 42
    with pytest.raises(ValueError, match='two efforts'):
        interface.joint_state_to_thrust(JointState(name=['rotor_left', 'rotor_right'],
                                                   effort=[1.0]))
    with pytest.raises(ValueError, match='rotor_left'):
        interface.joint_state_to_thrust(JointState(name=['a', 'b'], effort=[1.0, 2.0]))


def test_reference_path_round_trip_and_malformed_paths():
    t = np.arange(1001) * plant.DT
    z = 5.0 * t
    msg = interface.reference_to_path(t, z)
    t_ns, z_back = interface.path_to_reference(msg)
    np.testing.assert_array_equal(t_ns, [interface.step_ns(k) for k in range(1001)])
    np.testing.assert_array_equal(z_back, z)
    assert len(interface.path_digest(msg)) == 16
    assert interface.path_digest(msg) != interface.path_digest(interface.reference_to_path(t, z
                                                                                            + 1))
    with pytest.raises(ValueError, match='at least two poses'):
        interface.path_to_reference(interface.reference_to_path(t[:1], z[:1]))
    with pytest.raises(ValueError, match='strictly increasing'):
        interface.path_to_reference(interface.reference_to_path([0.0, 0.0], [1.0, 2.0]))
    with pytest.raises(ValueError, match='NaN'):
        interface.path_to_reference(interface.reference_to_path([0.0, 1.0], [1.0, np.nan]))


def test_ns_time_conversions():
    for ns in (0, 1, 999_999_999, 1_000_000_000, 12_345_678_901_234):
        stamp = interface.time_from_ns(ns)
        assert isinstance(stamp, Time) and 0 <= stamp.nanosec < 1_000_000_000
        assert interface.ns_from_time(stamp) == ns
    assert interface.step_ns(1000) == 1_000_000_000
    assert interface.step_ns(3) == 3_000_000
    assert interface.step_ns(1, 1e-4) == 100_000


def test_status_message_is_lossless_for_floats():
    msg = interface.status_message('x', {'a': 0.1 + 0.2, 'b': 3, 'c': 'ok'})
    kv = interface.key_values(msg)
    assert float(kv['a']) == 0.1 + 0.2 and kv['b'] == '3' and kv['c'] == 'ok'


def _plan_path(issued_ns=None):
    t = np.arange(11) * 1e-3
    return interface.reference_to_path(t, 5.0 * t, issued_ns)


def test_a_path_as_the_planner_publishes_it_meets_the_contract():
    interface.check_reference_contract(_plan_path())


def test_a_path_in_another_frame_is_refused():
    msg = _plan_path()
    msg.header.frame_id = 'base_link'
    with pytest.raises(ValueError, match="frame 'base_link' is not 'map'"):
        interface.check_reference_contract(msg)


def test_a_path_with_wall_clock_pose_stamps_is_refused():
    msg = _plan_path()
    for pose in msg.poses:
        pose.header.stamp.sec += 1_797_000_000
    with pytest.raises(ValueError, match='simulation clock from 0'):
        interface.check_reference_contract(msg)


def test_a_path_issued_in_the_future_is_refused():
    now = 1_797_000_000_000_000_000
    msg = _plan_path(issued_ns=now + 10 * 365 * 86400 * 10**9)
    with pytest.raises(ValueError, match='s in the future'):
        interface.check_reference_contract(msg, now_ns=now)
    interface.check_reference_contract(_plan_path(issued_ns=now + 10**9), now_ns=now)
