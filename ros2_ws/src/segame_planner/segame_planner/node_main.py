"""The one way every segame node process runs: init, spin a multi-threaded executor, clean shutdown."""

from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node


def run_node(make_node: Callable[[], Node], threads: int = 4, args=None) -> None:
    """Spin the node until Ctrl-C / SIGINT; always destroy it and shut rclpy down."""
    rclpy.init(args=args)
    node = make_node()
    executor = MultiThreadedExecutor(num_threads=threads)
    executor.add_node(node)
    try:
        executor.spin()
    except KeyboardInterrupt:
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
