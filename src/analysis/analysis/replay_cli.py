"""``replay BAG``: republish a bag's messages on their topics with their recorded QoS.

The serialized bytes are published as they are stored (rclpy publishers accept ``bytes`` for
raw publishing), with each channel's first ``offered_qos_profiles`` entry (latched topics stay
transient_local). ``/clock`` is replayed from the bag like any topic. Pace: the recorded
log_time deltas, ``--rate R`` times faster, or ``--max-speed``, capped at ``--max-rate``
messages/s (default 5000: uncapped bursts overflow a Python subscriber's queue, and losses are
repaired only after Fast DDS's 3 s heartbeat, if at all). Before publishing, replay waits (up
to ``--wait-subscribers`` s) until every topic has a subscriber, and after the last message it
lingers ``--linger`` s so reliable retransmissions complete. At max speed every latched message
is followed by a short pause, so a live subscriber gets each one before the next replaces it
(depth 1). Publisher acknowledgements are no use as pacing: with Fast DDS's default heartbeat
period, ``wait_for_all_acked`` takes ~3 s per message. Uses the environment's ROS domain.
"""
import argparse
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from analysis import bag_reader, message_types

#: Messages/s at --max-speed: a live `recorder` on a loaded 2-core machine keeps up.
DEFAULT_MAX_RATE = 5000.0
#: Seconds to keep publishing after the last message (one Fast DDS heartbeat period + margin).
DEFAULT_LINGER = 3.5
#: Seconds after the publishers matched the subscribers, for the subscribers to match the
#: publishers too (a volatile reader drops what arrives before; nothing repairs it).
MATCH_SETTLE = 1.5
#: Pause after a latched message at max speed [s].
LATCHED_PAUSE = 0.005
#: Publisher history of the volatile topics, for reliable repairs at speed.
REPAIR_DEPTH = 5000


def parse_args(argv=None) -> argparse.Namespace:
    """Command line of ``replay``."""
    parser = argparse.ArgumentParser(
        prog='replay', description='Republish an MCAP bag (file or rosbag2 directory) on its '
        'topics with the recorded QoS and pace. Uses the environment\'s ROS_DOMAIN_ID.')
    parser.add_argument('bag', help='bag path: a .mcap file or a rosbag2 bag directory')
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument('--rate', type=float, default=1.0,
                      help='play R times faster than recorded (default 1.0)')
    pace.add_argument('--max-speed', action='store_true',
                      help='ignore the recorded pace: publish as fast as possible')
    parser.add_argument('--max-rate', type=float, default=DEFAULT_MAX_RATE, metavar='N',
                        help='with --max-speed: at most N messages/s, what a live recorder '
                        f'absorbs without loss here (default {DEFAULT_MAX_RATE:g}; 0: no cap)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='replay only these topics (default: all in the bag)')
    parser.add_argument('--wait-subscribers', type=float, default=5.0, metavar='S',
                        help='wait up to S seconds for a subscriber on every topic (default 5)')
    parser.add_argument('--linger', type=float, default=DEFAULT_LINGER, metavar='S',
                        help='keep the publishers S seconds after the last message, so '
                        'reliable repairs (Fast DDS heartbeat: 3 s) can still complete '
                        f'(default {DEFAULT_LINGER:g})')
    parser.add_argument('--quiet', action='store_true', help='no progress line')
    args = parser.parse_args(argv)
    if not args.rate > 0.0 or args.rate != args.rate or args.rate == float('inf'):
        parser.error(f'--rate must be a positive finite number, got {args.rate}')
    if not 0.0 <= args.max_rate < float('inf'):
        parser.error(f'--max-rate must be >= 0 and finite, got {args.max_rate}')
    if not 0.0 <= args.linger < float('inf'):
        parser.error(f'--linger must be >= 0 and finite, got {args.linger}')
    if args.wait_subscribers < 0.0:
        parser.error(f'--wait-subscribers must be >= 0, got {args.wait_subscribers}')
    return args


def replay_qos(metadata: dict) -> QoSProfile:
    """The publisher QoS of a channel: its first recorded offered profile (reliable default)."""
    profiles = message_types.qos_from_yaml(metadata.get('offered_qos_profiles', ''))
    if profiles:
        return profiles[0]
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE)


class Replayer(Node):
    """Publishers for a bag's topics and the paced publishing loop."""

    def __init__(self, channels: dict[str, dict]) -> None:
        super().__init__('replay')
        self.publishers_by_topic = {}
        self.latched = {}
        for topic, info in channels.items():
            qos = replay_qos(info['metadata'])
            self.latched[topic] = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
            if not self.latched[topic] and qos.history == HistoryPolicy.KEEP_LAST:
                # a deeper publisher history only lets reliable repairs reach a subscriber
                # that fell behind; it changes nothing a late joiner sees (volatile)
                qos.depth = max(qos.depth, REPAIR_DEPTH)
            self.publishers_by_topic[topic] = self.create_publisher(
                message_types.message_class(info['type']), topic, qos)

    def wait_for_subscribers(self, timeout: float) -> list[str]:
        """Wait until every publisher matched a subscription; return the topics without one."""
        deadline = time.monotonic() + timeout
        while True:
            missing = [t for t, p in self.publishers_by_topic.items()
                       if p.get_subscription_count() == 0]
            if not missing or time.monotonic() >= deadline:
                time.sleep(MATCH_SETTLE)
                return missing
            time.sleep(0.02)

    def play(self, messages: list, rate: float, max_speed: bool, max_rate: float,
             progress) -> int:
        """Publish ``messages`` (sorted by log_time) at the requested pace; return the count.

        At max speed the publishing rate is capped at ``max_rate`` messages/s (0 = no cap),
        and each latched message is followed by a short pause so it reaches every subscriber
        before the next one replaces it in the publisher's depth-1 history.
        """
        if not messages:
            return 0
        t0_bag, t0_wall = messages[0].log_time, time.monotonic_ns()
        period_ns = int(1e9 / max_rate) if max_speed and max_rate > 0 else 0
        for i, raw in enumerate(messages):
            if max_speed:
                due = t0_wall + i * period_ns
            else:
                due = t0_wall + int((raw.log_time - t0_bag) / rate)
            delay = due - time.monotonic_ns()
            if delay > 0:
                time.sleep(delay * 1e-9)
            self.publishers_by_topic[raw.topic].publish(raw.data)
            if max_speed and self.latched[raw.topic]:
                time.sleep(LATCHED_PAUSE)
            progress(i + 1, len(messages))
        return len(messages)


def main(argv=None) -> int:
    """Entry point of ``replay``."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        scan = bag_reader.scan_bag(args.bag, args.topics)
    except FileNotFoundError as exc:
        print(f'replay: {exc}', file=sys.stderr)
        return 2
    for problem in scan.problems:
        print(f'replay: warning: {problem}', file=sys.stderr)
    if not scan.channels:
        print(f'replay: {args.bag}: no channels to replay', file=sys.stderr)
        return 2
    channels = {t: c for t, c in scan.channels.items()
                if args.topics is None or t in args.topics}
    unknown = sorted(set(args.topics or []) - set(scan.channels))
    if unknown:
        print(f'replay: {args.bag}: topics not in the bag: {" ".join(unknown)}',
              file=sys.stderr)
        return 2
    messages = sorted(scan.messages, key=lambda m: m.log_time)
    last = [0.0]

    def progress(done: int, total: int) -> None:
        now = time.monotonic()
        if not args.quiet and (done == total or now - last[0] > 0.5):
            last[0] = now
            print(f'\rreplay: {done}/{total} messages ({100.0 * done / total:.0f} %)',
                  end='\n' if done == total else '', file=sys.stderr, flush=True)

    rclpy.init()
    node = None
    try:
        node = Replayer(channels)
        missing = node.wait_for_subscribers(args.wait_subscribers)
        if missing:
            print(f'replay: no subscriber yet on {" ".join(missing)}: publishing anyway',
                  file=sys.stderr)
        count = node.play(messages, args.rate, args.max_speed, args.max_rate, progress)
        time.sleep(args.linger)
        print(f'replay: published {count} messages on {len(channels)} topics', flush=True)
    except KeyboardInterrupt:
        print('\nreplay: interrupted', file=sys.stderr)
        return 130
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
