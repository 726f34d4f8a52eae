"""Node ``recorder``: write the study's topics to an MCAP bag (rosbag2 layout), raw.

The output (``-p output:=PATH``: a rosbag2 directory, or one file if it ends in ``.mcap``;
default a new ``rosbag2_YYYY_MM_DD-HH_MM_SS`` directory, as ``ros2 bag record``) must not
exist: an existing output, like any unusable parameter, is refused at start with one line on
stderr and exit code 2.

Subscriptions are raw (``raw=True``): the CDR bytes DDS delivered go to the bag unchanged.
log_time and publish_time are both the receive time (system clock, ns), as rosbag2 records
without publisher timestamps. The channel QoS written is the one the study's publishers offer
(:data:`analysis.bags.message_types.STUDY_TOPICS`, from ``quad_sim.interface``), so latched topics
latch again on replay. A latched ``/recorder/status`` (DiagnosticStatus ``recorder_status``:
output, messages, messages_flushed (in the file: they survive a SIGKILL), flight_end,
flights_flushed and last_flushed_flight (below), subscribed, and per topic ``count <topic>``
and ``publishers <topic>``, the publishers matched) is published at start and every
``status_period`` s, so a driver can wait until the recorder is subscribed and has everything
before stopping it with SIGINT/SIGTERM, which flushes and closes the bag.

Durability: the open chunk is written to the file every ``flush_period`` s (0.1), so a
SIGKILL loses at most that much of the streams (``reindex`` completes such a bag). The safe
point to stop the recorder for a flight is *not* its flight_end marker (the flight's last
state, thrust or clock may arrive after it): it is the status value ``flights_flushed``, the
number of flights for which every recorded stream (``/quad/state`` up to the stamp of step
``steps``, ``/quad/thrust`` up to step ``steps - 1``, ``/clock`` up to step ``steps``) and the
flight_end marker were received, written and flushed; ``last_flushed_flight`` is the latest
such flight's id. A flight whose streams are still incomplete at the next flight_start is
never counted.
"""
import gc
import signal
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from analysis.bags import bag_writer, message_types
from quad_sim import interface

STATUS_TOPIC = '/recorder/status'
STATUS_NAME = 'recorder_status'
#: Reader-side queue depth of the latched topics (a late joiner gets at most this many).
SUBSCRIPTION_DEPTH = 1000
#: Streams whose stamps tell when a flight is complete: topic -> steps short of ``steps``.
FLIGHT_STREAMS = {interface.STATE_TOPIC: 0, interface.THRUST_TOPIC: 1, interface.CLOCK_TOPIC: 0}


def stream_stamp_ns(topic: str, data: bytes) -> int:
    """The stamp [ns] of a serialized state, thrust or clock message.

    Odometry and JointState start with a std_msgs/Header and CDR lays fields out in order, so
    their bytes deserialise as that Header (8 us instead of 57 us for a whole Odometry).
    """
    if topic == interface.CLOCK_TOPIC:
        return interface.ns_from_time(deserialize_message(data, Clock).clock)
    return interface.ns_from_time(deserialize_message(data, Header).stamp)


class FlightProgress:
    """When a flight's streams are complete: its flight_end and every stream's last stamp.

    Pure bookkeeping for :class:`Recorder`: feed stamps and markers, then ask :meth:`ready`.
    """

    def __init__(self, streams: list[str]) -> None:
        self.streams = [t for t in streams if t in FLIGHT_STREAMS]
        self.latest: dict[str, int] = {}
        self.pending: dict[int, int] = {}   # flight_id -> steps, flight_end received

    def start(self) -> None:
        """A flight_start: stamps restart; earlier incomplete flights are never complete."""
        self.latest.clear()
        self.pending.clear()

    def stamp(self, topic: str, stamp_ns: int) -> None:
        """A message of a flight stream with this stamp was written."""
        self.latest[topic] = max(stamp_ns, self.latest.get(topic, -1))

    def end(self, flight_id: int, steps: int) -> None:
        """A flight_end of a flight of ``steps`` steps was written."""
        self.pending[flight_id] = steps

    def ready(self) -> list[int]:
        """Pop and return the flights whose every stream reached its last step."""
        done = [f for f, steps in self.pending.items() if all(
            self.latest.get(t, -1) >= interface.step_ns(steps - FLIGHT_STREAMS[t])
            for t in self.streams)]
        for flight_id in done:
            del self.pending[flight_id]
        return done


def subscription_qos(offered: QoSProfile) -> QoSProfile:
    """The recorder's request for a topic: the offered reliability and durability.

    Volatile topics are read KEEP_ALL: when the recorder falls behind, a sample it has no room
    for is not acknowledged (so a reliable publisher repairs it from its history) instead of
    being dropped from a KEEP_LAST queue; latched topics keep a deep KEEP_LAST queue.
    """
    if offered.durability == DurabilityPolicy.TRANSIENT_LOCAL:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST,
                          depth=max(offered.depth, SUBSCRIPTION_DEPTH),
                          reliability=offered.reliability, durability=offered.durability)
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1,
                      reliability=offered.reliability, durability=offered.durability)


class Recorder(Node):
    """Subscribe the study's topics raw and append every message to an MCAP bag."""

    def __init__(self) -> None:
        super().__init__('recorder')
        self.declare_parameter('output', '', ParameterDescriptor(
            description='Bag path, must not exist: a rosbag2 directory (<output>/<name>_0.mcap'
                        ' + metadata.yaml), or a single file if it ends in .mcap; '
                        "'' = rosbag2_YYYY_MM_DD-HH_MM_SS. Fixed once recording started.",
            read_only=True))
        self.declare_parameter('topics', list(message_types.STUDY_TOPICS), ParameterDescriptor(
            description='Topics to record (a subset of the study topics). Fixed at start.',
            read_only=True))
        self.declare_parameter('compression', 'zstd', ParameterDescriptor(
            description="Chunk compression: 'zstd', 'lz4' or 'none'.", read_only=True))
        self.declare_parameter('flush_period', 0.1, ParameterDescriptor(
            description='Period [s] at which the open chunk is written to the file (what a '
                        'SIGKILL can lose at most).',
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=1.0,
                                                     step=0.0)],
            read_only=True))
        self.declare_parameter('chunk_size', 1 << 20, ParameterDescriptor(
            description='Uncompressed chunk size [bytes] before a chunk is written.',
            integer_range=[IntegerRange(from_value=1024, to_value=1 << 28, step=1)],
            read_only=True))
        self.declare_parameter('status_period', 0.5, ParameterDescriptor(
            description='Period of the /recorder/status message [s].',
            floating_point_range=[FloatingPointRange(from_value=0.05, to_value=10.0,
                                                     step=0.0)],
            read_only=True))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        problems = self._validate({p: self.get_parameter(p) for p in
                                   ('output', 'topics', 'compression', 'status_period')})
        if problems:
            raise ValueError(problems)

        output = self.get_parameter('output').value or bag_writer.default_output()
        topics = list(self.get_parameter('topics').value)
        self.writer = bag_writer.BagWriter(output, self.get_parameter('chunk_size').value,
                                           self.get_parameter('compression').value)
        self.output = self.writer.path
        self.flight_ends = 0
        self.flights_flushed = 0
        self.last_flushed_flight = -1
        self.received = 0
        self.progress = FlightProgress(topics)
        self._subs = []
        for topic in topics:
            msg_class, offered = message_types.STUDY_TOPICS[topic]
            self.writer.add_topic(topic, message_types.type_name(msg_class), [offered])
            callback = self._events_callback if topic == interface.FLIGHT_EVENTS_TOPIC else \
                self._make_callback(topic, topic in FLIGHT_STREAMS)
            self._subs.append(self.create_subscription(
                msg_class, topic, callback, subscription_qos(offered), raw=True))
        self.topics = topics
        self._status_pub = self.create_publisher(DiagnosticStatus, STATUS_TOPIC,
                                                 interface.LATCHED_QOS)
        self._timer = self.create_timer(self.get_parameter('status_period').value,
                                        self.publish_status)
        self._flush_timer = self.create_timer(self.get_parameter('flush_period').value,
                                              self.writer.flush)
        self.publish_status()
        self.get_logger().info(f'recording {len(topics)} topics to {self.output}')

    @staticmethod
    def _validate(params: dict) -> str:
        """Return the reason the parameters are unusable, or ''."""
        reasons = []
        if 'topics' in params:
            unknown = [t for t in params['topics'].value if t not in message_types.STUDY_TOPICS]
            if unknown or not params['topics'].value:
                reasons.append(f'topics must be a non-empty subset of '
                               f'{list(message_types.STUDY_TOPICS)}, got unknown {unknown}')
        if 'compression' in params and params['compression'].value not in \
                bag_writer.COMPRESSION:
            reasons.append(f"compression must be one of {sorted(bag_writer.COMPRESSION)}, "
                           f"got {params['compression'].value!r}")
        return '; '.join(reasons)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        reason = self._validate({p.name: p for p in params})
        return SetParametersResult(successful=not reason, reason=reason)

    def _make_callback(self, topic: str, flight_stream: bool):
        write = self.writer.write
        progress = self.progress

        def callback(data: bytes) -> None:
            write(topic, data, time.time_ns())
            self.received += 1
            if flight_stream:
                try:
                    progress.stamp(topic, stream_stamp_ns(topic, data))
                except Exception:  # noqa: BLE001 - recorded as it came; only its stamp is lost
                    return
                if progress.pending:
                    self._flush_complete_flights()
        return callback

    def _events_callback(self, data: bytes) -> None:
        self.writer.write(interface.FLIGHT_EVENTS_TOPIC, data, time.time_ns())
        self.received += 1
        msg = deserialize_message(data, DiagnosticStatus)
        if msg.name == interface.FLIGHT_START:
            self.progress.start()
        elif msg.name == interface.FLIGHT_END:
            self.flight_ends += 1
            self.writer.flush()
            values = interface.key_values(msg)
            try:
                self.progress.end(int(values['flight_id']), int(values['steps']))
            except (KeyError, ValueError):
                self.get_logger().warning(f'flight_end without flight_id/steps: {values}')
            if not self._flush_complete_flights():
                self.publish_status()

    def _flush_complete_flights(self) -> bool:
        """Flush and count the flights now complete; True if the status was published."""
        done = self.progress.ready()
        if not done:
            return False
        self.writer.flush()
        self.flights_flushed += len(done)
        self.last_flushed_flight = done[-1]
        self.publish_status()
        return True

    def publish_status(self) -> None:
        """Publish the latched recorder status (what was received so far)."""
        values = {'output': self.output, 'messages': self.received,
                  'messages_flushed': self.writer.flushed,
                  'flight_end': self.flight_ends, 'flights_flushed': self.flights_flushed,
                  'last_flushed_flight': self.last_flushed_flight,
                  'subscribed': ','.join(self.topics)}
        values.update({f'count {t}': n for t, n in self.writer.counts.items()})
        values.update({f'publishers {t}': sub.get_publisher_count()
                       for t, sub in zip(self.topics, self._subs, strict=True)})
        self._status_pub.publish(interface.status_message(STATUS_NAME, values))

    def close(self) -> None:
        """Write the open chunk, the summary and metadata.yaml."""
        self.writer.close()
        print(f'[recorder] closed {self.output}: {self.received} messages', flush=True)


def main(args=None) -> None:
    """Run the recorder until Ctrl-C or SIGTERM, then close the bag cleanly.

    rclpy's own signal handlers are replaced by handlers that only set a flag, so a signal
    never interrupts a write half-way: the loop ends after the current callback, and every
    message already taken is in the bag when it is closed.
    """
    stop = threading.Event()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    node = None
    executor = EventsExecutor()
    try:
        node = Recorder()
        executor.add_node(node)
        gc.freeze()
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, OSError, ParameterException) as exc:
        reason = ' '.join(str(exc).split())
        print(f'recorder: refused: {reason}', file=sys.stderr, flush=True)
        raise SystemExit(2) from None
    finally:
        if node is not None:
            node.close()
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
