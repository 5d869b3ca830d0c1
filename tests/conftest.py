"""Test harness: one ROS domain per test run, node executables as real processes, rclpy helpers.

Every node under test runs as its own process, started from the installed workspace
(the file `ros2 run <pkg> <exe>` would run), and is always stopped at teardown.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

import yaml  # noqa: E402
from harness import (  # noqa: E402
    CAMERA_PASSWORD,
    SEGAME,
    SHARED_SESSION_FIXTURES,
    TRIAL_SMALL,
    NodeProcesses,
    RosTestNode,
    executable,
    ros_domain_id,
    trial_folder,
)
from segame_testing.sites import short_trial_site_dict  # noqa: E402

# One ROS domain per pytest process (per pytest-xdist worker), before any rclpy context is made.
os.environ["ROS_DOMAIN_ID"] = str(ros_domain_id())
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config, log):
    """The `--dist loadfile` of SEGAME_TEST_WORKERS=2 scripts/test (each test module on one worker, so its module
    fixtures are computed once), with each set of SHARED_SESSION_FIXTURES modules as one module."""
    if config.getvalue("dist") != "loadfile":
        return None
    from xdist.scheduler import LoadFileScheduling

    shared = {module: name for name, modules in SHARED_SESSION_FIXTURES.items() for module in modules}

    class SharedFixtureScheduling(LoadFileScheduling):
        def _split_scope(self, nodeid: str) -> str:
            module = nodeid.split("::", 1)[0]
            return shared.get(module, module)

    return SharedFixtureScheduling(config, log)


def pytest_collection_modifyitems(config, items):
    """In a pytest-xdist worker: the system tests (tests/) first, so the longest modules start at once and the
    unit tests' many short ones even out the workers' ends (scripts/test keeps this order: --no-loadscope-reorder).
    The sort is stable: each module's tests stay together and in order."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        items.sort(key=lambda item: not item.nodeid.startswith("tests/"))


@pytest.fixture
def processes(tmp_path):
    """Start node executables as processes; all are stopped when the test ends, pass or fail."""
    procs = NodeProcesses(tmp_path)
    try:
        yield procs
    finally:
        procs.stop_all()


@pytest.fixture
def ros(request):
    """An rclpy context and node owned by the test process, spun on demand."""
    node = RosTestNode(f"test_{request.node.name}"[:60])
    try:
        yield node
    finally:
        node.close()


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture
def creds(tmp_path):
    """A 0600 credentials file for the fake cameras and the driver."""
    path = tmp_path / "camera.yaml"
    path.write_text(f"username: admin\npassword: '{CAMERA_PASSWORD}'\n")
    path.chmod(0o600)
    return path


@dataclass(frozen=True)
class Solved:
    """One `segame solve` run: its process (exit code, output) and the files it wrote."""
    proc: subprocess.CompletedProcess
    solution: Path
    plot: Path


@pytest.fixture(scope="session")
def solved(tmp_path_factory):
    """`solved(name)`: `segame solve NAME --seed 0 --out ... --plot ...` of a bundled site, run once per session
    and shared by the tests that only read what it printed and wrote."""
    runs: dict[str, Solved] = {}

    def solve(name: str) -> Solved:
        if name not in runs:
            folder = tmp_path_factory.mktemp(f"solve_{name}")
            solution, plot = folder / "solution.json", folder / "solution.png"
            proc = subprocess.run([str(executable("segame_planner", "segame")), "solve", name, "--seed", "0",
                                   "--out", str(solution), "--plot", str(plot)], capture_output=True, text=True,
                                  timeout=300)
            runs[name] = Solved(proc, solution, plot)
        return runs[name]

    return solve


@pytest.fixture(scope="session")
def short_trial_solved(tmp_path_factory) -> tuple[Path, Path]:
    """(the short trial's site file, its `segame solve` output), once per session."""
    folder = tmp_path_factory.mktemp("short_trial")
    site = folder / "short_trial.yaml"
    site.write_text(yaml.safe_dump(short_trial_site_dict()))
    solution = folder / "solution.json"
    proc = subprocess.run([*SEGAME, "solve", str(site), "--out", str(solution)], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0 and solution.exists(), proc.stderr[-2000:]
    return site, solution


@dataclass(frozen=True)
class ShortTrial:
    """One `segame trial` run of the short site: its process (exit code, output) and its --out folder."""
    proc: subprocess.CompletedProcess
    out: Path


@pytest.fixture(scope="session")
def short_trial(tmp_path_factory, short_trial_solved) -> ShortTrial:
    """`segame trial` of the short site, one flight per scenario at 160x90, each recorded (its bag), flown once per
    session: judged by tests/test_trial_system.py and resumed (nothing left to fly) by bench_trial.py's smoke run."""
    site, solution = short_trial_solved
    out = trial_folder(tmp_path_factory.mktemp("short_trial_run"), solution)
    argv = [*SEGAME, "trial", str(site), "--flights", "1", "--out", str(out), "--startup", "15",
            *TRIAL_SMALL]  # recorded by default
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONUNBUFFERED": "1"})
    return ShortTrial(proc, out)
