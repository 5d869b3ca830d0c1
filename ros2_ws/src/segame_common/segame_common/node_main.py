"""The one way every segame node process runs: init, spin an executor, shut down cleanly on any stop.

SIGINT (Ctrl-C) and SIGTERM (what a supervisor or a test sends) only set a flag, which the spin loop
reads at least every SPIN_PERIOD. Nothing is raised into the middle of rclpy (an exception raised by a
signal handler can land inside the executor's own bookkeeping and leave it half-built or locked), and
rclpy's own handlers are off (they invalidate the context at once, while callbacks on the executor's
threads may still be publishing). The order at a stop is fixed: stop taking callbacks and wait for
those in flight (each bounded by its own deadline, all by CALLBACK_DRAIN_TIMEOUT), then `destroy_node`
(a camera driver sends Stop and logs out), then shut the executor and rclpy down. The wait is done
here: rclpy 7.1.6's `Executor.shutdown(timeout_sec)` sets its shutdown flag and then tests it, so it
returns at once, destroys its guard condition under the callbacks still running, and leaves callbacks
handed to its threads to meet a destroyed node ("cannot use Destroyable", an exception never retrieved).

A node that cannot start from its configuration (a parameter out of its declared range or of the wrong
type, a value or a file its constructor refuses with a ValueError or OSError naming the field) gets one
line on stderr and exit code 2, not a traceback.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
SPIN_PERIOD = 0.1  # [s] longest wait between two looks at the stop flag
CALLBACK_DRAIN_TIMEOUT = 1.5  # [s] longest wait for callbacks in flight at a stop
CONFIGURATION_ERRORS = (ParameterException, ValueError, OSError)  # what a constructor raises for bad input
CONFIGURATION_EXIT_CODE = 2


def drain_callbacks(executor: MultiThreadedExecutor, timeout: float) -> bool:
    """Wait up to `timeout` [s] until every callback handed to the executor's threads has returned; whether
    all have. A callback's exception is printed as one line (it is retrieved, so rclpy does not print it
    again at garbage collection)."""
    deadline = time.monotonic() + timeout
    tasks = list(getattr(executor, "_futures", ()))  # the tasks MultiThreadedExecutor has submitted
    while any(not task.done() for task in tasks) and time.monotonic() < deadline:
        time.sleep(0.01)
    for task in tasks:
        if task.done() and task.exception() is not None:
            print(f"{os.path.basename(sys.argv[0]) or 'node'}: a callback failed while stopping: "
                  f"{type(task.exception()).__name__}: {task.exception()}", file=sys.stderr, flush=True)
    return all(task.done() for task in tasks)


def run_node(make_node: Callable[[], Node], threads: int = 4, args: list[str] | None = None) -> None:
    """Spin the node until SIGINT or SIGTERM; always destroy it and shut rclpy down."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda signum, frame: stop.set())
    node = None
    refused: str | None = None
    executor = MultiThreadedExecutor(num_threads=threads)
    try:
        try:
            node = make_node()
        except CONFIGURATION_ERRORS as exc:
            refused = " ".join(str(exc).split()) or type(exc).__name__
        if node is not None:
            executor.add_node(node)
        while node is not None and not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        drain_callbacks(executor, CALLBACK_DRAIN_TIMEOUT)
        if node is not None:
            node.destroy_node()
        executor.shutdown(timeout_sec=0.0)
        rclpy.try_shutdown()
    if refused is not None:
        print(f"{os.path.basename(sys.argv[0]) or 'node'}: cannot start: {refused}", file=sys.stderr, flush=True)
        raise SystemExit(CONFIGURATION_EXIT_CODE)
