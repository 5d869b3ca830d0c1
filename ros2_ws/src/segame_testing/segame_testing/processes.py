"""Node executables as processes for the system tests and the live benches: each started from the installed
workspace (the file `ros2 run <pkg> <exe>` would run) through the facility supervisor, its output in a log
file, all stopped in reverse at the end; and an rclpy node of the test's own for its side of a DDS exchange."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

from segame_bringup.description import NodeSpec, StopDeadlines, install_prefix
from segame_bringup.supervisor import Facility


def process_gone(pid: int) -> bool:
    """No such process, or only its zombie left."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def wait_until(predicate: Callable[[], bool], timeout: float, poll: float = 0.05) -> bool:
    """Poll `predicate` until it holds or `timeout` [s] passes; its last value."""
    deadline = time.monotonic() + timeout
    while not predicate() and time.monotonic() < deadline:
        time.sleep(poll)
    return predicate()

def executable(package: str, name: str) -> Path:
    """Path of an installed node executable, exactly what `ros2 run package name` runs."""
    path = install_prefix() / package / "lib" / package / name
    if not path.exists():
        raise FileNotFoundError(f"{path} is not installed: run scripts/setup")
    return path


class NodeProcess:
    """One running executable, started by the facility supervisor (segame_bringup); output goes to a log file
    the test can wait on and read."""

    def __init__(self, facility: Facility, name: str) -> None:
        self.facility = facility
        self.name = name
        self.proc = facility.node(name)
        self.popen = self.proc.process
        self.argv = self.popen.args
        self.log_path = self.proc.log_path

    @property
    def output(self) -> str:
        return self.log_path.read_text(errors="replace")

    def wait_for_output(self, pattern: str, timeout: float = 30.0) -> re.Match:
        """Wait until a line matching `pattern` was printed; fail with the log if it never is."""
        deadline = time.monotonic() + timeout
        regex = re.compile(pattern)
        while time.monotonic() < deadline:
            match = regex.search(self.output)
            if match:
                return match
            if self.popen.poll() is not None:
                raise AssertionError(f"{self.argv[0]} exited ({self.popen.returncode}) before printing "
                                     f"{pattern!r}:\n{self.output}")
            time.sleep(0.05)
        raise AssertionError(f"{self.argv[0]} did not print {pattern!r} within {timeout} s:\n{self.output}")

    def running(self) -> bool:
        return self.popen.poll() is None

    def signal(self, name: str) -> None:
        """Send SIGINT or SIGTERM (by name) to the process group."""
        os.killpg(self.popen.pid, getattr(signal, name))

    def wait(self, timeout: float) -> int | None:
        """The exit code, or None if the process is still running after `timeout` seconds."""
        try:
            return self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, timeout: float = 10.0) -> int:
        """The supervisor's stop: SIGINT (the node's KeyboardInterrupt path) for `timeout` s, then SIGTERM, SIGKILL."""
        self.facility.stop_node(self.name, sigint_s=timeout)
        return self.popen.returncode


class NodeProcesses:
    """Nodes started one by one through the facility supervisor, all stopped (in reverse) at teardown."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.facility = Facility.empty(log_dir, install_prefix(),
                                       StopDeadlines(sigint_s=10.0, sigterm_s=3.0, sigkill_s=3.0))
        self.started: list[NodeProcess] = []

    def start(self, package: str, name: str, *args: str, params_file: Path | None = None,
              env: dict[str, str] | None = None, log_name: str | None = None) -> NodeProcess:
        executable(package, name)  # a clear message when it is not installed
        node = f"{log_name or name}-{len(self.started)}".replace("-", "_")
        self.facility.run(NodeSpec(name=node, package=package, executable=name, args=list(args),
                                   params_file=str(params_file or ""), env=env or {}))
        proc = NodeProcess(self.facility, node)
        self.started.append(proc)
        return proc

    def stop_all(self) -> None:
        self.facility.stop()


class RosTestNode:
    """An rclpy node in its own context, for the test process's side of a DDS exchange."""

    def __init__(self, name: str) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        safe = re.sub(r"[^A-Za-z0-9_]", "_", name)
        self.node = rclpy.create_node(safe, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 20.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def wait_for_node(self, name: str, timeout: float = 20.0) -> None:
        """Wait until a node named `name` is visible in the ROS graph."""
        found = self.spin_until(lambda: name in self.node.get_node_names(), timeout)
        if not found:
            raise AssertionError(f"node {name!r} did not appear within {timeout} s; "
                                 f"visible: {self.node.get_node_names()}")

    def collect(self, msg_type, topic: str, qos) -> list:
        """Subscribe and return the list that received messages are appended to."""
        received: list = []
        self.node.create_subscription(msg_type, topic, received.append, qos)
        return received

    def call(self, client, request, timeout: float = 60.0):
        if not client.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f"service {client.srv_name} not available within {timeout} s")
        future = client.call_async(request)
        if not self.spin_until(future.done, timeout):
            raise AssertionError(f"service {client.srv_name} did not answer within {timeout} s")
        return future.result()

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
