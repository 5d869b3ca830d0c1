"""The supervisor on small real processes from a test-only install tree (no ROS needed)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from segame_bringup.description import DescriptionError, load_description
from segame_bringup.supervisor import Facility, FacilityError

SLEEPER = f"""#!{sys.executable}
import os, signal, sys, time
def on_int(signum, frame):
    with open(os.environ["STOP_LOG"], "a") as f:
        f.write(os.environ["NODE"] + "\\n")
    sys.exit(0)
signal.signal(signal.SIGINT, on_int)
if os.environ.get("TOUCH"):
    time.sleep(0.3)
    open(os.environ["TOUCH"], "w").close()
print("args", sys.argv[1:], flush=True)
while True:
    time.sleep(0.05)
"""

STUBBORN = f"""#!{sys.executable}
import signal, time
signal.signal(signal.SIGINT, signal.SIG_IGN)
signal.signal(signal.SIGTERM, signal.SIG_IGN)
print("ignoring", flush=True)
while True:
    time.sleep(0.05)
"""

TERMINATED = f"""#!{sys.executable}
import os, signal, sys, time
def on_term(signum, frame):
    with open(os.environ["STOP_LOG"], "a") as f:
        f.write("SIGTERM\\n")
    sys.exit(0)
signal.signal(signal.SIGTERM, on_term)
print("handling SIGTERM", flush=True)
while True:
    time.sleep(0.05)
"""

DIES = f"""#!{sys.executable}
import sys
sys.exit(3)
"""


def _install(tmp_path: Path) -> Path:
    lib = tmp_path / "install" / "fakepkg" / "lib" / "fakepkg"
    lib.mkdir(parents=True)
    for name, text in (("sleeper", SLEEPER), ("stubborn", STUBBORN), ("dies", DIES), ("terminated", TERMINATED)):
        (lib / name).write_text(text)
        (lib / name).chmod(0o755)
    return tmp_path / "install"


def _describe(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "facility.yaml"
    path.write_text(body)
    return path


def _wait_for_line(log: Path, text: str, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists() and text in log.read_text():
            return
        time.sleep(0.05)
    raise AssertionError(f"{log} did not print {text!r} in {timeout:g} s")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_two_nodes_start_in_order_after_readiness_and_stop_in_reverse(tmp_path):
    install = _install(tmp_path)
    stop_log = tmp_path / "stops.txt"
    (tmp_path / "a.yaml").write_text("a:\n  ros__parameters: {}\n")
    path = _describe(
        tmp_path,
        f"""
nodes:
  - name: first
    package: fakepkg
    executable: sleeper
    params_file: a.yaml
    ros_args: ["-r", "__node:=first"]
    env: {{NODE: first, STOP_LOG: "{stop_log}", TOUCH: "{tmp_path / "first.ready"}"}}
    ready: {{file: first.ready, timeout_s: 10}}
  - name: second
    package: fakepkg
    executable: sleeper
    after: [first]
    env: {{NODE: second, STOP_LOG: "{stop_log}"}}
    ready: {{after_s: 0.2}}
""",
    )
    stale = tmp_path / "first.ready"
    stale.touch()
    os.utime(stale, (time.time() - 100, time.time() - 100))  # an earlier run's marker must not count
    with Facility.from_file(path, log_dir=tmp_path / "logs", ros_domain_id=77, install=install) as facility:
        facility.poll()
        assert facility.start_order == ["first"]  # second waits for first's fresh file
        facility.wait_ready(10.0)
        assert facility.start_order == ["first", "second"]
        assert sorted(facility.alive()) == ["first", "second"]
        pids = [p.process.pid for p in facility.nodes]
        assert all(os.getpgid(pid) == pid for pid in pids)  # each its own process group
        _wait_for_line(tmp_path / "logs" / "second.log", "args")  # its SIGINT handler is installed
    assert stop_log.read_text().split() == ["second", "first"]
    assert not any(_alive(pid) for pid in pids)
    log = (tmp_path / "logs" / "first.log").read_text()
    assert "--params-file" in log and str(tmp_path / "a.yaml") in log and "__node:=first" in log


def test_a_node_ignoring_sigint_and_sigterm_is_killed(tmp_path):
    install = _install(tmp_path)
    path = _describe(
        tmp_path,
        """
stop: {sigint_s: 0.5, sigterm_s: 0.5, sigkill_s: 2.0}
nodes:
  - {name: stubborn, package: fakepkg, executable: stubborn, ready: {after_s: 0.5}}
""",
    )
    facility = Facility.from_file(path, log_dir=tmp_path / "logs", install=install)
    with facility:
        facility.wait_ready(10.0)
        pid = facility.nodes[0].process.pid
        _wait_for_line(tmp_path / "logs" / "stubborn.log", "ignoring")
    assert "ignoring" in (tmp_path / "logs" / "stubborn.log").read_text()  # it had installed its handlers
    assert facility.nodes[0].stopped_by == "SIGKILL"
    assert facility.nodes[0].returncode == -9
    assert not _alive(pid)


def test_a_node_that_dies_is_reported(tmp_path):
    install = _install(tmp_path)
    path = _describe(
        tmp_path,
        """
nodes:
  - {name: broken, package: fakepkg, executable: dies, ready: {after_s: 2.0}}
  - {name: later, package: fakepkg, executable: sleeper, after: [broken]}
""",
    )
    with Facility.from_file(path, log_dir=tmp_path / "logs", install=install) as facility:
        with pytest.raises(FacilityError, match="broken exited with code 3"):
            facility.wait_ready(10.0)
        assert facility.dead() == {"broken": 3}
        assert facility.start_order == ["broken"]  # its dependant never started


def test_a_node_runs_at_its_nice_increment(tmp_path):
    """`nice` adds to the supervisor's niceness (the trial's per-camera nodes run below the sim's cameras)."""
    install = _install(tmp_path)
    path = _describe(tmp_path, """
nodes:
  - {name: plain, package: fakepkg, executable: sleeper}
  - {name: lower, package: fakepkg, executable: sleeper, nice: 4}
""")
    with Facility.from_file(path, log_dir=tmp_path / "logs", install=install) as facility:
        facility.wait_ready(10.0)
        pids = {n.node.name: n.process.pid for n in facility.nodes}
        niceness = {name: os.getpriority(os.PRIO_PROCESS, pid) for name, pid in pids.items()}
    assert niceness["lower"] - niceness["plain"] == 4, niceness
    assert niceness["plain"] == os.nice(0)


@pytest.mark.parametrize(
    ("body", "field", "words"),
    [
        ("nodes:\n  - {name: a, package: fakepkg, executable: sleeper, aftre: []}\n", "nodes[0].aftre", "after"),
        ("nodes:\n  - {name: a, package: fakepkg, executable: nosuch}\n", "nodes[0].executable", "nosuch"),
        (
            "nodes:\n  - {name: a, package: fakepkg, executable: sleeper, params_file: p.yaml}\n",
            "nodes[0].params_file",
            "does not exist",
        ),
        (
            "nodes:\n  - {name: a, package: fakepkg, executable: sleeper, after: [b]}\n"
            "  - {name: b, package: fakepkg, executable: sleeper}\n",
            "nodes[0].after[0]",
            "listed before",
        ),
        (
            "nodes:\n  - {name: a, package: fakepkg, executable: sleeper, env: {CAM_PASSWORD: x}}\n",
            "nodes[0].env",
            "credentials_file",
        ),
        (
            "nodes:\n  - {name: a, package: fakepkg, executable: sleeper, ready: {after_s: -1}}\n",
            "nodes[0].ready.after_s",
            ">=",
        ),
        ("nodes: []\n", "nodes", ""),
    ],
)
def test_schema_errors_are_one_line_naming_the_field(tmp_path, body, field, words):
    install = _install(tmp_path)
    with pytest.raises(DescriptionError) as err:
        load_description(_describe(tmp_path, body), install=install)
    message = str(err.value)
    assert "\n" not in message
    assert err.value.field == field, message
    assert words in message


CONFIG = Path(__file__).resolve().parents[1] / "config"


def test_the_shipped_sim_facility_resolves_against_the_install_tree():
    facility = load_description(CONFIG / "sim_facility.yaml")  # $SEGAME_INSTALL, from scripts/env.sh
    assert [node.name for node in facility.nodes] == ["planner", "sim", "ptz_${camera}", "detector_${camera}"]
    assert [node.is_template for node in facility.nodes] == [False, False, True, True]
    assert all(node.params_file.is_file() for node in facility.nodes)
    assert all(node.executable.is_file() for node in facility.nodes)


def _start_console_script(install: Path, description: Path, log_dir: Path) -> subprocess.Popen:
    """`segame_facility` (its module) on `description` against `install`, its stdout piped as text."""
    env = dict(os.environ, SEGAME_INSTALL=str(install))
    return subprocess.Popen([sys.executable, "-m", "segame_bringup.cli", str(description), "--log-dir", str(log_dir)],
                            stdout=subprocess.PIPE, text=True, env=env)


def test_the_console_script_prints_state_changes_and_stops_all_on_sigint(tmp_path):
    install = _install(tmp_path)
    stop_log = tmp_path / "stops.txt"
    path = _describe(tmp_path, f"""
nodes:
  - {{name: first, package: fakepkg, executable: sleeper, env: {{NODE: first, STOP_LOG: "{stop_log}"}},
     ready: {{after_s: 0.2}}}}
  - {{name: second, package: fakepkg, executable: sleeper, after: [first],
     env: {{NODE: second, STOP_LOG: "{stop_log}"}}, ready: {{after_s: 0.2}}}}
""")
    cli = _start_console_script(install, path, tmp_path / "logs")
    lines = []
    for line in cli.stdout:
        lines.append(line.strip())
        if line.startswith("second: ready"):
            break
    _wait_for_line(tmp_path / "logs" / "second.log", "args")  # both SIGINT handlers are installed
    cli.send_signal(signal.SIGINT)
    out, _ = cli.communicate(timeout=20)
    lines += out.splitlines()
    assert cli.returncode == 0, lines
    stopped = [line.split(":")[0] for line in lines if "stopped by SIGINT" in line]
    assert stopped == ["second", "first"], lines
    assert stop_log.read_text().split() == ["second", "first"]


def _running(pid: int) -> bool:
    """The process exists and is no zombie (an orphan's zombie waits for whoever reaps it)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False
    return state != "Z"


def test_no_node_outlives_a_supervisor_killed_by_sigkill(tmp_path):
    install = _install(tmp_path)
    stop_log = tmp_path / "stops.txt"
    path = _describe(tmp_path, f"""
nodes:
  - {{name: first, package: fakepkg, executable: sleeper, env: {{NODE: first, STOP_LOG: "{stop_log}"}},
     ready: {{after_s: 0.2}}}}
  - {{name: second, package: fakepkg, executable: terminated, after: [first], env: {{STOP_LOG: "{stop_log}"}},
     ready: {{after_s: 0.2}}}}
""")
    cli = _start_console_script(install, path, tmp_path / "logs")
    pids = []
    for line in cli.stdout:
        if ": running pid " in line:
            pids.append(int(line.split(": running pid ")[1].split(",")[0]))
        if line.startswith("second: ready"):
            break
    assert len(pids) == 2 and all(_running(pid) for pid in pids), pids
    _wait_for_line(tmp_path / "logs" / "second.log", "handling SIGTERM")  # past exec, its handler installed
    cli.kill()
    cli.wait(timeout=10)
    deadline = time.monotonic() + 10.0
    while any(_running(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    survivors = [pid for pid in pids if _running(pid)]
    for pid in survivors:
        os.kill(pid, signal.SIGKILL)
    assert not survivors, f"{survivors} of {pids} outlived the supervisor"
    assert stop_log.read_text().split() == ["SIGTERM"]  # a node's clean stop (a PTZ driver sends Stop on it)
