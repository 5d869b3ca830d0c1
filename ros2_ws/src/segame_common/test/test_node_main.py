"""run_node stops cleanly on SIGINT and on SIGTERM: the node's destroy_node runs, the exit code is 0."""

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
    assert elapsed < 2.0, f"{elapsed:.2f} s to stop:\n{out}"
