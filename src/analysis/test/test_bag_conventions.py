"""rosbag2 conventions of the bags (types, definitions, QoS YAML) and the CLIs' bad input."""
from analysis.bags import message_types, replay_cli
from analysis.bags.bag_writer import BagWriter
from mcap_ros2.reader import read_ros2_messages
import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.rosbag2.metadata import parse_qos

from quad_sim import interface


def test_type_names_and_classes():
    for topic, (msg_class, _) in message_types.STUDY_TOPICS.items():
        name = message_types.type_name(msg_class)
        assert name.count('/msg/') == 1, topic
        assert message_types.message_class(name) is msg_class
        short = name.replace('/msg/', '/')
        assert message_types.message_class(short) is msg_class
    with pytest.raises(ValueError, match='not installed'):
        message_types.message_class('nav_msgs/msg/NoSuchType')
    with pytest.raises(ValueError, match='not a ROS 2 message type name'):
        message_types.message_class('Odometry')


def test_definition_lists_each_dependency_once():
    text = message_types.message_definition('nav_msgs/msg/Path')
    headers = [line for line in text.splitlines() if line.startswith('MSG: ')]
    assert headers == sorted(set(headers), key=headers.index)
    assert set(headers) == {'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time',
                            'MSG: geometry_msgs/PoseStamped', 'MSG: geometry_msgs/Pose',
                            'MSG: geometry_msgs/Point', 'MSG: geometry_msgs/Quaternion'}
    assert text.count('=' * 80 + '\nMSG: ') == len(headers)


def test_mcap_ros2_decodes_with_the_stored_definitions(tmp_path):
    """A third decoder (mcap_ros2's dynamic CDR decoder) reads our schemas and payloads."""
    bag = tmp_path / 'decode.mcap'
    with BagWriter(bag) as writer:
        msg_class, qos = message_types.STUDY_TOPICS[interface.STATE_TOPIC]
        writer.add_topic(interface.STATE_TOPIC, message_types.type_name(msg_class), [qos])
        state = [0.0, 1.25, 0.0, 0.0, -0.5, 0.0]
        writer.write(interface.STATE_TOPIC,
                     serialize_message(interface.state_to_odometry(state, 7_000_000)), 42)
    decoded = list(read_ros2_messages(str(bag)))
    assert len(decoded) == 1
    msg = decoded[0].ros_msg
    assert msg.pose.pose.position.z == 1.25 and msg.twist.twist.linear.z == -0.5
    assert msg.header.stamp.nanosec == 7_000_000 and msg.child_frame_id == interface.BODY_FRAME


def test_qos_yaml_round_trip_and_older_integer_form():
    text = message_types.qos_to_yaml([interface.LATCHED_QOS, interface.STREAM_QOS])
    back = message_types.qos_from_yaml(text)
    assert [p.durability for p in back] == [DurabilityPolicy.TRANSIENT_LOCAL,
                                            DurabilityPolicy.VOLATILE]
    assert [p.depth for p in back] == [interface.LATCHED_QOS.depth, interface.STREAM_QOS.depth]
    assert all(p.reliability == ReliabilityPolicy.RELIABLE for p in back)
    assert all(p.history == HistoryPolicy.KEEP_LAST for p in back)
    # rosbags (independent) parses the same text
    assert [q.durability.name for q in parse_qos(text)] == ['TRANSIENT_LOCAL', 'VOLATILE']
    older = ('- history: 1\n  depth: 1\n  reliability: 1\n  durability: 1\n'
             '  deadline: {sec: 2147483647, nsec: 4294967295}\n'
             '  lifespan: {sec: 2147483647, nsec: 4294967295}\n  liveliness: 1\n'
             '  liveliness_lease_duration: {sec: 2147483647, nsec: 4294967295}\n'
             '  avoid_ros_namespace_conventions: false')
    profile = message_types.qos_from_yaml(older)[0]
    assert profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert profile.deadline.nanoseconds == 0          # "infinite" = unset
    with pytest.raises(ValueError, match='bad QoS profile'):
        message_types.qos_from_yaml('- {history: keep_last}')
    with pytest.raises(ValueError, match='not a list'):
        message_types.qos_from_yaml('history: keep_last')


def test_writer_refuses_bad_input(tmp_path):
    with pytest.raises(ValueError, match='compression'):
        BagWriter(tmp_path / 'a.mcap', compression='gzip')
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'x').write_text('x')
    with pytest.raises(FileExistsError, match='not empty'):
        BagWriter(tmp_path / 'full')
    with BagWriter(tmp_path / 'b.mcap') as writer:
        writer.add_topic('/t', 'rosgraph_msgs/msg/Clock', [interface.CLOCK_QOS])
        with pytest.raises(ValueError, match='already registered'):
            writer.add_topic('/t', 'rosgraph_msgs/msg/Clock', [interface.CLOCK_QOS])
        with pytest.raises(ValueError, match='not installed'):
            writer.add_topic('/u', 'rosgraph_msgs/msg/Nope', [interface.CLOCK_QOS])


def test_replay_bad_input_exits_with_reason(tmp_path, capsys):
    assert replay_cli.main([str(tmp_path / 'missing')]) == 2
    assert 'no such bag' in capsys.readouterr().err
    text = tmp_path / 'text.mcap'
    text.write_text('not a bag')
    assert replay_cli.main([str(text)]) == 2
    err = capsys.readouterr().err
    assert 'not an MCAP file' in err and 'no channels' in err
    with pytest.raises(SystemExit) as exc:
        replay_cli.main([str(text), '--rate', '-2'])
    assert exc.value.code == 2 and '--rate must be a positive' in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        replay_cli.main([str(text), '--rate', '2', '--max-speed'])
    assert exc.value.code == 2
    bag = tmp_path / 'clock.mcap'
    with BagWriter(bag) as writer:
        writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock', [interface.CLOCK_QOS])
    assert replay_cli.main([str(bag), '--topics', '/nope']) == 2
    assert 'topics not in the bag: /nope' in capsys.readouterr().err
