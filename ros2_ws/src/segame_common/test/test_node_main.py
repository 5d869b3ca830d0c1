"""run_node stops cleanly on SIGINT and on SIGTERM: the node's destroy_node runs, the exit code is 0. A node
that cannot start from its configuration says why in one line and exits 2."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

NODE = textwrap.dedent("""
    import sys
    from rclpy.node import Node
    from segame_common.node_main import run_node

    class Probe(Node):
        def __init__(self):
            super().__init__("probe")
            self.create_timer(0.05, lambda: None)
            print("spinning", flush=True)

        def destroy_node(self):
            print("destroyed", flush=True)
            super().destroy_node()

    run_node(Probe, threads=2)
    print("returned", flush=True)
""")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_runs_destroy_node_and_exits_zero(sig):
    env = dict(os.environ, ROS_DOMAIN_ID=str(os.getpid() % 100 + 1))
    proc = subprocess.Popen([sys.executable, "-c", NODE], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env=env)
    try:
        assert proc.stdout.readline().strip() == "spinning"
        time.sleep(0.3)
        sent = time.monotonic()
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=10)
        elapsed = time.monotonic() - sent
    finally:
        proc.kill()
    assert proc.returncode == 0, out
    assert "destroyed" in out and "returned" in out and "Traceback" not in out, out
    assert elapsed < 5.0, f"{elapsed:.2f} s to stop:\n{out}"  # prompt; the slack is for a loaded host


REFUSING_NODE = textwrap.dedent("""
    import sys
    from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
    from rclpy.node import Node
    from segame_common.node_main import run_node

    class Picky(Node):
        def __init__(self):
            super().__init__("picky")
            self.declare_parameter("gain", 0.5, ParameterDescriptor(
                read_only=True, floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1.0)]))
            self.declare_parameter("mode", "a")
            if self.get_parameter("mode").value != "a":
                raise ValueError(f"mode: {self.get_parameter('mode').value!r} is not a")

    run_node(Picky, args=sys.argv)
""")


@pytest.mark.parametrize("override,named", [("gain:=1.5", "gain"), ("gain:=fast", "gain"), ("mode:=b", "mode")],
                         ids=["out of range", "wrong type", "refused by the node"])
def test_a_node_that_cannot_start_says_why_in_one_line(override, named):
    env = dict(os.environ, ROS_DOMAIN_ID=str(os.getpid() % 100 + 1))
    proc = subprocess.run([sys.executable, "-c", REFUSING_NODE, "--ros-args", "-p", override], capture_output=True,
                          text=True, env=env, timeout=20)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot start" in lines[0] and named in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout


SLOW_CALLBACK_NODE = textwrap.dedent("""
    import time
    from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
    from rclpy.node import Node
    from segame_common.node_main import run_node

    class Slow(Node):
        def __init__(self):
            super().__init__("slow")
            self.create_timer(0.05, self._slow, callback_group=MutuallyExclusiveCallbackGroup())
            self.create_timer(0.01, lambda: None, callback_group=MutuallyExclusiveCallbackGroup())
            self.announced = False

        def _slow(self):
            if not self.announced:
                print("in callback", flush=True)
                self.announced = True
            time.sleep(0.6)  # a camera exchange
            print("callback ended", flush=True)

        def destroy_node(self):
            print("destroyed", flush=True)
            super().destroy_node()

    run_node(Slow, threads=3)
""")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_stop_waits_for_the_callback_in_flight_before_destroying_the_node(sig):
    """The node is destroyed only once the callback running at the signal has returned, and no callback meets
    a destroyed node (rclpy would print "exception was never retrieved: cannot use Destroyable")."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(os.getpid() % 100 + 1))
    proc = subprocess.Popen([sys.executable, "-c", SLOW_CALLBACK_NODE], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env)
    try:
        assert proc.stdout.readline().strip() == "in callback"
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 0, out
    assert "destroyed" in out and out.rindex("callback ended") < out.index("destroyed"), out
    assert "never retrieved" not in out and "Traceback" not in out, out
