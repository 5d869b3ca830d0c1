"""The one way every segame node process runs: init, spin an executor, shut down cleanly on any stop.

SIGINT (Ctrl-C) and SIGTERM (what a supervisor or a test sends) only set a flag, which the spin loop
reads at least every SPIN_PERIOD. Nothing is raised into the middle of rclpy (an exception raised by a
signal handler can land inside the executor's own bookkeeping and leave it half-built or locked), and
rclpy's own handlers are off (they invalidate the context at once, while callbacks on the executor's
threads may still be publishing). The order at a stop is fixed: stop taking callbacks and wait for
those in flight (each bounded by its own deadline), then `destroy_node` (a camera driver sends Stop
and logs out), then shut rclpy down.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
SPIN_PERIOD = 0.1  # [s] longest wait between two looks at the stop flag
CALLBACK_DRAIN_TIMEOUT = 1.5  # [s] longest wait for callbacks in flight at a stop


def run_node(make_node: Callable[[], Node], threads: int = 4, args: list[str] | None = None) -> None:
    """Spin the node until SIGINT or SIGTERM; always destroy it and shut rclpy down."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda signum, frame: stop.set())
    node = None
    executor = MultiThreadedExecutor(num_threads=threads)
    try:
        node = make_node()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=CALLBACK_DRAIN_TIMEOUT)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
