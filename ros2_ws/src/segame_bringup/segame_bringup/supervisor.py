"""The facility supervisor (no ROS import): every node its own process, started in order, stopped in reverse.

Each node runs in its own session and process group (a node's children are signalled with it),
stdout and stderr to <log_dir>/<name>.log. A node starts once every node it lists `after` is ready;
ready means every readiness condition of that node holds. Stop goes through the nodes in reverse
start order: SIGINT (a ROS node's clean shutdown: a PTZ driver sends Stop first), then SIGTERM,
then SIGKILL, each with its deadline.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

from segame_bringup.description import CheckedDescription, ResolvedNode, load_description

POLL_S = 0.05


class FacilityError(RuntimeError):
    """The facility cannot come up: a node died or was not ready in time (one line)."""


@dataclass
class NodeProcess:
    node: ResolvedNode
    state: str = "waiting"  # waiting | running | ready | exited | stopped
    process: subprocess.Popen | None = None
    started_at: float = 0.0
    started_wall: float = 0.0  # a ready file older than this is an earlier run's
    returncode: int | None = None
    stopped_by: str = ""  # the signal that ended it on stop: SIGINT | SIGTERM | SIGKILL | "" (it had exited)
    log_path: Path | None = None
    changes: list[str] = field(default_factory=list)


class Facility:
    """Start with `with Facility.from_file(...) as f: f.wait_ready(timeout)`; leaving the block stops it all."""

    def __init__(
        self,
        description: CheckedDescription,
        log_dir: str | Path,
        ros_domain_id: int | None = None,
        env: dict[str, str] | None = None,
    ) -> None:
        self.description = description
        self.log_dir = Path(log_dir)
        self.ros_domain_id = ros_domain_id
        self.base_env = dict(os.environ if env is None else env)
        self.nodes = [NodeProcess(n) for n in description.nodes]
        self.start_order: list[str] = []
        self._events: list[str] = []

    @classmethod
    def from_file(
        cls, path: str | Path, log_dir: str | Path, ros_domain_id: int | None = None, install: str | Path | None = None
    ) -> Facility:
        return cls(load_description(path, install), log_dir, ros_domain_id)

    def __enter__(self) -> Facility:
        self.poll()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ---- state ----
    def _by_name(self, name: str) -> NodeProcess:
        return next(n for n in self.nodes if n.node.name == name)

    def _set(self, proc: NodeProcess, state: str, detail: str = "") -> None:
        proc.state = state
        self._events.append(f"{proc.node.name}: {state}{' ' + detail if detail else ''}")

    def events(self) -> list[str]:
        """State changes since the last call, one line each (`name: state detail`)."""
        out, self._events = self._events, []
        return out

    def alive(self) -> list[str]:
        """Names of the nodes whose process is running."""
        return [n.node.name for n in self.nodes if n.process is not None and n.process.poll() is None]

    def dead(self) -> dict[str, int]:
        """Nodes that exited on their own (not stopped): name -> exit code (negative: the signal)."""
        return {n.node.name: n.returncode for n in self.nodes if n.state == "exited"}

    # ---- start ----
    def _env(self, node: ResolvedNode) -> dict[str, str]:
        env = dict(self.base_env)
        if self.ros_domain_id is not None:
            env["ROS_DOMAIN_ID"] = str(self.ros_domain_id)
        env.update(node.spec.env)
        return env

    def _start(self, proc: NodeProcess) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        proc.log_path = self.log_dir / f"{proc.node.name}.log"
        with open(proc.log_path, "ab") as log:
            proc.process = subprocess.Popen(
                proc.node.argv(),
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                cwd=self.description.workdir,
                env=self._env(proc.node),
                start_new_session=True,
            )
        proc.started_at = time.monotonic()
        proc.started_wall = time.time()
        self.start_order.append(proc.node.name)
        self._set(proc, "running", f"pid {proc.process.pid}, log {proc.log_path}")

    def _is_ready(self, proc: NodeProcess) -> bool:
        ready = proc.node.spec.ready
        if time.monotonic() - proc.started_at < ready.after_s:
            return False
        ready_file = proc.node.ready_file
        if ready_file is None:
            return True
        try:
            return ready_file.stat().st_mtime >= proc.started_wall - 1.0  # 1 s for coarse file-system clocks
        except OSError:
            return False

    def poll(self) -> None:
        """One step: note exits, mark ready nodes, start nodes whose `after` nodes are all ready."""
        for proc in self.nodes:
            if proc.state in ("running", "ready") and proc.process.poll() is not None:
                proc.returncode = proc.process.returncode
                self._set(proc, "exited", f"code {proc.returncode}, log {proc.log_path}")
            elif proc.state == "running" and self._is_ready(proc):
                self._set(proc, "ready")
        for proc in self.nodes:
            if proc.state == "waiting" and all(self._by_name(d).state == "ready" for d in proc.node.spec.after):
                self._start(proc)

    def _check_start(self) -> None:
        now = time.monotonic()
        for proc in self.nodes:
            if proc.state == "exited":
                raise FacilityError(f"{proc.node.name} exited with code {proc.returncode} (log {proc.log_path})")
            if proc.state == "running" and now - proc.started_at > proc.node.spec.ready.timeout_s:
                raise FacilityError(
                    f"{proc.node.name} not ready after {proc.node.spec.ready.timeout_s:g} s (log {proc.log_path})"
                )

    def wait_ready(self, timeout: float) -> None:
        """Until every node is ready; FacilityError when one dies, one misses its own timeout, or `timeout` ends."""
        deadline = time.monotonic() + timeout
        while True:
            self.poll()
            self._check_start()
            if all(p.state == "ready" for p in self.nodes):
                return
            if time.monotonic() > deadline:
                waiting = [p.node.name for p in self.nodes if p.state != "ready"]
                raise FacilityError(f"not ready after {timeout:g} s: {', '.join(waiting)}")
            time.sleep(POLL_S)

    # ---- stop ----
    def _signal_and_wait(self, proc: NodeProcess, sig: signal.Signals, wait_s: float) -> bool:
        try:
            os.killpg(proc.process.pid, sig)
        except ProcessLookupError:
            pass  # the group is gone already
        try:
            proc.process.wait(timeout=wait_s)
            return True
        except subprocess.TimeoutExpired:
            return False

    def _stop_one(self, proc: NodeProcess) -> None:
        if proc.process is None or proc.state in ("exited", "stopped"):
            return
        if proc.process.poll() is not None:
            proc.returncode = proc.process.returncode
            self._set(proc, "exited", f"code {proc.returncode}")
            return
        deadlines = self.description.stop
        for sig, wait_s in (
            (signal.SIGINT, deadlines.sigint_s),
            (signal.SIGTERM, deadlines.sigterm_s),
            (signal.SIGKILL, deadlines.sigkill_s),
        ):
            if self._signal_and_wait(proc, sig, wait_s):
                proc.stopped_by = sig.name
                proc.returncode = proc.process.returncode
                self._set(proc, "stopped", f"by {sig.name}, code {proc.returncode}")
                return
        self._set(proc, "stuck", f"pid {proc.process.pid} survived SIGKILL for {deadlines.sigkill_s:g} s")

    def stop(self) -> dict[str, str]:
        """Stop every started node in reverse start order; name -> the signal that ended it ('' had exited)."""
        for name in reversed(self.start_order):
            self._stop_one(self._by_name(name))
        return {n.node.name: n.stopped_by for n in self.nodes if n.process is not None}
