"""The 1 kHz nodes' main loop, written once (sim and controller share it).

EventsExecutor spun with a timeout (its spin() without one busy-waits and ignores SIGTERM in
this rclpy build, see rclpy-notes), ``gc.freeze()`` after start-up (cuts the worst stalls),
and a clean shutdown on Ctrl-C or SIGTERM.
"""
import gc
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node


def spin_1khz_node(make_node: Callable[[], Node], args=None) -> None:
    """Create the node after rclpy.init, spin it until shutdown, then clean up."""
    rclpy.init(args=args)
    node = make_node()
    executor = EventsExecutor()
    executor.add_node(node)
    gc.collect()
    gc.freeze()
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
