"""The recorder's safe point: when a flight's streams are complete (pure bookkeeping)."""
from analysis.bags.recorder_node import FlightProgress, stream_stamp_ns
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from quad_sim import interface

STREAMS = [interface.STATE_TOPIC, interface.THRUST_TOPIC, interface.CLOCK_TOPIC,
           interface.FLIGHT_EVENTS_TOPIC]


def feed(progress: FlightProgress, topic: str, steps: range) -> None:
    for k in steps:
        progress.stamp(topic, interface.step_ns(k))


def test_flight_complete_only_after_its_last_thrust_arriving_after_flight_end():
    progress = FlightProgress(STREAMS)
    progress.start()
    feed(progress, interface.STATE_TOPIC, range(11))
    feed(progress, interface.CLOCK_TOPIC, range(11))
    feed(progress, interface.THRUST_TOPIC, range(9))
    progress.end(7, 10)
    assert progress.ready() == []
    feed(progress, interface.THRUST_TOPIC, range(9, 10))
    assert progress.ready() == [7]
    assert progress.ready() == []   # counted once


def test_incomplete_flight_is_dropped_at_the_next_start():
    progress = FlightProgress(STREAMS)
    feed(progress, interface.STATE_TOPIC, range(5))
    progress.end(1, 10)
    progress.start()
    feed(progress, interface.STATE_TOPIC, range(11))
    feed(progress, interface.THRUST_TOPIC, range(10))
    feed(progress, interface.CLOCK_TOPIC, range(11))
    assert progress.ready() == []


def test_without_stream_topics_a_flight_is_complete_at_its_marker():
    progress = FlightProgress([interface.FLIGHT_EVENTS_TOPIC])
    progress.end(3, 1000)
    assert progress.ready() == [3]


def test_stream_stamps_read_from_the_serialized_bytes():
    stamp = 1_234_567_890_123
    state = interface.state_to_odometry([0.0, 1.0, 0.0, 0.0, 0.0, 0.0], stamp)
    thrust = interface.thrust_to_joint_state(1.0, 2.0, stamp)
    clock = Clock(clock=interface.time_from_ns(stamp))
    assert stream_stamp_ns(interface.STATE_TOPIC, serialize_message(state)) == stamp
    assert stream_stamp_ns(interface.THRUST_TOPIC, serialize_message(thrust)) == stamp
    assert stream_stamp_ns(interface.CLOCK_TOPIC, serialize_message(clock)) == stamp
