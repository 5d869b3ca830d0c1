"""`planner` node: solves a site with the segame_planner library and publishes the plan, latched.

The solve runs on a worker thread; the executor keeps serving parameters, services and
diagnostics meanwhile. A plan (mounts, attacker path, nav path, summary, markers) is published
only when a solve yields a valid pair; a failed or invalid solve leaves the last plan in place
and reports why on /diagnostics.
"""

from __future__ import annotations

import os
import queue
import sys
import threading
import uuid
from concurrent.futures import Future
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from nav_msgs.msg import Path as NavPath
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter
from segame_common.bounded_load import LoadError, load_yaml
from segame_common.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher, diagnostic_status
from segame_common.node_main import run_node
from segame_common.qos import PLAN_QOS
from segame_msgs.msg import AttackerPath, SensorMountArray, SolutionSummary
from segame_msgs.srv import EvaluatePlacement, SolveSite
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from .bilevel import GameSolver
from .conversions import (
    attacker_path_message,
    markers_message,
    mounts_message,
    nav_path_message,
    path_from_message,
    positions_from_mounts,
    same_detection,
    site_for_mounts,
    summary_message,
)
from .entries import MissionGame, game_solver
from .model import site_schedules
from .options import SolverOptions, parse_options
from .records import SOLVER_FAILED, GameSolution
from .site import SiteError, bundled_site, load_site

MAX_OPTIONS_BYTES = 64 * 1024  # options_yaml of a solve request
SOLVER_THREAD = "solver"

NODE_PARAMETERS = (
    # name, default, description, range
    ("site_file", "", "site YAML to solve (docs/site-format.md); \"\" = the bundled case study", None),
    ("frame_id", "map", "frame of every published pose (REP 105)", None),
    ("schedule_epoch", 0.0, "UTC time [s] the pan schedules are phased from; 0 = the time the plan is published",
     (0.0, 1e10)),
    ("publish_markers", True, "publish RViz markers on /segame/plan/markers", None),
    ("publish_placement", "lne", "lne: the local Nash equilibrium; robust: the double-oracle placement and its "
     "global attacker path (needs solver.robust_rounds > 0)", None),
    ("diagnostics_period", 1.0, "period of /diagnostics status [s]", (0.05, 60.0)),
)
SOLVER_PARAMETERS = {
    # name: (description, range); defaults are SolverOptions' (occlusion: the site's own setting = false)
    "initializer": ("attacker start each round: grid | stp_rrt | straight", None),
    "tolerance": ("stationarity tolerance delta on both residuals divided by J [1/m]", (1e-12, 1.0)),
    "max_rounds": ("bilevel rounds per (re)initialisation K_max", (1, 1000)),
    "max_reinitializations": ("random restarts R_max", (0, 100)),
    "descent_rounds": ("rounds of the last-resort descent start after every start failed (0 = off)", (0, 1000)),
    "occlusion": ("buildings block line of sight (smooth term)", None),
    "seed": ("random seed of initial placements", (0, 2**31 - 1)),
    "exploitability": ("also solve the global attacker best response", None),
    "robust_rounds": ("double-oracle rounds for a placement robust to the global attacker (0 = off)", (0, 50)),
    "unconverged_robust_rounds": ("without a stationary pair: double-oracle rounds, whose placement is published "
                                  "when its security level is higher (0 = off)", (0, 50)),
    "deadline": ("wall-clock seconds for one solve (0 = none): past it the pair found so far is published", (0.0, 1e6)),
}


def solver_parameter_default(name: str) -> Any:
    """The ROS parameter's default: the library's (a ROS parameter cannot be None, so occlusion is false)."""
    value = getattr(SolverOptions(), name)
    return False if value is None else value


def _descriptor(description: str, rng) -> ParameterDescriptor:
    d = ParameterDescriptor(description=description)
    if rng is not None:
        lo, hi = rng
        if isinstance(lo, float):
            d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi)]
        else:
            d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
    return d


def _declare_checked(node: PlannerNode, name: str, default, descriptor: ParameterDescriptor) -> None:
    try:
        node.declare_parameter(name, default, descriptor)
    except (InvalidParameterValueException, rclpy.exceptions.InvalidParameterTypeException) as exc:
        message = f"parameter {name}: {exc}; fix it in the params file (default {default!r} used)"
        node.get_logger().error(message)
        node._config_errors.append(f"parameter {name} invalid")
        node.declare_parameter(name, default, descriptor, ignore_override=True)


class PlannerNode(Node):
    def __init__(self, **node_options) -> None:
        """`node_options` go to rclpy's Node (a test's own `context`)."""
        super().__init__("planner", **node_options)
        self._config_errors: list[str] = []
        default_site = ""
        try:
            default_site = str(bundled_site("case_study"))  # used when the parameter is ""
        except FileNotFoundError:
            pass
        self._default_site = default_site
        self._declare()
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._pub_mounts = self.create_publisher(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
        self._pub_path = self.create_publisher(AttackerPath, "/segame/plan/attacker_path", PLAN_QOS)
        self._pub_nav = self.create_publisher(NavPath, "/segame/plan/path", PLAN_QOS)
        self._pub_summary = self.create_publisher(SolutionSummary, "/segame/plan/summary", PLAN_QOS)
        self._pub_markers = self.create_publisher(MarkerArray, "/segame/plan/markers", PLAN_QOS)
        self._diagnostics = DiagnosticsPublisher(self)

        self._closing = threading.Event()  # set by destroy_node: a solve finishing later publishes nothing
        self._lock = threading.Lock()
        self._progress: queue.Queue = queue.Queue()
        self._pending: Future | None = None
        self._cancel_current = lambda: None  # stops the running solve
        # one solve request is answered once: a supersede (executor) and a solve's end (its thread) settle the
        # same future, and two solve requests (the services' group is reentrant) start one solve after the other
        self._solve_lock = threading.RLock()
        self._state, self._state_text = "idle", ""
        self._plan: tuple[GameSolution, str, float] | None = None
        self._solver: GameSolver | MissionGame | None = None
        self._plan_count = 0

        services = ReentrantCallbackGroup()
        self.create_service(SolveSite, "/segame/planner/solve", self._on_solve, callback_group=services)
        self.create_service(EvaluatePlacement, "/segame/planner/evaluate", self._on_evaluate,
                            callback_group=services)
        timers = MutuallyExclusiveCallbackGroup()
        self.create_timer(0.1, self._drain_progress, callback_group=timers)
        self.create_timer(float(self.get_parameter("diagnostics_period").value), self._publish_diagnostics,
                          callback_group=timers)
        if self._config_errors:
            self._set_state("failed", "; ".join(self._config_errors))
        else:
            self._start_solve(self._site_file(), None)

    # ---------------------------------------------------------------- parameters
    def _declare(self) -> None:
        """Every parameter; a params-file value out of its range or of the wrong type is reported once (an ERROR
        on /diagnostics, no solve) and its default is kept, so the node stays up for a corrected set."""
        for name, default, description, rng in NODE_PARAMETERS:
            _declare_checked(self, name, default, _descriptor(description, rng))
        for name, (description, rng) in SOLVER_PARAMETERS.items():
            _declare_checked(self, f"solver.{name}", solver_parameter_default(name), _descriptor(description, rng))

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """A runtime change is checked by the same schema as a solve request; refused with one line."""
        solver = self._options_from_parameters()
        for p in params:
            if p.name.startswith("solver."):
                solver[p.name.removeprefix("solver.")] = p.value
            elif p.name == "publish_placement" and p.value not in ("lne", "robust"):
                return SetParametersResult(successful=False, reason="publish_placement: must be lne or robust")
            elif p.name == "frame_id" and not str(p.value):
                return SetParametersResult(successful=False, reason="frame_id: must not be empty")
        try:
            parse_options(solver)
        except SiteError as exc:
            return SetParametersResult(successful=False, reason=str(exc).replace("options.", "solver.", 1))
        return SetParametersResult(successful=True)

    def _site_file(self) -> str:
        return str(self.get_parameter("site_file").value) or self._default_site

    def _options_from_parameters(self) -> dict:
        return {name: self.get_parameter(f"solver.{name}").value for name in SOLVER_PARAMETERS}

    # ---------------------------------------------------------------- solving
    def _set_state(self, state: str, text: str) -> None:
        with self._lock:
            self._state, self._state_text = state, text

    def _start_solve(self, site_file: str, options_yaml: str | None) -> Future:
        """Validate inputs now (errors are immediate), solve on the worker thread."""
        future: Future = Future()
        try:
            if not site_file:
                raise SiteError("site_file", "no site file given; set the site_file parameter")
            site = load_site(Path(site_file))
            raw = self._options_from_parameters()
            if options_yaml:
                extra = load_yaml(options_yaml, "options_yaml", MAX_OPTIONS_BYTES)
                if not isinstance(extra, dict):
                    raise SiteError("options_yaml", "must be a YAML mapping, e.g. '{occlusion: true}'")
                raw.update(extra)
            options = parse_options(raw)
        except (SiteError, LoadError) as exc:
            message = f"invalid input: {exc}"
        except Exception as exc:  # noqa: BLE001 - whatever a request holds, the node answers and stays up
            message = f"invalid input: {type(exc).__name__}: {str(exc)[:200]}"
        else:
            message = ""
        if message:
            self.get_logger().error(message)
            self._set_state("failed", message)
            future.set_result((False, message, None))
            return future
        self._set_state("solving", f"solving {site.name} ({Path(site_file).name})")
        self.get_logger().info(f"solving site {site.name!r} from {site_file} (initializer {options.initializer})")

        cancelled = threading.Event()
        built: list[GameSolver | MissionGame] = []  # this solve's solver, once built

        def cancel() -> None:
            cancelled.set()
            for solver in built:
                solver.cancelled = True

        def work():
            solver = game_solver(site, options)
            built.append(solver)
            if cancelled.is_set():  # cancelled while it was built: cancel() did not see it
                solver.cancelled = True
            sol = solver.solve(self._progress.put)
            return solver, sol

        with self._solve_lock:
            self._cancel_current, self._pending = cancel, future
        self._in_solver_thread(work, future)
        return future

    def _supersede(self) -> None:
        """Stop the running solve (it returns at its next round) and answer its request: superseded, no plan."""
        message = "superseded by a newer solve request; its plan is not published"
        with self._solve_lock:
            pending, cancel = self._pending, self._cancel_current
            if pending is None or pending.done():
                return
            cancel()
            pending.set_result((False, message, None))
        self.get_logger().warning(f"solve {message}")

    def _in_solver_thread(self, work, outer: Future) -> None:
        """Run `work` off the executor on a daemon thread: a stop (SIGINT/SIGTERM) does not wait for IPOPT."""
        inner: Future = Future()

        def target() -> None:
            try:
                inner.set_result(work())
            except Exception as exc:  # noqa: BLE001 - reported by _finish, never raised in this thread
                inner.set_exception(exc)

        inner.add_done_callback(lambda f: None if self._closing.is_set() else self._finish(f, outer))
        threading.Thread(target=target, name=SOLVER_THREAD, daemon=True).start()

    def _finish(self, inner: Future, outer: Future) -> None:
        with self._solve_lock:  # a supersede cannot answer `outer` while its plan is published
            if outer.done():  # superseded: a newer solve runs, this one's outcome is dropped
                return
            outer.set_result(self._outcome(inner))

    def _outcome(self, inner: Future) -> tuple[bool, str, GameSolution | None]:
        """(success, message, solution) of a finished solve; its plan published when it has one."""
        try:
            solver, sol = inner.result()
        except Exception as exc:  # noqa: BLE001 - a solver crash must not take the node down
            # a SiteError here is input only the solver can judge (a lattice cell, a goal walled off)
            if isinstance(exc, SiteError):
                message = f"invalid input: {exc}"
            else:
                message = f"solver error: {type(exc).__name__}: {exc}"
            self.get_logger().error(message)
            self._set_state("failed", message)
            return False, message, None
        if sol.status == SOLVER_FAILED:
            message = f"solve failed ({sol.status_text}); previous plan kept"
            self.get_logger().error(message)
            self._set_state("failed", message)
            return False, message, sol
        if self.get_parameter("publish_placement").value == "robust":
            if sol.robust is None:
                self.get_logger().warning("publish_placement is robust but solver.robust_rounds is 0: "
                                          "publishing the LNE placement")
            else:
                sol = sol.robust_plan()
        plan_id = self._publish_plan(sol, solver)
        g = sol.global_detection_probability
        self.get_logger().info(
            f"plan {plan_id}: {sol.status}, P_d = {sol.detection_probability:.4f}, J = {sol.hazard:.4f}, "
            f"global attacker P_d = {'n/a' if g is None else f'{g:.4f}'}, {sol.rounds} rounds, "
            f"{sol.solve_seconds:.2f} s")
        self._set_state("ready", f"plan {plan_id}: {sol.status}, P_d = {sol.detection_probability:.4f}")
        return True, f"plan {plan_id}: {sol.status_text}", sol

    def _publish_plan(self, sol: GameSolution, solver: GameSolver | MissionGame) -> str:
        """Record the plan (and the solver that evaluates against it) as current, then publish it: a client
        that sees a plan id on a topic can evaluate against that plan at once."""
        self._plan_count += 1
        plan_id = f"{sol.site.site_hash[:12]}-{self._plan_count}-{uuid.uuid4().hex[:6]}"
        now = self.get_clock().now().nanoseconds * 1e-9
        epoch = float(self.get_parameter("schedule_epoch").value) or float(int(now) + 1)
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=str(self.get_parameter("frame_id").value))
        with self._lock:
            self._plan, self._solver = (sol, plan_id, epoch), solver
        self._pub_mounts.publish(mounts_message(sol.site, sol.positions, epoch, header, plan_id))
        self._pub_path.publish(attacker_path_message(sol, epoch, header, plan_id))
        self._pub_nav.publish(nav_path_message(sol, epoch, header))
        self._pub_summary.publish(summary_message(sol, header, plan_id))
        if self.get_parameter("publish_markers").value:
            self._pub_markers.publish(markers_message(sol, epoch, header, now))
        return plan_id

    def _drain_progress(self) -> None:
        while True:
            try:
                r = self._progress.get_nowait()
            except queue.Empty:
                return
            self.get_logger().info(
                f"round {r.round} (start {r.restart}): J_A = {r.attacker_value:.5f}, J_D = {r.defender_value:.5f}, "
                f"residual = {max(r.attacker_residual, r.defender_residual):.2e}")

    # ---------------------------------------------------------------- services
    def _on_solve(self, request: SolveSite.Request, response: SolveSite.Response) -> SolveSite.Response:
        with self._solve_lock:  # two requests at once: the second supersedes the first, not both a third
            self._supersede()
            future = self._start_solve(request.site_file or self._site_file(), request.options_yaml or None)
        ok, message, sol = future.result()
        response.success = bool(ok)
        response.message = message
        if ok and sol is not None:
            with self._lock:
                plan_id = self._plan[1] if self._plan else ""
            response.summary = summary_message(sol, Header(frame_id=str(self.get_parameter("frame_id").value)),
                                               plan_id)
        return response

    def _on_evaluate(self, request: EvaluatePlacement.Request,
                     response: EvaluatePlacement.Response) -> EvaluatePlacement.Response:
        with self._lock:
            plan, solver = self._plan, self._solver
        if plan is None or solver is None:
            response.success = False
            response.message = "no site solved yet; wait for a plan or call /segame/planner/solve"
            return response
        try:
            positions = positions_from_mounts(solver.site, list(request.mounts))
            path = path_from_message(solver.site, request.path)
            described = site_for_mounts(solver.site, list(request.mounts), request.path, plan[2])
        except ValueError as exc:
            response.success = False
            response.message = str(exc)
            return response
        try:
            if not same_detection(described, solver.site):  # the mounts' own specs and schedules: that site's solver
                solver = game_solver(described, replace(solver.options, occlusion=described.model.occlusion))
            if described.schedules.optimise:  # the defender's placement carries the schedules the mounts give
                positions = np.hstack([positions, site_schedules(described)])
            ev = solver.evaluate(path, positions, global_attacker=False)
        except Exception as exc:  # noqa: BLE001 - a request must never take the node down
            response.success = False
            response.message = f"cannot evaluate this pair: {type(exc).__name__}: {str(exc)[:200]}"
            self.get_logger().error(response.message)
            return response
        response.success = True
        response.message = "" if ev.path_valid else "path violates the speed limit or enters a building"
        response.detection_probability = ev.detection_probability
        response.cumulative_hazard = ev.hazard
        response.attacker_residual = ev.attacker_residual
        response.defender_residual = ev.defender_residual
        return response

    # ---------------------------------------------------------------- diagnostics
    def _publish_diagnostics(self) -> None:
        with self._lock:
            state, text, plan = self._state, self._state_text, self._plan
        level = {"ready": OK, "solving": OK, "idle": WARN, "failed": ERROR}[state]
        values = {"state": state}
        if plan is not None:
            sol, plan_id, epoch = plan
            values.update(plan_id=plan_id, status=sol.status, detection_probability=f"{sol.detection_probability:.6f}",
                          schedule_epoch=f"{epoch:.3f}")
        self._diagnostics.publish(diagnostic_status("segame/planner", "planner", level, f"{state}: {text}", values))

    def destroy_node(self) -> None:
        self._closing.set()
        super().destroy_node()


def main(args=None) -> None:
    run_node(PlannerNode, threads=4, args=args)
    if any(t.name == SOLVER_THREAD and t.is_alive() for t in threading.enumerate()):
        # The node is destroyed and rclpy shut down; IPOPT is still inside a solve on its daemon thread, and
        # interpreter teardown under a running native solver aborts (SIGABRT). Nothing is left to clean up.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)


if __name__ == "__main__":
    main()

