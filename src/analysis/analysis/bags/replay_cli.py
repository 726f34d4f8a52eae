"""``replay BAG``: republish a bag's messages on their topics with their recorded QoS.

The serialized bytes are published as they are stored (rclpy publishers accept ``bytes`` for
raw publishing), with each channel's first ``offered_qos_profiles`` entry (latched topics stay
transient_local). ``/clock`` is replayed from the bag like any topic. Pace: the recorded
log_time deltas, ``--rate R`` times faster, or ``--max-speed``, capped at ``--max-rate``
messages/s (default 5000). Before publishing, replay waits (up to ``--wait-subscribers`` s)
until every topic has a subscriber. Damaged chunks of the bag are skipped and named (warning
lines), the rest is replayed.

Delivery is confirmed, never assumed. Volatile reliable topics are published KEEP_ALL: DDS then
keeps every sample until each matched subscriber acknowledged it (a KEEP_LAST history drops
unacknowledged samples silently: measured 28 445 of 60 000 delivered, all "acknowledged"),
and a publish that finds the history full fails instead; such a message is published again
after a short pause, up to ``--publish-timeout`` s. Each latched message is waited for until
acknowledged (a few ms) before the next can replace it (depth 1). At the end replay waits up
to ``--ack-timeout`` s for every acknowledgement. Success (exit 0, ``delivered N messages``)
means every message was published and acknowledged by every subscriber matched at the end;
otherwise replay names what it could not confirm and exits 1. Best-effort topics cannot be
confirmed and count as unconfirmed. Uses the environment's ROS domain.
"""
import argparse
import math
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from analysis.bags import bag_reader, message_types

#: Messages/s at --max-speed: a live `recorder` on a loaded 2-core machine keeps up.
DEFAULT_MAX_RATE = 5000.0
#: Seconds to wait for the acknowledgements after the last message.
DEFAULT_ACK_TIMEOUT = 10.0
#: Seconds a message may keep failing to publish (full history) before it counts as lost.
DEFAULT_PUBLISH_TIMEOUT = 10.0
#: Seconds after the publishers matched the subscribers, for the subscribers to match the
#: publishers too (a volatile reader drops what arrives before; nothing repairs it).
MATCH_SETTLE = 1.5
#: Seconds to wait for a latched message's acknowledgement before the next one.
LATCHED_ACK_TIMEOUT = 2.0
#: Pause before publishing again after a publish failed on a full history [s].
RETRY_PAUSE = 0.002


def _refuse(reason: str) -> None:
    """One line on stderr, exit code 2."""
    print(f'replay: {reason}', file=sys.stderr)
    raise SystemExit(2)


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
                        help='with --max-speed: at most N > 0 messages/s (default '
                        f'{DEFAULT_MAX_RATE:g}, what a live recorder absorbs here)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='replay only these topics (default: all in the bag)')
    parser.add_argument('--wait-subscribers', type=float, default=5.0, metavar='S',
                        help='wait up to S seconds for a subscriber on every topic (default 5)')
    parser.add_argument('--ack-timeout', type=float, default=DEFAULT_ACK_TIMEOUT, metavar='S',
                        help='wait up to S seconds after the last message for every '
                        f'acknowledgement (default {DEFAULT_ACK_TIMEOUT:g})')
    parser.add_argument('--publish-timeout', type=float, default=DEFAULT_PUBLISH_TIMEOUT,
                        metavar='S', help='give up a message that cannot be published '
                        f'(history full) for S seconds (default {DEFAULT_PUBLISH_TIMEOUT:g})')
    parser.add_argument('--quiet', action='store_true', help='no progress line')
    args = parser.parse_args(argv)
    if not (args.rate > 0.0 and math.isfinite(args.rate)):
        _refuse(f'--rate must be a positive finite number, got {args.rate}')
    if not (args.max_rate > 0.0 and math.isfinite(args.max_rate)):
        _refuse(f'--max-rate must be a positive finite number of messages/s, got '
                f'{args.max_rate}')
    for name in ('wait_subscribers', 'ack_timeout', 'publish_timeout'):
        value = getattr(args, name)
        if not (value >= 0.0 and math.isfinite(value)):
            _refuse(f'--{name.replace("_", "-")} must be >= 0 and finite, got {value}')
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
        self.reliable = {}
        for topic, info in channels.items():
            qos = replay_qos(info['metadata'])
            self.latched[topic] = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
            self.reliable[topic] = qos.reliability == ReliabilityPolicy.RELIABLE
            if not self.latched[topic] and self.reliable[topic]:
                # every sample stays until acknowledged; a late joiner sees nothing (volatile)
                qos.history = HistoryPolicy.KEEP_ALL
            self.publishers_by_topic[topic] = self.create_publisher(
                message_types.message_class(info['type']), topic, qos)
        self.undelivered: dict[str, int] = {}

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

    def _publish(self, topic: str, data: bytes, timeout: float) -> bool:
        """Publish once; while the history is full, again after a pause, up to ``timeout`` s."""
        publisher = self.publishers_by_topic[topic]
        deadline = time.monotonic() + timeout
        while True:
            try:
                publisher.publish(data)
            except _rclpy.RCLError:   # KEEP_ALL history full: not sent
                if time.monotonic() >= deadline:
                    return False
                time.sleep(RETRY_PAUSE)
                continue
            if self.latched[topic] and not publisher.wait_for_all_acked(
                    Duration(seconds=LATCHED_ACK_TIMEOUT)):
                return False
            return True

    def play(self, messages: list, rate: float, max_speed: bool, max_rate: float,
             progress, publish_timeout: float = DEFAULT_PUBLISH_TIMEOUT) -> int:
        """Publish ``messages`` (sorted by log_time) at the requested pace; return the count.

        At max speed the publishing rate is capped at ``max_rate`` messages/s. A message that
        could not be published, or a latched one not acknowledged before the next, is counted
        in :attr:`undelivered` per topic and not in the returned count.
        """
        if not messages:
            return 0
        t0_bag, t0_wall = messages[0].log_time, time.monotonic_ns()
        period_ns = int(1e9 / max_rate) if max_speed else 0
        published = 0
        for i, raw in enumerate(messages):
            if max_speed:
                due = t0_wall + i * period_ns
            else:
                due = t0_wall + int((raw.log_time - t0_bag) / rate)
            delay = due - time.monotonic_ns()
            if delay > 0:
                time.sleep(delay * 1e-9)
            if self._publish(raw.topic, raw.data, publish_timeout):
                published += 1
            else:
                self.undelivered[raw.topic] = self.undelivered.get(raw.topic, 0) + 1
            progress(i + 1, len(messages))
        return published

    def unconfirmed(self, timeout: float) -> list[str]:
        """Topics whose messages are not all acknowledged within ``timeout`` s (or cannot be).

        Only subscribers matched now count; a topic without any is unconfirmed.
        """
        deadline = time.monotonic() + timeout
        out = []
        for topic, publisher in self.publishers_by_topic.items():
            if not self.reliable[topic]:
                out.append(f'{topic} (best effort: no acknowledgements)')
            elif publisher.get_subscription_count() == 0:
                out.append(f'{topic} (no subscriber)')
            elif not publisher.wait_for_all_acked(Duration(
                    seconds=max(0.0, deadline - time.monotonic()))):
                out.append(f'{topic} (not acknowledged within {timeout:g} s)')
        return out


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
        count = node.play(messages, args.rate, args.max_speed, args.max_rate, progress,
                          args.publish_timeout)
        unconfirmed = node.unconfirmed(args.ack_timeout)
        lost = sum(node.undelivered.values())
        if lost or unconfirmed:
            print(f'replay: NOT confirmed: {count} of {len(messages)} messages published'
                  + (f' ({lost} never published: '
                     + ', '.join(f'{t} {n}' for t, n in node.undelivered.items()) + ')'
                     if lost else '')
                  + (f'; unconfirmed topics: {", ".join(unconfirmed)}' if unconfirmed else ''),
                  file=sys.stderr, flush=True)
            return 1
        print(f'replay: delivered {count} messages on {len(channels)} topics (acknowledged '
              f'by every matched subscriber)', flush=True)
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
