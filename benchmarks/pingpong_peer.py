#!/usr/bin/env python3
"""Bare rclpy ping-pong peer: the baseline of benchmarks/graph_lockstep.py.

Same message types, QoS and executor as the graph's nodes (nav_msgs/Odometry out,
sensor_msgs/JointState back, interface.STREAM_QOS, EventsExecutor spun with a timeout,
gc.freeze() after start-up) but no simulation or control math: ``echo`` answers each
Odometry with a JointState carrying its stamp; ``drive`` sends the next Odometry only after
the reply to the previous one arrived (lockstep) and prints one JSON line per round of
``--steps`` round trips: {"steps": N, "seconds": wall}; with ``--rounds 0`` it runs one round
per line it reads on stdin (so a benchmark can alternate it with other measurements).
"""
import argparse
import gc
import json
import sys
import time

from nav_msgs.msg import Odometry
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState

from quad_sim import interface

PING = '/pingpong/state'
PONG = '/pingpong/thrust'


class Echo(Node):
    """Replies to every Odometry with a JointState stamped like it."""

    def __init__(self) -> None:
        super().__init__('pingpong_echo')
        self._pub = self.create_publisher(JointState, PONG, interface.STREAM_QOS)
        self.create_subscription(Odometry, PING, self._on_ping, interface.STREAM_QOS)

    def _on_ping(self, msg: Odometry) -> None:
        reply = JointState()
        reply.header.stamp = msg.header.stamp
        reply.name = list(interface.ROTOR_JOINTS)
        reply.effort = [msg.pose.pose.position.z, msg.pose.pose.position.x]
        self._pub.publish(reply)


class Drive(Node):
    """Sends Odometry k+1 after the reply to k; counts round trips."""

    def __init__(self) -> None:
        super().__init__('pingpong_drive')
        self._pub = self.create_publisher(Odometry, PING, interface.STREAM_QOS)
        self.create_subscription(JointState, PONG, self._on_pong, interface.STREAM_QOS)
        self._msg = Odometry()
        self.k = 0
        self.target = 0

    def send(self) -> None:
        """Publish ping k, stamped k ms."""
        stamp = self._msg.header.stamp
        ns = self.k * 1_000_000
        stamp.sec, stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        self._msg.pose.pose.position.z = float(self.k)
        self._pub.publish(self._msg)

    def _on_pong(self, msg: JointState) -> None:
        if msg.header.stamp.nanosec != (self.k * 1_000_000) % 1_000_000_000:
            return
        self.k += 1
        if self.k < self.target:
            self.send()


def main(argv: list[str] | None = None) -> int:
    """Run the ``echo`` or ``drive`` peer."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('role', choices=['echo', 'drive'])
    parser.add_argument('--steps', type=int, default=1000, help='round trips per round')
    parser.add_argument('--rounds', type=int, default=3,
                        help='rounds (drive); 0: one round per line read from stdin')
    args = parser.parse_args(argv)
    if args.steps < 1 or args.rounds < 0:
        parser.error('--steps must be >= 1 and --rounds >= 0')
    rclpy.init()
    node = Echo() if args.role == 'echo' else Drive()
    executor = EventsExecutor()
    executor.add_node(node)
    gc.collect()
    gc.freeze()
    try:
        if args.role == 'echo':
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
            return 0
        deadline = time.monotonic() + 30.0
        while node.count_subscribers(PING) < 1 or node.count_publishers(PONG) < 1:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                print('pingpong drive: no echo peer found', file=sys.stderr)
                return 1
        time.sleep(0.5)  # let the match complete both ways
        print('ready', flush=True)
        for _ in range(args.rounds) if args.rounds > 0 else iter(sys.stdin.readline, ''):
            node.k, node.target = 0, args.steps
            started = time.perf_counter()
            node.send()
            while node.k < node.target:
                executor.spin_once(timeout_sec=1.0)
            print(json.dumps({'steps': args.steps, 'seconds': time.perf_counter() - started}),
                  flush=True)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
