"""Bag writer and reader: round trip, rosbags as independent reader, and bad input."""
import pathlib

from altitude_lqr.control_laws import rotor_thrusts
from altitude_lqr.gains import gains_from_poles
from analysis.bags import message_types
from analysis.bags.bag_reader import iter_messages, read_bag
from analysis.bags.bag_writer import BagWriter
import numpy as np
import pytest
from quad_sim.closed_loop import simulate
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability
from rosgraph_msgs.msg import Clock
import yaml

from quad_sim import interface

STEPS = 1000
DT = 1e-3
T0 = 1_700_000_000_000_000_000   # receive times: some wall-clock epoch [ns]
LATCHED = {interface.REFERENCE_TOPIC, interface.DESIGN_METRICS_TOPIC,
           interface.CONTROLLER_STATUS_TOPIC, interface.REFERENCE_KNOTS_TOPIC}


def flight_data(scale: float, poles=(-20.0, -200.0)):
    """A reference (quintic-like ramp to 5*scale m) flown by the offline closed loop."""
    t = np.arange(STEPS + 1) * DT
    s = t / t[-1]
    ref = 5.0 * scale * (10 * s**3 - 15 * s**4 + 6 * s**5)
    result = simulate(ref[None, :], lambda x, r: rotor_thrusts(x, r, gains_from_poles(*poles)))
    return t, ref, result.state[0], result.thrust[0]


def flight_messages(flight_id: int, scale: float, t_start: int, poles=(-20.0, -200.0)):
    """(topic, message, log_time) of one flight as the graph would deliver them."""
    t, ref, state, thrust = flight_data(scale, poles)
    out = [
        (interface.DESIGN_METRICS_TOPIC, interface.status_message('design_metrics', {
            'plan_id': flight_id, 'mu': 0.5 * flight_id, 'J_design': 12.5 * scale,
            'E_design': 0.25, 'estimator': 'eq29', 'p1': poles[0], 'p2': poles[1]}), t_start),
        (interface.CONTROLLER_STATUS_TOPIC, interface.status_message('controller_status', {
            'p1': poles[0], 'p2': poles[1], 'k1': 1.0, 'k2': 2.0}), t_start + 1000),
        (interface.REFERENCE_TOPIC, interface.reference_to_path(t, ref), t_start + 2000),
        (interface.FLIGHT_EVENTS_TOPIC, interface.status_message(interface.FLIGHT_START, {
            'flight_id': flight_id, 'mode': 'lockstep', 'steps': STEPS}), t_start + 3000),
    ]
    now = t_start + 10_000
    for k in range(STEPS + 1):
        stamp = interface.step_ns(k)
        out.append((interface.STATE_TOPIC, interface.state_to_odometry(state[k], stamp), now))
        out.append((interface.CLOCK_TOPIC, Clock(clock=interface.time_from_ns(stamp)), now + 1))
        if k < STEPS:
            out.append((interface.THRUST_TOPIC, interface.thrust_to_joint_state(
                thrust[k, 0], thrust[k, 1], stamp), now + 2))
        now += 300_000
    out.append((interface.FLIGHT_EVENTS_TOPIC, interface.status_message(interface.FLIGHT_END, {
        'flight_id': flight_id, 'steps': STEPS, 'commands_used': STEPS, 'stale_commands': 0,
        'rejected_commands': 0, 'status': 'ok', 'duration': 1.0}), now))
    # the controller also answers the final state; that command is never applied
    out.append((interface.THRUST_TOPIC, interface.thrust_to_joint_state(
        thrust[-1, 0], thrust[-1, 1], interface.step_ns(STEPS)), now + 5))
    return out


def study_writer(path, skip_topics=(), chunk_size=1 << 20):
    """A BagWriter with the study's topics (but ``skip_topics``) added."""
    writer = BagWriter(path, chunk_size=chunk_size)
    for topic, (msg_class, qos) in message_types.STUDY_TOPICS.items():
        if topic not in skip_topics:
            writer.add_topic(topic, message_types.type_name(msg_class), [qos])
    return writer


def write_bag(path, flights=(1, 2), skip_topics=(), drop=lambda topic, msg: False,
              chunk_size=1 << 20):
    """Write a bag with the given flight ids; return the messages written per flight."""
    writer = study_writer(path, skip_topics, chunk_size)
    written = {}
    for i, flight_id in enumerate(flights):
        messages = flight_messages(flight_id, 1.0 + 0.1 * flight_id, T0 + i * 2_000_000_000)
        written[flight_id] = messages
        for topic, msg, log_time in messages:
            if topic not in skip_topics and not drop(topic, msg):
                writer.write(topic, serialize_message(msg), log_time)
    writer.close()
    return written


def test_round_trip_read_bag(tmp_path):
    bag = tmp_path / 'bag_a'
    write_bag(bag)
    assert (bag / 'bag_a_0.mcap').is_file() and (bag / 'metadata.yaml').is_file()
    contents = read_bag(bag)
    assert contents.problems == [] and not contents.truncated
    assert [f.flight_id for f in contents.flights] == [1, 2]
    assert contents.topic_counts[interface.STATE_TOPIC] == 2 * 1001
    assert contents.topic_counts[interface.THRUST_TOPIC] == 2 * 1001
    assert contents.topic_counts[interface.CLOCK_TOPIC] == 2 * 1001
    for flight in contents.flights:
        t, ref, state, thrust = flight_data(1.0 + 0.1 * flight.flight_id)
        assert flight.state.shape == (1001, 6) and flight.thrust.shape == (1000, 2)
        np.testing.assert_array_equal(flight.t_ns, np.arange(1001) * 1_000_000)
        np.testing.assert_allclose(flight.state, state, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(flight.thrust, thrust)
        np.testing.assert_array_equal(flight.reference_z, ref)
        assert flight.design['mu'] == 0.5 * flight.flight_id
        assert flight.design['plan_id'] == flight.flight_id
        assert flight.design['estimator'] == 'eq29'
        assert flight.poles == (-20.0, -200.0) and flight.end_status == 'ok'
        assert flight.bag == str(bag)


def test_rosbags_reads_bag_directory(tmp_path):
    bag = tmp_path / 'bag_b'
    written = write_bag(bag)
    with AnyReader([pathlib.Path(bag)]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types == {
            interface.STATE_TOPIC: 'nav_msgs/msg/Odometry',
            interface.THRUST_TOPIC: 'sensor_msgs/msg/JointState',
            interface.CLOCK_TOPIC: 'rosgraph_msgs/msg/Clock',
            interface.REFERENCE_TOPIC: 'nav_msgs/msg/Path',
            interface.DESIGN_METRICS_TOPIC: 'diagnostic_msgs/msg/DiagnosticStatus',
            interface.CONTROLLER_STATUS_TOPIC: 'diagnostic_msgs/msg/DiagnosticStatus',
            interface.FLIGHT_EVENTS_TOPIC: 'diagnostic_msgs/msg/DiagnosticStatus',
            interface.REFERENCE_KNOTS_TOPIC: 'trajectory_msgs/msg/JointTrajectory'}
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts[interface.STATE_TOPIC] == 2002 and counts[interface.THRUST_TOPIC] == 2002
        assert counts[interface.FLIGHT_EVENTS_TOPIC] == 4
        for conn in reader.connections:
            durability = conn.ext.offered_qos_profiles[0].durability
            expected = QosDurability.TRANSIENT_LOCAL if conn.topic in LATCHED else \
                QosDurability.VOLATILE
            assert durability == expected, conn.topic
        # decode with the bag's own message definitions (rosbags parses the schemas)
        state_conn = [c for c in reader.connections if c.topic == interface.STATE_TOPIC]
        decoded = [reader.deserialize(raw, c.msgtype)
                   for c, _, raw in reader.messages(connections=state_conn)]
    sent = [m for topic, m, _ in written[1] + written[2] if topic == interface.STATE_TOPIC]
    assert len(decoded) == len(sent)
    for got, want in zip(decoded[::97], sent[::97], strict=True):
        assert got.pose.pose.position.z == want.pose.pose.position.z
        assert got.twist.twist.linear.z == want.twist.twist.linear.z
        assert got.header.stamp.nanosec == want.header.stamp.nanosec


def test_channel_metadata_as_rosbag2_writes_it(tmp_path):
    bag = tmp_path / 'one.mcap'
    write_bag(bag, flights=(1,))
    assert bag.is_file() and not (tmp_path / 'metadata.yaml').exists()
    from mcap.reader import make_reader
    with open(bag, 'rb') as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == 'ros2'
    schemas = {s.id: s for s in summary.schemas.values()}
    for channel in summary.channels.values():
        schema = schemas[channel.schema_id]
        assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
        assert schema.name.count('/msg/') == 1
        profiles = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        assert profiles[0]['reliability'] == 'reliable'
        assert profiles[0]['durability'] == (
            'transient_local' if channel.topic in LATCHED else 'volatile')
        assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
    odom = [s for s in schemas.values() if s.name == 'nav_msgs/msg/Odometry'][0].data.decode()
    assert 'MSG: std_msgs/Header' in odom and 'MSG: builtin_interfaces/Time' in odom
    assert 'MSG: geometry_msgs/Quaternion' in odom and '=' * 80 in odom
    assert summary.statistics.message_count == 1 + 1 + 1 + 2 + 1001 * 3
    assert summary.chunk_indexes and all(c.compression == 'zstd' for c in summary.chunk_indexes)


def test_iter_messages_filters_topics(tmp_path):
    bag = tmp_path / 'bag_c'
    write_bag(bag, flights=(4,))
    events = list(iter_messages(bag, [interface.FLIGHT_EVENTS_TOPIC]))
    assert [m.name for _, m, _ in events] == [interface.FLIGHT_START, interface.FLIGHT_END]
    assert all(topic == interface.FLIGHT_EVENTS_TOPIC for topic, _, _ in events)


def test_cross_topic_reordering_is_tolerated(tmp_path):
    """A receiver may get the last state after the flight_end marker: still one flight."""
    bag = tmp_path / 'reordered.mcap'
    writer = study_writer(bag)
    messages = flight_messages(9, 1.0, T0)
    end = messages[-1]
    last_state = [m for m in messages if m[0] == interface.STATE_TOPIC][-1]
    reordered = [m for m in messages if m is not end and m is not last_state]
    reordered += [(end[0], end[1], end[2]), (last_state[0], last_state[1], end[2] + 50_000)]
    for topic, msg, log_time in reordered:
        writer.write(topic, serialize_message(msg), log_time)
    writer.close()
    contents = read_bag(bag)
    assert contents.problems == []
    assert len(contents.flights) == 1 and contents.flights[0].state.shape == (1001, 6)


def test_not_an_mcap_file(tmp_path):
    bag = tmp_path / 'notes.mcap'
    bag.write_text('this is a text file, not a bag\n' * 20)
    contents = read_bag(bag)
    assert contents.flights == []
    assert len(contents.problems) == 1
    assert str(bag) in contents.problems[0] and 'not an MCAP file' in contents.problems[0]


def test_missing_bag_raises(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_bag(tmp_path / 'nothing.mcap')


def test_truncated_bag_keeps_intact_flights(tmp_path):
    bag = tmp_path / 'cut.mcap'
    write_bag(bag, flights=(1, 2, 3), chunk_size=64 * 1024)
    data = bag.read_bytes()
    bag.write_bytes(data[:len(data) // 2])
    contents = read_bag(bag)
    assert contents.truncated
    assert any(str(bag) in p and 'truncated' in p for p in contents.problems)
    ids = [f.flight_id for f in contents.flights]
    assert ids[:1] == [1] and 3 not in ids
    _, ref, state, thrust = flight_data(1.1)
    np.testing.assert_array_equal(contents.flights[0].thrust, thrust)
    np.testing.assert_allclose(contents.flights[0].state, state, rtol=0, atol=1e-12)
    # the flight cut in the middle is named, not returned half
    assert any('flight 2' in p or 'flight 3' in p for p in contents.problems) or ids == [1, 2]


def test_bag_without_thrust_topic(tmp_path):
    bag = tmp_path / 'nothrust'
    write_bag(bag, skip_topics=(interface.THRUST_TOPIC,))
    contents = read_bag(bag)
    assert contents.flights == []
    assert f'{bag}: no messages on {interface.THRUST_TOPIC}' in contents.problems
    assert any('flight 1' in p and '0 thrusts' in p and 'skipped' in p
               for p in contents.problems)
    assert interface.THRUST_TOPIC not in contents.topic_counts


def test_flight_without_end_marker(tmp_path):
    bag = tmp_path / 'noend'

    def drop(topic, msg):
        return topic == interface.FLIGHT_EVENTS_TOPIC and msg.name == interface.FLIGHT_END \
            and interface.key_values(msg)['flight_id'] == '2'
    write_bag(bag, flights=(1, 2, 3), drop=drop)
    contents = read_bag(bag)
    assert [f.flight_id for f in contents.flights] == [1, 3]
    assert f'{bag}: flight 2 has no flight_end marker: skipped' in contents.problems
    _, _, state, _ = flight_data(1.3)
    np.testing.assert_allclose(contents.flights[1].state, state, rtol=0, atol=1e-12)


def test_states_outside_flights_are_not_mixed_in(tmp_path):
    """Stray states before the first marker: runs are matched to flights by receive time."""
    bag = tmp_path / 'stray.mcap'
    writer = study_writer(bag)
    for k in range(5):
        stray = interface.state_to_odometry([0.0, 9.0, 0.0, 0.0, 0.0, 0.0], interface.step_ns(k))
        writer.write(interface.STATE_TOPIC, serialize_message(stray), T0 - 3_000_000_000 + k)
    for i, flight_id in enumerate((1, 2)):
        for topic, msg, log_time in flight_messages(flight_id, 1.0 + 0.1 * flight_id,
                                                    T0 + i * 2_000_000_000):
            writer.write(topic, serialize_message(msg), log_time)
    writer.close()
    contents = read_bag(bag)
    assert [f.flight_id for f in contents.flights] == [1, 2]
    assert contents.problems == [f'{bag}: 3 /quad/state runs for 2 flight_start markers: '
                                 f'matched by receive time']
    for flight in contents.flights:
        _, _, state, _ = flight_data(1.0 + 0.1 * flight.flight_id)
        np.testing.assert_allclose(flight.state, state, rtol=0, atol=1e-12)


@pytest.mark.parametrize('fraction', [0.1, 0.3, 0.45, 0.7, 0.8, 0.9, 0.99])
def test_truncated_anywhere_never_raises(tmp_path, fraction):
    bag = tmp_path / 'cut.mcap'
    write_bag(bag, flights=(1, 2, 3), chunk_size=64 * 1024)
    data = bag.read_bytes()
    bag.write_bytes(data[:int(len(data) * fraction)])
    contents = read_bag(bag)
    assert contents.truncated
    assert any(str(bag) in p and 'truncated' in p for p in contents.problems)
    assert len(contents.flights) <= 3
    for flight in contents.flights:   # what is returned is whole
        assert flight.state.shape == (1001, 6) and flight.thrust.shape == (1000, 2)


def test_resent_initial_state_is_read_once(tmp_path):
    """The sim resends the state t_0 until the first command arrives: one state is kept."""
    bag = tmp_path / 'resent'
    writer = study_writer(bag)
    messages = flight_messages(1, 1.0, T0)
    first_state = next(i for i, m in enumerate(messages) if m[0] == interface.STATE_TOPIC)
    topic, msg, log_time = messages[first_state]
    for repeat in (1, 2):   # two resends, 0.25 s apart, before the first command
        messages.insert(first_state + repeat, (topic, msg, log_time + repeat * 250_000_000))
    for topic, msg, log_time in sorted(messages, key=lambda m: m[2]):
        writer.write(topic, serialize_message(msg), log_time)
    writer.close()
    contents = read_bag(bag)
    assert contents.topic_counts[interface.STATE_TOPIC] == 1003
    assert [f.flight_id for f in contents.flights] == [1], contents.problems
    _, _, state, thrust = flight_data(1.0)
    np.testing.assert_allclose(contents.flights[0].state, state, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(contents.flights[0].thrust, thrust)
