"""scripts/env.sh leaves every Python it starts one interpreter start, with the ROS libraries still found.

The ROS wheels' bootstrapper (a .pth of the venv) re-executes an interpreter whose environment lacks its mark,
to start it again with the ROS libraries on LD_LIBRARY_PATH. The shell that sourced env.sh must already hold
both: the mark, and every library directory the bootstrapper would add; rclpy's compiled core then loads in
a Python that never re-executed.
"""

import json
import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = """
import json, os
import ros_wheels_bootstrapper
from rclpy.impl.implementation_singleton import rclpy_implementation  # the compiled core: its libraries load
wanted = ros_wheels_bootstrapper.get_ros_paths().split(os.pathsep)
have = os.environ["LD_LIBRARY_PATH"].split(os.pathsep)
print(json.dumps({"missing": sorted(set(wanted) - set(have)), "core": rclpy_implementation.__name__}))
"""


def sourced(command: str) -> subprocess.CompletedProcess:
    """`command` in a bash with a bare environment that sourced env.sh (twice: a second source keeps it)."""
    script = f'source "{ROOT}/scripts/env.sh" && source "{ROOT}/scripts/env.sh" && {command}'
    env = {"HOME": os.environ.get("HOME", "/tmp"), "PATH": "/usr/bin:/bin"}
    return subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=120, env=env, check=False)


def test_the_shell_holds_the_bootstrappers_mark_before_python_starts():
    proc = sourced('printf "%s" "${_ROS_WHEELS_BOOTSTRAP_COMPLETE:-unset}"')
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "1"


def test_a_python_of_that_shell_finds_every_ros_library_directory():
    proc = sourced(f"python -c '{PROBE}'")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["missing"] == [], f"LD_LIBRARY_PATH lacks {report['missing']}"
    assert "rclpy" in report["core"]
