"""The nodes' main loop, written once (sim, controller and planner share it).

EventsExecutor spun with a timeout (its spin() without one busy-waits and ignores SIGTERM in
this rclpy build, see rclpy-notes), ``gc.freeze()`` after start-up (cuts the worst stalls),
and a clean shutdown on Ctrl-C or SIGTERM. A node that refuses its start-up parameters
(ValueError or an rclpy parameter exception from its constructor) ends the process with one
line on stderr and exit code 2.
"""
import gc
import sys
from typing import Callable

import rclpy
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

#: What a node constructor raises for start-up parameters it refuses.
STARTUP_REFUSALS = (ValueError, TypeError, InvalidParameterTypeException,
                    InvalidParameterValueException, ParameterException)


def spin_node(make_node: Callable[[], Node], args=None, name: str = 'node') -> int:
    """Create the node after rclpy.init, spin it until shutdown, clean up; the exit code.

    ``name`` (the executable) starts the one-line refusal: ``sim: invalid parameters: ...``.
    """
    rclpy.init(args=args)
    try:
        node = make_node()
    except STARTUP_REFUSALS as exc:
        print(f'{name}: invalid parameters: {exc}', file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return 2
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
    return 0
