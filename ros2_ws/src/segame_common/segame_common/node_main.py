"""The one way every segame node process runs: init, spin an executor, shut down cleanly on any stop.

SIGINT (Ctrl-C) and SIGTERM (what a supervisor or a test sends) both become KeyboardInterrupt in the
main thread; rclpy's own handlers are off, because they invalidate the context at once, while
callbacks on the executor's threads may still be publishing (a use-after-free crash at exit). Here
the order is fixed: stop taking callbacks and wait for those in flight (each bounded by its own
deadline), then `destroy_node` (a camera driver sends Stop and logs out), then shut rclpy down.
"""

from __future__ import annotations

import signal
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
CALLBACK_DRAIN_TIMEOUT = 1.5  # [s] longest wait for callbacks in flight at a stop


def _stop(signum: int, frame) -> None:  # noqa: ARG001 - signal handler signature
    for sig in STOP_SIGNALS:  # one stop is enough: a second signal must not interrupt the cleanup
        signal.signal(sig, signal.SIG_IGN)
    raise KeyboardInterrupt


def run_node(make_node: Callable[[], Node], threads: int = 4, args: list[str] | None = None) -> None:
    """Spin the node until SIGINT or SIGTERM; always destroy it and shut rclpy down."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in STOP_SIGNALS:
        signal.signal(sig, _stop)
    node = None
    executor = MultiThreadedExecutor(num_threads=threads)
    try:
        node = make_node()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=CALLBACK_DRAIN_TIMEOUT)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
