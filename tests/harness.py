"""Helpers behind the fixtures in conftest.py (kept importable for test modules): the processes of
segame_testing.processes under the names the tests use, and the fake cameras' credentials."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from segame_testing.processes import NodeProcess, NodeProcesses, RosTestNode, executable  # noqa: F401

CAMERA_PASSWORD = "pw-Zq8#t1"  # of the fake cameras' credentials file (conftest.creds)
SEGAME = [sys.executable, "-m", "segame_planner.cli"]
# the short trial's small frames (160x90 at 15 fps), no calibrated column
TRIAL_SMALL = ["--width", "160", "--height", "90", "--fps", "15", "--no-fit", "--quiet"]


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
