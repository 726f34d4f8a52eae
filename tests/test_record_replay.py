"""System test: record two live flights to MCAP, read them back, replay into a second recorder.

The installed `sim`, `controller` and `recorder` run in separate processes on a reserved
domain; this test process runs a real rclpy node (analysis.graph.flight_client.FlightClient) that
publishes the reference Path and a design-metrics DiagnosticStatus (both latched) and flies two
1 s lockstep flights. The bag must open with the independent reader `rosbags`, read_bag must
return both flights equal to the offline closed loop to 1e-9, and `replay --max-speed` into a
second live recorder must reproduce the bag's messages (replay's pace itself is not asserted:
wall-clock rates depend on the machine's load).
"""
import pathlib
import signal
import subprocess
import time

from analysis.bags import bag_reader
from analysis.bags.recorder_node import STATUS_NAME, STATUS_TOPIC
from analysis.graph import graph_launch
from analysis.graph.flight_client import FlightClient
from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
import pytest
import rclpy
from rclpy.qos import QoSProfile
from rosbags.highlevel import AnyReader

from altitude_lqr import control_laws, gains
from quad_sim import closed_loop, interface, plant

T = np.arange(1001) * plant.DT
REFERENCES = (5.0 * (10 * T**3 - 15 * T**4 + 6 * T**5),    # smooth rest-to-rest 5 m
              5.0 * T**2)                                    # accelerating to 5 m
POLES = (-20.0, -200.0)
STREAMS = (interface.STATE_TOPIC, interface.THRUST_TOPIC, interface.CLOCK_TOPIC)


class Driver:
    """The test's node: flight client plus design-metrics publisher and recorder status."""

    def __init__(self) -> None:
        self.client = FlightClient('test_record_replay')
        self.status: dict[str, dict] = {}
        self.metrics_pub = self.client.create_publisher(
            DiagnosticStatus, interface.DESIGN_METRICS_TOPIC, interface.LATCHED_QOS)
        self.client.create_subscription(
            DiagnosticStatus, STATUS_TOPIC, self._on_status,
            QoSProfile(depth=10, durability=interface.LATCHED_QOS.durability))

    def _on_status(self, msg: DiagnosticStatus) -> None:
        if msg.name == STATUS_NAME:
            values = interface.key_values(msg)
            self.status[values['output']] = values

    def wait_recorder(self, output: str, predicate, what: str, timeout: float = 30.0) -> dict:
        self.client.spin_until(lambda: output in self.status and predicate(self.status[output]),
                               timeout, f'recorder {output}: {what}')
        return self.status[output]


@pytest.fixture
def driver(ros_domain):
    rclpy.init()
    node = Driver()
    yield node
    node.client.close()
    rclpy.try_shutdown()


def stop(graph, label: str) -> int:
    proc = graph.procs[label]
    proc.send_signal(signal.SIGINT)
    return proc.wait(20.0)


def counts(status: dict) -> dict[str, int]:
    return {k.split(' ', 1)[1]: int(v) for k, v in status.items() if k.startswith('count ')}



def offline(reference: np.ndarray) -> closed_loop.ClosedLoopResult:
    law = gains.gains_from_poles(*POLES)
    return closed_loop.simulate(reference[None],
                                lambda s, r: control_laws.rotor_thrusts(s, r, law))


def test_record_read_and_replay(graph, driver, tmp_path):
    bag = str(tmp_path / 'flights')
    graph.start('sim', 'quad_sim', 'sim')
    graph.start('controller', 'altitude_lqr', 'controller')
    graph.start('recorder', 'analysis', 'recorder', ros_args=['-p', f'output:={bag}'])
    client = driver.client
    client.wait_for_graph()
    matched = (interface.STATE_TOPIC, interface.THRUST_TOPIC, interface.CLOCK_TOPIC,
               interface.FLIGHT_EVENTS_TOPIC, interface.CONTROLLER_STATUS_TOPIC)
    driver.wait_recorder(bag, lambda s: all(int(s[f'publishers {t}']) >= 1 for t in matched),
                         'matched the sim and controller publishers')
    # discovery is pairwise: give the sim/controller pair time to match too
    settle = time.monotonic() + 1.0
    client.spin_until(lambda: time.monotonic() > settle, 5.0, 'settling')
    graph.check_alive()

    for i, reference in enumerate(REFERENCES):
        driver.metrics_pub.publish(interface.status_message('design_metrics', {
            'plan_id': i + 1, 'design': 'test', 'mu': 10.0**i, 'J_design': 1.5 + i,
            'E_design': 0.125, 'estimator': 'eq29', 'status': 'ok'}))
        digest = client.publish_reference(T, reference)
        client.wait_controller(digest, p1=POLES[0], p2=POLES[1])
        rec = client.fly(timeout=60.0)
        assert rec.end['status'] == 'ok' and int(rec.end['steps']) == 1000
    try:
        driver.wait_recorder(
            bag, lambda s: int(s['flight_end']) == 2 and counts(s)[interface.STATE_TOPIC] == 2002
            and counts(s)[interface.THRUST_TOPIC] >= 2000, 'both flights received')
    except TimeoutError as exc:
        raise AssertionError(f'{exc}: {driver.status.get(bag)}') from None
    settle = time.monotonic() + 0.5    # the controller's late reply to the final state
    client.spin_until(lambda: time.monotonic() > settle, 5.0, 'settling')
    assert stop(graph, 'recorder') == 0, graph.log('recorder')
    contents = bag_reader.read_bag(bag)
    recorded = contents.topic_counts

    # the independent reader: types, counts, QoS; 1000 applied commands per flight
    with AnyReader([pathlib.Path(bag)]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types[interface.STATE_TOPIC] == 'nav_msgs/msg/Odometry'
        assert types[interface.THRUST_TOPIC] == 'sensor_msgs/msg/JointState'
        assert types[interface.REFERENCE_TOPIC] == 'nav_msgs/msg/Path'
        assert types[interface.CLOCK_TOPIC] == 'rosgraph_msgs/msg/Clock'
        by_topic = {c.topic: c for c in reader.connections}
        assert by_topic[interface.REFERENCE_TOPIC].ext.offered_qos_profiles[0] \
            .durability.name == 'TRANSIENT_LOCAL'
        states, thrusts = [], []
        for conn, _, raw in reader.messages(connections=[by_topic[interface.STATE_TOPIC],
                                                         by_topic[interface.THRUST_TOPIC]]):
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = interface.ns_from_time(msg.header.stamp)
            (states if conn.topic == interface.STATE_TOPIC else thrusts).append(stamp)
    assert len(states) == 2002 and states.count(0) == 2
    applied = [s for s in thrusts if s < 1_000_000_000]
    assert len(applied) == 2000 and applied.count(0) == 2
    # the controller's reply to each final state (stamp 1 s) is recorded too, never applied
    assert len(thrusts) - len(applied) == thrusts.count(1_000_000_000) <= 2
    assert len(thrusts) == recorded[interface.THRUST_TOPIC]

    # read_bag: both flights, equal to the offline closed loop
    assert contents.problems == [] and not contents.truncated
    assert [f.flight_id for f in contents.flights] == [1, 2]
    for flight, reference in zip(contents.flights, REFERENCES, strict=True):
        np.testing.assert_array_equal(flight.reference_z, reference)
        ref = offline(flight.reference_z)
        assert flight.state.shape == (1001, 6) and flight.thrust.shape == (1000, 2)
        np.testing.assert_allclose(flight.state, ref.state[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(flight.thrust, ref.thrust[0], rtol=0, atol=1e-9)
        assert flight.poles == POLES and flight.design['estimator'] == 'eq29'
    assert [f.design['mu'] for f in contents.flights] == [1.0, 10.0]

    # replay at max speed into a second recorder, with nothing else publishing
    assert stop(graph, 'sim') == 0 and stop(graph, 'controller') == 0
    # only the recorders may listen, so that replay's wait for subscribers means them
    for publisher in list(client.publishers):   # the test's latched reference and metrics
        client.destroy_publisher(publisher)
    for subscription in list(client.subscriptions):
        if subscription.topic_name != STATUS_TOPIC:
            client.destroy_subscription(subscription)
    client.spin_until(lambda: client.count_publishers(interface.STATE_TOPIC) == 0
                      and client.count_publishers(interface.REFERENCE_TOPIC) == 0
                      and client.count_subscribers(interface.FLIGHT_EVENTS_TOPIC) == 0
                      and client.count_subscribers(interface.STATE_TOPIC) == 0,
                      20.0, 'the live publishers and the test subscriptions to leave')
    bag2 = str(tmp_path / 'replayed')
    graph.start('recorder2', 'analysis', 'recorder', ros_args=['-p', f'output:={bag2}'])
    driver.wait_recorder(bag2, lambda s: s['subscribed'].count('/') >= 7, 'subscribed')
    started = time.monotonic()
    replay = subprocess.run(
        [graph_launch.executable('analysis', 'replay'), bag, '--max-speed'], env=graph.env,
        capture_output=True, text=True, timeout=120)
    assert replay.returncode == 0, replay.stdout + replay.stderr
    assert f'delivered {sum(recorded.values())} messages' in replay.stdout
    total = sum(recorded.values())
    try:
        status2 = driver.wait_recorder(bag2, lambda s: int(s['messages']) >= total,
                                       f'{total} replayed messages')
    except TimeoutError as exc:
        raise AssertionError(f'{exc}: recorded {recorded}, replayed into '
                             f'{counts(driver.status[bag2])}\n{replay.stderr}') from None
    replay_seconds = time.monotonic() - started
    assert stop(graph, 'recorder2') == 0, graph.log('recorder2')
    assert {k: v for k, v in counts(status2).items() if v} == recorded   # topics heard
    assert bag_reader.read_bag(bag2).topic_counts == recorded
    first = {t: [m.data for m in bag_reader.iter_raw(bag, [t])] for t in STREAMS}
    second = {t: [m.data for m in bag_reader.iter_raw(bag2, [t])] for t in STREAMS}
    for topic in STREAMS:
        assert second[topic] == first[topic], topic
    again = bag_reader.read_bag(bag2)
    assert again.problems == [] and len(again.flights) == 2
    for a, b in zip(contents.flights, again.flights, strict=True):
        np.testing.assert_array_equal(a.state, b.state)
        np.testing.assert_array_equal(a.thrust, b.thrust)
        assert a.design == b.design and a.poles == b.poles
    print(f'recorded {recorded}; replay --max-speed of {total} messages: {replay_seconds:.2f} s')

    # recorded pace, twice as fast, one topic: the markers' spacing halves
    bag3 = str(tmp_path / 'paced')
    graph.start('recorder3', 'analysis', 'recorder', ros_args=[
        '-p', f'output:={bag3}', '-p', f'topics:=[{interface.FLIGHT_EVENTS_TOPIC}]'])
    driver.wait_recorder(bag3, lambda s: s['subscribed'] == interface.FLIGHT_EVENTS_TOPIC,
                         'subscribed')
    paced = subprocess.run(
        [graph_launch.executable('analysis', 'replay'), bag, '--rate', '2', '--topics',
         interface.FLIGHT_EVENTS_TOPIC], env=graph.env,
        capture_output=True, text=True, timeout=60)
    assert paced.returncode == 0, paced.stdout + paced.stderr
    try:
        driver.wait_recorder(bag3, lambda s: int(s['messages']) == 4, 'the paced markers')
    except TimeoutError as exc:
        raise AssertionError(f'{exc}: {driver.status.get(bag3)}\n{paced.stderr}') from None
    assert stop(graph, 'recorder3') == 0
    original = [m for _, m, _ in bag_reader.iter_messages(bag, [interface.FLIGHT_EVENTS_TOPIC])]
    replayed = [m for _, m, _ in bag_reader.iter_messages(bag3)]
    assert len(replayed) == len(original) == 4
    assert [interface.key_values(m) for m in replayed] == \
        [interface.key_values(m) for m in original]


def test_recorder_sigterm_closes_bag_and_bad_parameters_refused(graph, driver, tmp_path):
    bag = str(tmp_path / 'term.mcap')
    topics = [interface.DESIGN_METRICS_TOPIC, interface.FLIGHT_EVENTS_TOPIC]
    graph.start('recorder', 'analysis', 'recorder',
                ros_args=['-p', f'output:={bag}', '-p', f'topics:=[{",".join(topics)}]'])
    graph.start('bad', 'analysis', 'recorder', ros_args=[
        '-p', f'output:={tmp_path / "bad"}', '-p', 'topics:=[/quad/state,/nope]'])
    client = driver.client
    events = client.create_publisher(DiagnosticStatus, interface.FLIGHT_EVENTS_TOPIC,
                                     interface.EVENTS_QOS)
    driver.wait_recorder(bag, lambda s: s['subscribed'] == ','.join(topics), 'subscribed')
    client.spin_until(lambda: events.get_subscription_count() >= 1, 20.0, 'the recorder')
    for flight_id in range(1, 6):
        events.publish(interface.status_message(interface.FLIGHT_END, {
            'flight_id': flight_id, 'steps': 3, 'status': 'ok'}))
    driver.wait_recorder(bag, lambda s: int(s['flight_end']) == 5 and int(s['messages']) == 5,
                         'five markers')
    proc = graph.procs['recorder']
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(20.0) == 0, graph.log('recorder')
    contents = bag_reader.read_bag(bag)
    assert not contents.truncated
    assert contents.topic_counts == {interface.FLIGHT_EVENTS_TOPIC: 5}
    ids = [int(interface.key_values(m)['flight_id'])
           for _, m, _ in bag_reader.iter_messages(bag, [interface.FLIGHT_EVENTS_TOPIC])]
    assert ids == [1, 2, 3, 4, 5]
    # an unknown topic is refused at start with the reason, exit code non-zero
    assert graph.procs['bad'].wait(20.0) != 0
    assert "topics must be a non-empty subset" in graph.log('bad')
    assert "'/nope'" in graph.log('bad')
