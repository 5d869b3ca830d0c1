"""The one way every segame node process runs: init, spin an executor, shut down cleanly on any stop.

rclpy.init installs handlers for SIGINT and SIGTERM (what a supervisor or a test sends) that shut
the context down; spin() then raises ExternalShutdownException, or KeyboardInterrupt when the
signal lands in Python code first. Both end here the same way: the node's `destroy_node` runs (a
camera driver sends Stop and logs out), rclpy shuts down, and the process exits 0.
"""

from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node


def run_node(make_node: Callable[[], Node], threads: int = 4, args: list[str] | None = None) -> None:
    """Spin the node until SIGINT or SIGTERM; always destroy it and shut rclpy down."""
    rclpy.init(args=args)
    node = None
    executor = MultiThreadedExecutor(num_threads=threads)
    try:
        node = make_node()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
