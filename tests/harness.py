"""Helpers behind the fixtures in conftest.py (kept importable for test modules): the processes of
segame_testing.processes under the names the tests use, and the fake cameras' credentials."""

from __future__ import annotations

import importlib.util
import os
import random
import shutil
import sys
from pathlib import Path
from types import ModuleType

from segame_testing.processes import NodeProcess, NodeProcesses, RosTestNode, executable  # noqa: F401

CAMERA_PASSWORD = "pw-Zq8#t1"  # of the fake cameras' credentials file (conftest.creds)
SEGAME = [sys.executable, "-m", "segame_planner.cli"]
# the short trial's small frames (160x90 at 15 fps), no calibrated column
TRIAL_SMALL = ["--width", "160", "--height", "90", "--fps", "15", "--no-fit", "--quiet"]
BENCH_DIR = Path(__file__).resolve().parents[1] / "scripts" / "bench"


def load_bench(name: str) -> ModuleType:
    """scripts/bench/<name>.py as a module, for tests of a bench's own pieces (the benches are not a package)."""
    spec = importlib.util.spec_from_file_location(name, BENCH_DIR / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# Modules that share a session fixture worth computing once (a solve, the short trial), by fixture: under
# pytest-xdist (SEGAME_TEST_WORKERS=2 scripts/test) each set runs on one worker. test_bench_smoke asks for the
# short trial at run time (bench_trial.py resumes it); tests/test_suite_groups.py fails when a module that uses
# one is missing here.
SHARED_SESSION_FIXTURES = {
    "short_trial": ("tests/test_bench_smoke.py", "tests/test_trial_system.py"),
    "solved": ("tests/test_cli.py", "tests/test_planner_node.py", "tests/test_sim_on_plans.py"),
    "solution_doc": tuple(f"ros2_ws/src/segame_planner/test/{name}.py"
                          for name in ("test_export", "test_fuzz_inputs", "test_mounting")),
}


def ros_domain_id() -> int:
    """One ROS domain (1-100) per pytest process, chosen before rclpy initialises, so parallel runs never hear each
    other: under pytest-xdist the run's id draws one base and each worker takes the base plus its number, so two
    workers of one run never share a domain."""
    worker = os.environ.get("PYTEST_XDIST_WORKER")  # gw0, gw1, ... in a pytest-xdist worker
    if worker is None:
        return random.Random(os.getpid()).randint(1, 100)
    base = random.Random(os.environ.get("PYTEST_XDIST_TESTRUNUID", "")).randrange(100)
    return 1 + (base + int(worker.removeprefix("gw"))) % 100


def trial_folder(parent: Path, solution: Path) -> Path:
    """A fresh `segame trial --out` folder holding `solution` (the trial solves only when the folder has none)."""
    out = parent / "trial"
    out.mkdir()
    shutil.copy(solution, out / "solution.json")
    return out


def start_fake_camera(processes: NodeProcesses, kind: str, creds: Path, *args: str) -> str:
    """Start fake_reolink / fake_onvif with a credentials file; return its base URL once it listens."""
    proc = processes.start("segame_sim", kind, "--credentials-file", str(creds), *args)
    return proc.wait_for_output(r"listening on (\S+)", timeout=20).group(1)
