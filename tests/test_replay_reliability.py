"""System tests of replay's delivery: damaged chunks skipped, success only when confirmed.

A bag of a thrust stream is replayed by the installed `replay` into the installed `recorder`
on a reserved domain; the recorder's status counts what arrived.
"""
import signal
import subprocess

from analysis.bags import bag_reader, message_types
from analysis.bags.bag_writer import BagWriter
from analysis.graph import graph_launch
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from test_record_replay import driver  # noqa: F401 - the driver fixture

from quad_sim import interface


def thrust_bag(path, total: int, chunk_size: int = 1 << 20) -> None:
    with BagWriter(path, chunk_size=chunk_size) as writer:
        writer.add_topic(interface.THRUST_TOPIC, 'sensor_msgs/msg/JointState',
                         [message_types.STUDY_TOPICS[interface.THRUST_TOPIC][1]])
        for k in range(total):
            msg = interface.thrust_to_joint_state(1.0 + k, 2.0, interface.step_ns(k))
            writer.write(interface.THRUST_TOPIC, serialize_message(msg), 10**18 + k * 10**6)


def record(graph, driver, bag):  # noqa: F811
    """Start the recorder; leave it the only subscriber of the thrust topic.

    replay waits for a subscriber on every topic: the test's own must not count as one.
    """
    client = driver.client
    for subscription in list(client.subscriptions):
        if subscription.topic_name == interface.THRUST_TOPIC:
            client.destroy_subscription(subscription)
    graph.start('recorder', 'analysis', 'recorder', ros_args=[
        '-p', f'output:={bag}', '-p', f'topics:=[{interface.THRUST_TOPIC}]',
        '-p', 'status_period:=0.05'])
    driver.wait_recorder(str(bag), lambda s: s['subscribed'] == interface.THRUST_TOPIC,
                         'subscribed')
    client.spin_until(lambda: client.count_subscribers(interface.THRUST_TOPIC) == 1, 20.0,
                      'the recorder alone on the thrust topic')


def replay(graph, bag, *options) -> subprocess.CompletedProcess:
    return subprocess.run([graph_launch.executable('analysis', 'replay'), str(bag), '--quiet',
                           *options], env=graph.env, capture_output=True, text=True,
                          timeout=300)


def stop_recorder(graph) -> None:
    proc = graph.procs['recorder']
    proc.send_signal(signal.SIGINT)
    assert proc.wait(20.0) == 0


def test_damaged_chunk_skipped_rest_delivered(graph, driver, tmp_path):  # noqa: F811
    source = tmp_path / 'damaged.mcap'
    thrust_bag(source, 3000, chunk_size=16 * 1024)
    data = bytearray(source.read_bytes())
    with open(source, 'rb') as stream:
        chunks = sorted(c.chunk_start_offset for c in
                        make_reader(stream).get_summary().chunk_indexes)
    data[chunks[len(chunks) // 2] + 100] ^= 0x20   # inside a chunk's compressed data
    source.write_bytes(bytes(data))
    intact = len(bag_reader.scan_bag(source).messages)
    assert 0 < intact < 3000
    out = tmp_path / 'replayed'
    record(graph, driver, out)
    result = replay(graph, source, '--max-speed')
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'damaged' in result.stderr and 'skipped' in result.stderr
    assert f'delivered {intact} messages' in result.stdout
    driver.wait_recorder(str(out), lambda s: int(s['messages']) == intact,
                         f'{intact} replayed messages')
    stop_recorder(graph)
    assert bag_reader.read_bag(out).topic_counts == {interface.THRUST_TOPIC: intact}


def test_uncapped_replay_success_means_every_message_arrived(graph, driver, tmp_path):  # noqa: F811
    """At a rate far beyond what the recorder absorbs, replay either delivers all or says not."""
    total = 20000
    source = tmp_path / 'many.mcap'
    thrust_bag(source, total)
    out = tmp_path / 'replayed'
    record(graph, driver, out)
    result = replay(graph, source, '--max-speed', '--max-rate', '1e9')
    if result.returncode == 0:
        assert f'delivered {total} messages' in result.stdout
        try:   # acknowledged = in the recorder's reader queue; it may still be writing
            driver.wait_recorder(str(out), lambda s: int(s['messages']) == total,
                                 f'{total} replayed messages', timeout=120.0)
        except TimeoutError as exc:
            raise AssertionError(f'{exc}: {driver.status.get(str(out))}') from None
    else:
        assert result.returncode == 1 and 'NOT confirmed' in result.stderr, result.stderr
    print(result.stdout + result.stderr)
