"""The facility supervisor (no ROS import): every node its own process, started in order, stopped in reverse.

Each node runs in its own session and process group (a node's children are signalled with it),
stdout and stderr to <log_dir>/<name>.log. A node dies with the supervisor: the kernel sends it SIGTERM (its
clean stop: a PTZ driver sends Stop first) when the supervisor's thread that started it ends, however it ends
(SIGKILL included), so a killed supervisor leaves no node behind (Linux's PR_SET_PDEATHSIG, set between fork and
exec; a node started by a thread that ends before the facility is stopped would be stopped with that thread, so
start and poll a facility from one long-lived thread). A node starts once every node it lists `after` is ready;
ready means every readiness condition of that node holds. Stop goes through the nodes in reverse
start order: SIGINT (a ROS node's clean shutdown: a PTZ driver sends Stop first), then SIGTERM,
then SIGKILL, each with its deadline.

A node with `cameras_parameter` gets that parameter set to <log_dir>/<name>.cameras.yaml (in a params
file the supervisor writes, never in argv) and is ready once it has written it. A `per_camera` template
becomes one node per camera of that file once it exists (segame_bringup/expansion.py), and again for
cameras that appear later; a node `after` a template waits for every one of its cameras' nodes.
`overrides` (node or template name -> {parameter: value}) go in one more params file per node, after
its own: a run's seed or frame size without editing the shipped files.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from segame_bringup.cameras import TemplateError, read_cameras_file
from segame_bringup.description import (
    CheckedDescription,
    DescriptionError,
    NodeSpec,
    ResolvedNode,
    StopDeadlines,
    load_description,
    resolve_node,
)
from segame_bringup.expansion import expand_template

POLL_S = 0.05
PR_SET_PDEATHSIG = 1  # prctl(2): the signal the calling process gets when its parent (thread) ends
PARENT_DEATH_SIGNAL = signal.SIGTERM
_prctl = ctypes.CDLL(None, use_errno=True).prctl  # resolved here: the forked child only calls it


def _dies_with(parent: int, nice: int = 0) -> Callable[[], None]:
    """The child's step between fork and exec: ask for PARENT_DEATH_SIGNAL when `parent` ends, and end at once
    if it has already ended (the child was reparented before it asked); then its `nice` increment."""
    def ask() -> None:
        _prctl(PR_SET_PDEATHSIG, int(PARENT_DEATH_SIGNAL), 0, 0, 0)
        if os.getppid() != parent:
            os.kill(os.getpid(), PARENT_DEATH_SIGNAL)
        if nice:
            os.nice(nice)
    return ask


class FacilityError(RuntimeError):
    """The facility cannot come up: a node died or was not ready in time (one line)."""


@dataclass
class NodeProcess:
    node: ResolvedNode
    state: str = "waiting"  # waiting | running | ready | exited | stopped | stuck; a template: waiting | expanded
    process: subprocess.Popen | None = None
    started_at: float = 0.0
    started_wall: float = 0.0  # a ready file older than this is an earlier run's
    returncode: int | None = None
    stopped_by: str = ""  # the signal that ended it on stop: SIGINT | SIGTERM | SIGKILL | "" (it had exited)
    log_path: Path | None = None
    template: str = ""  # the per_camera template this node was made from
    camera: str = ""  # and its camera
    children: list[str] = field(default_factory=list)  # a template's nodes, one per camera
    cameras_mtime: float = -1.0  # a template's cameras file as last expanded
    problem: str = ""  # a template whose cameras file cannot be used


class Facility:
    """Start with `with Facility.from_file(...) as f: f.wait_ready(timeout)`; leaving the block stops it all."""

    def __init__(
        self,
        description: CheckedDescription,
        log_dir: str | Path,
        ros_domain_id: int | None = None,
        env: dict[str, str] | None = None,
        overrides: Mapping[str, Mapping[str, Any]] | None = None,
    ) -> None:
        self.description = description
        self.log_dir = Path(log_dir).resolve()
        self.params_dir = self.log_dir / "params"
        self.ros_domain_id = ros_domain_id
        self.base_env = dict(os.environ if env is None else env)
        self.nodes = [NodeProcess(n) for n in description.nodes]
        self.overrides = _checked_overrides(overrides or {}, {n.name for n in description.nodes})
        self.start_order: list[str] = []
        self._events: list[str] = []

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        log_dir: str | Path,
        ros_domain_id: int | None = None,
        install: str | Path | None = None,
        overrides: Mapping[str, Mapping[str, Any]] | None = None,
    ) -> Facility:
        return cls(load_description(path, install), log_dir, ros_domain_id, overrides=overrides)

    @classmethod
    def empty(cls, log_dir: str | Path, install: str | Path, stop: StopDeadlines | None = None,
              workdir: str | Path = ".") -> Facility:
        """A facility of no described nodes, for programs that `run` nodes one by one (the system tests)."""
        description = CheckedDescription((), Path(workdir).resolve(), stop or StopDeadlines(), Path(install))
        return cls(description, log_dir)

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

    def node(self, name: str) -> NodeProcess:
        """The node named `name` (a camera's node once its template has expanded); KeyError if none."""
        for proc in self.nodes:
            if proc.node.name == name:
                return proc
        raise KeyError(name)

    def cameras_file(self, name: str) -> Path:
        """Where the node `name` (one with cameras_parameter) writes its cameras file."""
        return self.log_dir / f"{name}.cameras.yaml"

    def _is_done(self, proc: NodeProcess) -> bool:
        """Ready; for a template: expanded and each of its cameras' nodes ready."""
        if proc.node.is_template:
            return proc.state == "expanded" and all(self._by_name(c).state == "ready" for c in proc.children)
        return proc.state == "ready"

    # ---- start ----
    def _env(self, node: ResolvedNode) -> dict[str, str]:
        env = dict(self.base_env)
        env.setdefault("PYTHONUNBUFFERED", "1")  # a node's log lines as they happen, not at exit
        env.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "0")
        if self.ros_domain_id is not None:
            env["ROS_DOMAIN_ID"] = str(self.ros_domain_id)
        env.update(node.spec.env)
        return env

    def _more_params(self, proc: NodeProcess) -> tuple[Path, ...]:
        """The params file the supervisor writes for a node: its cameras file path and its overrides."""
        values = dict(self.overrides.get(proc.template, {}))
        values.update(self.overrides.get(proc.node.name, {}))
        if proc.node.spec.cameras_parameter:
            values[proc.node.spec.cameras_parameter] = str(self.cameras_file(proc.node.name))
        if not values:
            return ()
        path = self.params_dir / f"{proc.node.name}.supervisor.yaml"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(yaml.safe_dump({"/**": {"ros__parameters": _nested(values)}}, sort_keys=False))
        return (path,)

    def _start(self, proc: NodeProcess) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        proc.log_path = self.log_dir / f"{proc.node.name}.log"
        argv = proc.node.argv(self._more_params(proc))
        with open(proc.log_path, "ab") as log:
            proc.process = subprocess.Popen(
                argv,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                cwd=self.description.workdir,
                env=self._env(proc.node),
                start_new_session=True,
                preexec_fn=_dies_with(os.getpid(), proc.node.spec.nice),
            )
        proc.started_at = time.monotonic()
        proc.started_wall = time.time()
        self.start_order.append(proc.node.name)
        self._set(proc, "running", f"pid {proc.process.pid}, log {proc.log_path}")

    def _fresh(self, path: Path | None, proc: NodeProcess) -> bool:
        if path is None:
            return True
        try:
            return path.stat().st_mtime >= proc.started_wall - 1.0  # 1 s for coarse file-system clocks
        except OSError:
            return False

    def _is_ready(self, proc: NodeProcess) -> bool:
        if time.monotonic() - proc.started_at < proc.node.spec.ready.after_s:
            return False
        cameras = self.cameras_file(proc.node.name) if proc.node.spec.cameras_parameter else None
        return self._fresh(proc.node.ready_file, proc) and self._fresh(cameras, proc)

    def _template_source(self, proc: NodeProcess) -> Path | None:
        """A template's cameras file once it may be read: static, or once its writer is ready."""
        per_camera = proc.node.spec.per_camera
        if proc.node.cameras_file is not None:
            return proc.node.cameras_file
        return self.cameras_file(per_camera.of) if self._by_name(per_camera.of).state == "ready" else None

    def _expand(self, proc: NodeProcess) -> None:
        """Nodes for the cameras of the template's cameras file that have none yet."""
        path = self._template_source(proc)
        if path is None or proc.problem:
            return
        try:
            mtime = path.stat().st_mtime
            if mtime == proc.cameras_mtime:
                return
            cameras = read_cameras_file(path)
            have = {self._by_name(c).camera for c in proc.children}
            made = [(cam, expand_template(proc.node, cam, cameras, self.params_dir, self.log_dir))
                    for cam in sorted(cameras.cameras) if cam not in have]
        except (OSError, TemplateError) as exc:
            proc.problem = str(exc).splitlines()[0]
            self._set(proc, "failed", proc.problem)
            return
        proc.cameras_mtime = mtime
        at = self.nodes.index(self._by_name(proc.children[-1]) if proc.children else proc) + 1
        for offset, (camera, node) in enumerate(made):
            self.nodes.insert(at + offset, NodeProcess(node, template=proc.node.name, camera=camera))
            proc.children.append(node.name)
        if made or proc.state != "expanded":
            self._set(proc, "expanded", f"{len(proc.children)} cameras from {path}: {', '.join(proc.children)}")

    def poll(self) -> None:
        """One step: note exits, mark ready nodes, expand templates, start nodes whose `after` are all done."""
        for proc in list(self.nodes):
            if proc.node.is_template:
                self._expand(proc)
            elif proc.state in ("running", "ready") and proc.process.poll() is not None:
                proc.returncode = proc.process.returncode
                self._set(proc, "exited", f"code {proc.returncode}, log {proc.log_path}")
            elif proc.state == "running" and self._is_ready(proc):
                self._set(proc, "ready")
        for proc in self.nodes:
            if (not proc.node.is_template and proc.state == "waiting"
                    and all(self._is_done(self._by_name(d)) for d in proc.node.spec.after)):
                self._start(proc)

    def run(self, spec: NodeSpec) -> NodeProcess:
        """Start one more node now (its `after` is not waited for); DescriptionError when it cannot be run."""
        if any(p.node.name == spec.name for p in self.nodes):
            raise DescriptionError("name", f"{spec.name!r} is given twice")
        workdir = self.description.workdir
        node = resolve_node(len(self.nodes), spec, workdir, workdir, self.description.install)
        proc = NodeProcess(node)
        self.nodes.append(proc)
        self._start(proc)
        return proc

    def _check_start(self) -> None:
        now = time.monotonic()
        for proc in self.nodes:
            if proc.state == "exited":
                raise FacilityError(f"{proc.node.name} exited with code {proc.returncode} (log {proc.log_path})")
            if proc.problem:
                raise FacilityError(f"{proc.node.name}: {proc.problem}")
            if proc.state == "running" and now - proc.started_at > proc.node.spec.ready.timeout_s:
                raise FacilityError(
                    f"{proc.node.name} not ready after {proc.node.spec.ready.timeout_s:g} s (log {proc.log_path})"
                )

    def ready(self) -> bool:
        """One poll: True once every node is ready; FacilityError when one died or missed its own timeout.
        For a program with its own loop (one spinning rclpy while the facility comes up)."""
        self.poll()
        self._check_start()
        return all(self._is_done(p) for p in self.nodes)

    def wait_ready(self, timeout: float) -> None:
        """Until every node is ready; FacilityError when one dies, one misses its own timeout, or `timeout` ends."""
        deadline = time.monotonic() + timeout
        while True:
            if self.ready():
                return
            if time.monotonic() > deadline:
                waiting = [p.node.name for p in self.nodes if not self._is_done(p)]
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

    def _stop_one(self, proc: NodeProcess, sigint_s: float | None = None) -> None:
        if proc.process is None or proc.state in ("exited", "stopped"):
            return
        if proc.process.poll() is not None:
            proc.returncode = proc.process.returncode
            self._set(proc, "exited", f"code {proc.returncode}")
            return
        deadlines = self.description.stop
        for sig, wait_s in (
            (signal.SIGINT, deadlines.sigint_s if sigint_s is None else sigint_s),
            (signal.SIGTERM, deadlines.sigterm_s),
            (signal.SIGKILL, deadlines.sigkill_s),
        ):
            if self._signal_and_wait(proc, sig, wait_s):
                proc.stopped_by = sig.name
                proc.returncode = proc.process.returncode
                self._set(proc, "stopped", f"by {sig.name}, code {proc.returncode}")
                return
        self._set(proc, "stuck", f"pid {proc.process.pid} survived SIGKILL for {deadlines.sigkill_s:g} s")

    def stop_node(self, name: str, sigint_s: float | None = None) -> int | None:
        """Stop one node as `stop` would (`sigint_s` instead of the description's SIGINT wait); its exit code."""
        proc = self.node(name)
        self._stop_one(proc, sigint_s)
        return proc.returncode

    def stop(self) -> dict[str, str]:
        """Stop every started node in reverse start order; name -> the signal that ended it ('' had exited)."""
        for name in reversed(self.start_order):
            self._stop_one(self._by_name(name))
        return {n.node.name: n.stopped_by for n in self.nodes if n.process is not None}


def _nested(values: Mapping[str, Any]) -> dict[str, Any]:
    """{'solver.seed': 1} -> {'solver': {'seed': 1}}: a ROS 2 params file's nesting of dotted names."""
    out: dict[str, Any] = {}
    for name, value in values.items():
        *parents, leaf = name.split(".")
        level = out
        for part in parents:
            level = level.setdefault(part, {})
        level[leaf] = value
    return out


def _checked_overrides(overrides: Mapping[str, Mapping[str, Any]], names: set[str]) -> dict[str, dict[str, Any]]:
    out = {}
    for name, values in overrides.items():
        if name not in names:
            known = ", ".join(sorted(names))
            raise DescriptionError(f"overrides.{name}", f"is not a node of the description; known: {known}")
        for key, value in values.items():
            if not isinstance(value, (bool, int, float, str, list)):
                raise DescriptionError(f"overrides.{name}.{key}",
                                       f"must be a number, text, flag or list, got {type(value).__name__}")
        out[name] = dict(values)
    return out
