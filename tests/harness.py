"""Helpers behind the fixtures in conftest.py (kept importable for test modules): the processes of
segame_testing.processes under the names the tests use, and the fake cameras' credentials."""

from __future__ import annotations

from pathlib import Path

from segame_testing.processes import NodeProcess, NodeProcesses, RosTestNode, executable  # noqa: F401

CAMERA_PASSWORD = "pw-Zq8#t1"  # of the fake cameras' credentials file (conftest.creds)


def start_fake_camera(processes: NodeProcesses, kind: str, creds: Path, *args: str) -> str:
    """Start fake_reolink / fake_onvif with a credentials file; return its base URL once it listens."""
    proc = processes.start("segame_sim", kind, "--credentials-file", str(creds), *args)
    return proc.wait_for_output(r"listening on (\S+)", timeout=20).group(1)
