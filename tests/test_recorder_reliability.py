"""System tests of the recorder's durability: SIGKILL, reindex, safe point, refusals, naming.

The installed `recorder` runs as its own process on a reserved domain; this test process
publishes the streams (a thrust stream with sim-like stamps and flight markers) and watches
the recorder's latched status. Every wait is for a positive signal of that status.
"""
import io
import pathlib
import re
import signal
import subprocess

from analysis.bags import bag_reader
from analysis.graph import graph_launch
from diagnostic_msgs.msg import DiagnosticStatus
from mcap.reader import SeekingReader
import pytest
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from test_record_replay import driver  # noqa: F401 - the driver fixture
import yaml

from quad_sim import interface

TOPICS = [interface.THRUST_TOPIC, interface.FLIGHT_EVENTS_TOPIC]
#: Publisher history for bursts: every sample kept until the recorder acknowledged it.
BURST_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)


def start_recorder(graph, driver, bag, topics=TOPICS):  # noqa: F811
    graph.start('recorder', 'analysis', 'recorder', ros_args=[
        '-p', f'output:={bag}', '-p', f'topics:=[{",".join(topics)}]',
        '-p', 'status_period:=0.05'])
    pubs = {interface.THRUST_TOPIC: driver.client.create_publisher(
                JointState, interface.THRUST_TOPIC, BURST_QOS),
            interface.FLIGHT_EVENTS_TOPIC: driver.client.create_publisher(
                DiagnosticStatus, interface.FLIGHT_EVENTS_TOPIC, interface.EVENTS_QOS)}
    driver.wait_recorder(str(bag), lambda s: all(
        int(s.get(f'publishers {t}', 0)) >= 1 for t in topics), 'matched the test publishers')
    driver.client.spin_until(lambda: all(p.get_subscription_count() >= 1 for p in
                                         pubs.values()), 20.0, 'the recorder to match')
    return pubs


def thrust(k: int) -> bytes:
    return serialize_message(interface.thrust_to_joint_state(1.0 + k, 2.0, interface.step_ns(k)))


def marker(name: str, flight_id: int, steps: int) -> DiagnosticStatus:
    return interface.status_message(name, {'flight_id': flight_id, 'steps': steps,
                                           'status': 'ok'})


def sigkill(graph) -> None:
    proc = graph.procs['recorder']
    proc.send_signal(signal.SIGKILL)
    assert proc.wait(20.0) == -signal.SIGKILL


def test_flushed_flight_survives_sigkill(graph, driver, tmp_path):  # noqa: F811
    """flights_flushed counts a flight once its last thrust, after flight_end, is in the file.

    A SIGKILL right after that loses nothing of the flight.
    """
    bag = tmp_path / 'killed'
    pubs = start_recorder(graph, driver, bag)
    steps = 300
    pubs[interface.FLIGHT_EVENTS_TOPIC].publish(marker(interface.FLIGHT_START, 1, steps))
    for k in range(steps - 1):
        pubs[interface.THRUST_TOPIC].publish(thrust(k))
    pubs[interface.FLIGHT_EVENTS_TOPIC].publish(marker(interface.FLIGHT_END, 1, steps))
    status = driver.wait_recorder(str(bag), lambda s: int(s['flight_end']) == 1,
                                  'the flight_end marker')
    assert int(status['flights_flushed']) == 0   # the last thrust is still missing
    pubs[interface.THRUST_TOPIC].publish(thrust(steps - 1))
    status = driver.wait_recorder(str(bag), lambda s: int(s['flights_flushed']) == 1,
                                  'the flight flushed')
    assert status['last_flushed_flight'] == '1'
    sigkill(graph)
    scan = bag_reader.scan_bag(bag)
    assert scan.truncated   # no footer: killed
    stamps = [interface.ns_from_time(m.header.stamp) for _, m, _ in
              bag_reader.iter_messages(bag, [interface.THRUST_TOPIC])]
    assert stamps == [interface.step_ns(k) for k in range(steps)]
    names = [m.name for _, m, _ in bag_reader.iter_messages(bag, [interface.FLIGHT_EVENTS_TOPIC])]
    assert names == [interface.FLIGHT_START, interface.FLIGHT_END]


def test_sigkilled_bag_reindexed_opens_in_rosbags_and_mcap(graph, driver, tmp_path):  # noqa: F811
    """Everything the status reports flushed survives SIGKILL; reindex makes a complete bag."""
    bag = tmp_path / 'killed'
    pubs = start_recorder(graph, driver, bag)
    total = 2000
    for k in range(total):
        pubs[interface.THRUST_TOPIC].publish(thrust(k))
    driver.wait_recorder(str(bag), lambda s: int(s['messages_flushed']) == total,
                         f'{total} messages flushed')
    sigkill(graph)
    assert not (bag / 'metadata.yaml').exists()
    result = subprocess.run([graph_launch.executable('analysis', 'reindex'), str(bag)],
                            env=graph.env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert f'wrote {total} messages' in result.stdout
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == total
    with AnyReader([pathlib.Path(bag)]) as reader:
        assert sum(1 for _ in reader.messages()) == total
        assert {c.topic: c.msgcount for c in reader.connections}[interface.THRUST_TOPIC] == total
    mcap = bag / meta['relative_file_paths'][0]
    reader = SeekingReader(io.BytesIO(mcap.read_bytes()), validate_crcs=True)
    assert reader.get_summary().statistics.message_count == total
    assert sum(1 for _ in reader.iter_messages()) == total


def run_recorder(env, cwd, params: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([graph_launch.executable('analysis', 'recorder'), '--ros-args']
                          + [a for p in params for a in ('-p', p)], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=60)


def test_existing_output_refused_and_kept(ros_domain, tmp_path):
    bag = tmp_path / 'old.mcap'
    bag.write_bytes(b'an earlier recording')
    result = run_recorder(ros_domain.env(), tmp_path, [f'output:={bag}'])
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f'recorder: refused: output {bag} already exists (never overwritten)']
    assert bag.read_bytes() == b'an earlier recording'


@pytest.mark.parametrize('param, reason', [
    ('chunk_size:=10', 'chunk_size'), ('status_period:=0.0', 'status_period'),
    ('flush_period:=5.0', 'flush_period'), ('compression:=gzip', 'compression')])
def test_bad_parameter_refused_in_one_line(ros_domain, tmp_path, param, reason):
    result = run_recorder(ros_domain.env(), tmp_path, [f'output:={tmp_path / "b"}', param])
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1 and lines[0].startswith('recorder: refused: ') and reason in lines[0]
    assert 'Traceback' not in result.stdout + result.stderr
    assert not (tmp_path / 'b').exists()


def test_default_output_is_a_new_timestamped_rosbag2_folder(graph, driver, tmp_path):  # noqa: F811
    env = dict(graph.env)
    proc = subprocess.Popen([graph_launch.executable('analysis', 'recorder')], env=env,
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)
    try:
        driver.client.spin_until(lambda: len(driver.status) == 1, 30.0, 'the recorder status')
        output = next(iter(driver.status))
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(20.0) == 0
    assert re.fullmatch(r'rosbag2_\d{4}_\d\d_\d\d-\d\d_\d\d_\d\d', output), output
    folder = tmp_path / output
    assert (folder / 'metadata.yaml').is_file()
    assert (folder / f'{folder.name}_0.mcap').is_file()

