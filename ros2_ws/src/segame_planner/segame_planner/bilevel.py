"""Alternating best responses to a local Nash equilibrium (paper Alg. 1), with an honest stopping rule.

Update order (Gauss-Seidel, one round = attacker then defender):
    a^{k+1} = BR_A(d^k),   d^{k+1} = BR_D(a^{k+1})
Tracked per round: J_A^{k+1} = J(a^{k+1}, d^k) (the attacker's value against the placement it
answered) and J_D^{k+1} = J(a^{k+1}, d^{k+1}) (the defender's value against that path).

Stopping: the pair (a^k, d^k) is a first-order LNE when both residuals are below `tolerance`:
the attacker's KKT residual (multipliers fitted by NNLS on the active constraints) and the
defender's projected gradient along the boundaries, both of J at the current pair. A placement
that returns to an earlier one without converging is a limit cycle; a cycle or `max_rounds`
triggers a reinitialisation from a new random placement, up to `max_reinitializations`.
The returned pair is the first converged pair, else the placement with the highest attacker
best-response value seen (the defender's best known security level) with that response.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from .attacker import AttackerNlp, NlpResult, max_speed_violation, path_collisions
from .defender import DefenderNlp, defender_best_response, initial_placement, random_placement
from .grid_search import Grid, build_grid, grid_best_path
from .model import cumulative_hazard, detection_probability, sensor_constants
from .site import Site, SiteError

INITIALIZERS = ("grid", "stp_rrt", "straight")

CONVERGED = "converged"
LIMIT_CYCLE = "limit_cycle"
MAX_ROUNDS = "max_rounds"
SOLVER_FAILED = "solver_failed"
DESCENT_RHO_LIMIT = 10.0  # [1/m^2] a descent start whose proximal weight passes this sits at a kink of phi


@dataclass(frozen=True)
class SolverOptions:
    initializer: str = "grid"  # attacker start each round: grid (default), stp_rrt (paper), straight
    tolerance: float = 1e-4  # delta on both first-order residuals (2-norms) relative to J [1/m]
    max_rounds: int = 40  # K_max per (re)initialisation
    max_reinitializations: int = 8  # R_max (restarts 6-8 settled 11 of the 47 Monte Carlo sites that 5 left)
    ipopt_tolerance: float = 1e-9
    ipopt_max_iterations: int = 500
    scan_points: int = 1000  # per building perimeter, defender scan
    grid_cell: float = 0.0  # [m]; 0 = automatic (half a step's reach)
    cycle_tolerance: float = 1e-3  # placements closer than this are the same [m]
    stall_rounds: int = 4  # no new best residual for this many rounds = oscillation (limit cycle)
    proximal_start: float = 1e-5  # first proximal damping weight on oscillation [1/m^2]
    proximal_max: float = 1e-3  # beyond this an oscillating start counts as a limit cycle [1/m^2]
    seed: int = 0
    occlusion: bool | None = None  # None = as the site says
    exploitability: bool = True  # also solve the global attacker best response at the end
    rrt_iterations: int = 1500
    descent_rounds: int = 60  # > 0: after every start failed, one descent start (phi descent) of this many rounds
    robust_rounds: int = 0  # > 0: double-oracle robust placement after the LNE (robust.py), this many rounds


def parse_options(data: dict[str, Any] | None, base: SolverOptions | None = None) -> SolverOptions:
    """Options from a mapping (YAML / ROS parameters); unknown keys and bad values raise SiteError."""
    base = base or SolverOptions()
    data = dict(data or {})
    known = {f.name: f for f in fields(SolverOptions)}
    changes: dict[str, Any] = {}
    for key, value in data.items():
        where = f"options.{key}"
        if key not in known:
            raise SiteError(where, f"is not a solver option; known: {', '.join(sorted(known))}")
        current = getattr(base, key)
        if key == "initializer":
            if value not in INITIALIZERS:
                raise SiteError(where, f"must be one of {', '.join(INITIALIZERS)}, got {value!r}")
        elif key == "occlusion":
            if value is not None and not isinstance(value, bool):
                raise SiteError(where, f"must be true, false or null, got {value!r}")
        elif isinstance(current, bool):
            if not isinstance(value, bool):
                raise SiteError(where, f"must be true or false, got {value!r}")
        elif isinstance(current, int):
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise SiteError(where, f"must be a whole number >= 0, got {value!r}")
        elif isinstance(current, float):
            if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value) or value < 0:
                raise SiteError(where, f"must be a finite number >= 0, got {value!r}")
            value = float(value)
        changes[key] = value
    opts = replace(base, **changes)
    for key in ("tolerance", "ipopt_tolerance", "cycle_tolerance"):
        if getattr(opts, key) <= 0:
            raise SiteError(f"options.{key}", "must be > 0")
    if opts.stall_rounds < 2:
        raise SiteError("options.stall_rounds", "must be >= 2")
    if opts.max_rounds < 1:
        raise SiteError("options.max_rounds", "must be >= 1")
    if opts.scan_points < 16:
        raise SiteError("options.scan_points", "must be >= 16")
    return opts


@dataclass
class RoundRecord:
    restart: int
    round: int
    attacker_value: float  # J_A = J(a^k, d^{k-1}) [-]
    defender_value: float  # J_D = J(a^k, d^k) [-]
    attacker_residual: float  # [1/m]
    defender_residual: float  # [1/m]
    attacker_iterations: int
    defender_iterations: int
    attacker_seconds: float
    defender_seconds: float
    valid: bool = True  # both solvers succeeded and the path is feasible: the round may count as converged

    @property
    def relative_residual(self) -> float:
        """The stopping rule's number: max residual / J_D [1/m]."""
        return relative_residual(self.attacker_residual, self.defender_residual, self.defender_value)


@dataclass
class GameSolution:
    site: Site
    options: SolverOptions
    status: str
    status_text: str
    path: np.ndarray  # a* (N+1, 2) [m]
    positions: np.ndarray  # d* (M, 2) [m]
    hazard: float  # J(a*, d*) [-]
    detection_probability: float  # P_d(a*, d*) [-]
    attacker_residual: float
    defender_residual: float
    rounds: int
    reinitializations: int
    solve_seconds: float
    build_seconds: float
    initial_path: np.ndarray  # a^0
    initial_positions: np.ndarray  # d^0 of the first start
    history: list[RoundRecord] = field(default_factory=list)
    global_path: np.ndarray | None = None  # global attacker best response against d*
    global_detection_probability: float | None = None
    timings: dict[str, float] = field(default_factory=dict)
    limit_cycles: int = 0  # starts that ended in an oscillation or a revisited placement
    robust: Any = None  # robust.RobustResult when options.robust_rounds > 0

    @property
    def min_relative_residual(self) -> float:
        """Smallest stopping-rule residual of any valid round [1/m] (inf if none was valid).

        The run is deterministic, so with a looser tolerance delta it would have stopped at the first
        valid round below delta: it converges at delta exactly when this number is below delta.
        """
        return min((r.relative_residual for r in self.history if r.valid), default=math.inf)

    @property
    def exploitability(self) -> float | None:
        """P_d(a*, d*) - P_d(global BR, d*): how much better a global attacker does [-]."""
        if self.global_detection_probability is None:
            return None
        return self.detection_probability - self.global_detection_probability

    def robust_plan(self) -> GameSolution:
        """This solution with the robust placement and its global attacker path as the plan."""
        if self.robust is None:
            raise ValueError("no robust placement: solve with options.robust_rounds > 0")
        r = self.robust
        return replace(self, path=r.path, positions=r.positions, hazard=r.hazard,
                       detection_probability=r.detection_probability, global_path=r.path,
                       global_detection_probability=r.detection_probability,
                       status_text=f"{self.status_text}; robust placement ({r.rounds} double-oracle rounds)")


@dataclass
class PairEvaluation:
    hazard: float  # J [-]
    detection_probability: float  # P_d [-]
    attacker_residual: float  # [1/m]
    defender_residual: float  # [1/m]
    path_valid: bool  # within speed limit, outside buildings
    global_detection_probability: float | None = None  # global attacker vs the placement [-]

    @property
    def exploitability(self) -> float | None:
        if self.global_detection_probability is None:
            return None
        return self.detection_probability - self.global_detection_probability


ProgressCallback = Callable[[RoundRecord], None]


@dataclass
class PlayedRound:
    record: RoundRecord
    path: np.ndarray  # the attacker's answer (or the previous path if the answer was invalid) [m]
    positions: np.ndarray  # the defender's answer to that path [m]
    attacker: NlpResult
    defender: NlpResult
    attacker_ok: bool  # the attacker NLP succeeded with a valid path

    def converged(self, tolerance: float) -> bool:
        """The stopping rule: a valid round whose relative residual is below `tolerance`."""
        return self.record.valid and self.record.relative_residual < tolerance

    def best_security(self, best: tuple | None, answered: np.ndarray) -> tuple | None:
        """(J_A, path, placement) with the higher attacker value: this round's, if the answer is usable."""
        if self.attacker_ok and (best is None or self.record.attacker_value > best[0]):
            return (self.record.attacker_value, self.path.copy(), answered.copy())
        return best


def relative_residual(attacker_residual: float, defender_residual: float, hazard: float) -> float:
    """max of both residuals divided by J [1/m]: K, and so J and its gradients, scale with p0."""
    return max(attacker_residual, defender_residual) / max(hazard, 1e-12)


def straight_path(site: Site) -> np.ndarray:
    m = site.mission
    s = np.linspace(0.0, 1.0, m.steps + 1)[:, None]
    return m.start + s * (m.goal - m.start)


class GameSolver:
    """Holds the two NLPs of one site (built once) and runs the bilevel scheme."""

    def __init__(self, site: Site, options: SolverOptions | None = None) -> None:
        self.options = options or SolverOptions()
        if self.options.occlusion is not None:
            site = site.with_model(occlusion=self.options.occlusion)
        self.site = site
        t0 = time.perf_counter()
        o = self.options
        self.consts = sensor_constants(site)
        self.attacker = AttackerNlp(site, o.ipopt_tolerance, o.ipopt_max_iterations)
        self.defender = DefenderNlp(site, o.ipopt_tolerance, o.ipopt_max_iterations)
        self.grid: Grid = build_grid(site, o.grid_cell or None)
        self.build_seconds = time.perf_counter() - t0
        self.timings: dict[str, float] = {"build": self.build_seconds, "init": 0.0, "attacker": 0.0,
                                          "defender": 0.0, "residual": 0.0, "global": 0.0}

    # ------------------------------------------------------------ attacker
    def initial_attacker_path(self, positions: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        t0 = time.perf_counter()
        kind = self.options.initializer
        if kind == "grid":
            path, _ = grid_best_path(self.site, positions, self.grid, self.consts)
        elif kind == "stp_rrt":
            from .stp_rrt import stp_rrt_star

            path = stp_rrt_star(self.site, positions, rng, iterations=self.options.rrt_iterations)
        else:
            path = straight_path(self.site)
        self.timings["init"] += time.perf_counter() - t0
        return path

    def attacker_best_response(self, positions: np.ndarray, warm_path: np.ndarray | None,
                               rng: np.random.Generator, proximal_weight: float = 0.0) -> NlpResult:
        """NLP from the initialiser's path (first round) or from the previous path (warm start, local)."""
        start = self.initial_attacker_path(positions, rng) if warm_path is None else warm_path
        result = self.attacker.solve(positions, start, proximal_weight)
        self.timings["attacker"] += result.seconds
        return result

    def global_attacker(self, positions: np.ndarray) -> NlpResult:
        """Grid search + NLP from scratch: the near-global attacker best response."""
        t0 = time.perf_counter()
        path, _ = grid_best_path(self.site, positions, self.grid, self.consts)
        result = self.attacker.solve(positions, path)
        if not valid_path(result.solution, self.site):
            result.success = False
        self.timings["global"] += time.perf_counter() - t0
        return result

    def play_round(self, path: np.ndarray, positions: np.ndarray, rng: np.random.Generator, attacker_rho: float,
                   defender_rho: float, first_round: bool, restart: int, k: int, history: list[RoundRecord],
                   progress: ProgressCallback | None) -> PlayedRound:
        """One round: the attacker answers `positions`, the defender answers that path; recorded and reported.

        An invalid attacker answer is replaced by the previous path when that one was valid, so the
        defender always answers a feasible path (the round is then not `valid`).
        """
        site = self.site
        ra = self.attacker_best_response(positions, path, rng, attacker_rho)
        answer_valid = valid_path(ra.solution, site)
        a_new = ra.solution if answer_valid or not valid_path(path, site) else path
        j_a = cumulative_hazard(a_new, positions, site, self.consts)
        rd = self.defender_response(a_new, positions, first_round, defender_rho)
        j_d = cumulative_hazard(a_new, rd.solution, site, self.consts)
        res_a, res_d = self.residuals(a_new, rd.solution)
        attacker_ok = ra.success and answer_valid
        record = RoundRecord(restart, k, j_a, j_d, res_a, res_d, ra.iterations, rd.iterations, ra.seconds,
                             rd.seconds, valid=attacker_ok and rd.success)
        history.append(record)
        if progress:
            progress(record)
        return PlayedRound(record, a_new, rd.solution, ra, rd, attacker_ok)

    def descent(self, positions: np.ndarray, rng: np.random.Generator, restart: int, history: list[RoundRecord],
                progress: ProgressCallback | None):
        """The last start: a monotone descent of phi(a) = J(a, BR_D(a)), the hazard with the sensors adapting.

        Each round the attacker answers the current placement with a proximal weight rho and the
        defender answers exactly (its NLP from the current placement); the pair is kept only if
        phi fell, else rho grows x4 (a trust region on the attacker's step). phi cannot return to an
        earlier value, so this start cannot cycle; where phi is smooth its stationary points are
        equilibria (Danskin: grad phi = grad_a J at the defender's answer); it stops at a kink,
        where a sensor's best mount jumps, once rho exceeds 10 [1/m^2]. Returns ((a, d, record) if
        converged else None, rounds, best (J_A, a, d) seen with an undamped attacker answer or None).
        """
        o = self.options
        a = self.attacker_best_response(positions, None, rng).solution
        d = self.defender_response(a, positions, first_round=True).solution
        phi = cumulative_hazard(a, d, self.site, self.consts)
        rho, best = 0.0, None
        for k in range(1, o.descent_rounds + 1):
            rnd = self.play_round(a, d, rng, rho, 0.0, False, restart, k, history, progress)
            record = rnd.record
            if rho == 0.0:  # only an undamped answer measures the placement's security level
                best = rnd.best_security(best, d)
            if rnd.converged(o.tolerance):
                return (rnd.path.copy(), rnd.positions.copy(), record), k, best
            if record.valid and record.defender_value < phi:
                a, d, phi = rnd.path, rnd.positions, record.defender_value
                rho = 0.0 if rho <= o.proximal_start else rho / 2.0
            else:
                rho = o.proximal_start if rho == 0.0 else 4.0 * rho
                if rho > DESCENT_RHO_LIMIT:
                    return None, k, best
        return None, o.descent_rounds, best

    # ------------------------------------------------------------ game
    def residuals(self, path: np.ndarray, positions: np.ndarray) -> tuple[float, float]:
        t0 = time.perf_counter()
        r = self.attacker.residual(path, positions), self.defender.residual(path, positions)
        self.timings["residual"] += time.perf_counter() - t0
        return r

    def evaluate(self, path: np.ndarray, positions: np.ndarray, global_attacker: bool = True) -> PairEvaluation:
        """P_d, J and both residuals of a given pair; optionally the global attacker against the placement."""
        hazard = cumulative_hazard(path, positions, self.site, self.consts)
        res_a, res_d = self.residuals(path, positions)
        ev = PairEvaluation(hazard=hazard, detection_probability=detection_probability(hazard),
                            attacker_residual=res_a, defender_residual=res_d,
                            path_valid=valid_path(path, self.site))
        if global_attacker:
            g = self.global_attacker(positions)
            if g.success:
                ev.global_detection_probability = detection_probability(g.hazard)
        return ev

    def defender_response(self, path: np.ndarray, positions: np.ndarray, first_round: bool,
                          proximal_weight: float = 0.0) -> NlpResult:
        """First round: scan + NLP (global on the boundary). Later rounds: NLP from the current placement."""
        if first_round:
            result = defender_best_response(self.site, path, self.defender, self.options.scan_points)
        else:
            result = self.defender.solve(path, positions, proximal_weight)
            if not result.success:
                result = defender_best_response(self.site, path, self.defender, self.options.scan_points)
        self.timings["defender"] += result.seconds
        return result

    def solve(self, progress: ProgressCallback | None = None) -> GameSolution:
        t_start = time.perf_counter()
        o = self.options
        site = self.site
        rng = np.random.default_rng(o.seed)
        history: list[RoundRecord] = []
        best: tuple[float, np.ndarray, np.ndarray] | None = None  # (J_A, a, d): best security level seen
        converged: tuple[np.ndarray, np.ndarray, RoundRecord] | None = None
        status, status_text = MAX_ROUNDS, ""
        first_path = first_positions = None
        restarts_used = 0
        total_rounds = 0
        cycles = 0
        for restart in range(o.max_reinitializations + 1):
            restarts_used = restart
            d = initial_placement(site, rng) if restart == 0 else random_placement(site, rng)
            a = self.initial_attacker_path(d, rng)
            if first_path is None:
                first_path, first_positions = a.copy(), d.copy()
            seen = [d.copy()]
            residual_trace: list[float] = []
            rho = 0.0  # proximal damping weight [1/m^2], raised when the rounds oscillate
            first_round = True
            restart_status = MAX_ROUNDS
            for k in range(1, o.max_rounds + 1):
                total_rounds += 1
                rnd = self.play_round(a, d, rng, rho, rho, first_round, restart, k, history, progress)
                first_round = False
                if not rnd.attacker_ok:
                    status_text = f"attacker NLP: {rnd.attacker.status}"
                if not rnd.defender.success:
                    status_text = f"defender NLP: {rnd.defender.status}"
                best = rnd.best_security(best, d)
                record, a, d = rnd.record, rnd.path, rnd.positions
                if rnd.converged(o.tolerance):
                    converged = (a.copy(), d.copy(), record)
                    break
                if any(np.max(np.abs(d - old)) < o.cycle_tolerance for old in seen[:-1]):
                    restart_status = LIMIT_CYCLE
                    status_text = f"placement revisited at round {k} of start {restart}"
                    break
                residual_trace.append(record.relative_residual)
                w = o.stall_rounds
                if len(residual_trace) > w and min(residual_trace[-w:]) >= min(residual_trace[:-w]):
                    # no new best residual in w rounds: the pair oscillates instead of converging.
                    # First damp the best responses (proximal term, exact at a fixed point), then restart.
                    if rho < o.proximal_max:
                        rho = o.proximal_start if rho == 0.0 else 10.0 * rho
                        residual_trace = [min(residual_trace)]
                        continue
                    values = [r.defender_value for r in history[-w:]]
                    restart_status = LIMIT_CYCLE
                    status_text = (f"oscillation at round {k} of start {restart}: J_D in "
                                   f"[{min(values):.5f}, {max(values):.5f}], residual stuck at "
                                   f"{min(residual_trace):.2e}")
                    break
                seen.append(d.copy())
            if converged is not None:
                break
            cycles += restart_status == LIMIT_CYCLE
            status = restart_status
        if converged is None and o.descent_rounds > 0 and first_positions is not None:
            restarts_used += 1
            found, rounds_used, descent_best = self.descent(first_positions, rng, restarts_used, history, progress)
            total_rounds += rounds_used
            if descent_best is not None and (best is None or descent_best[0] > best[0]):
                best = descent_best
            if found is not None:
                converged = found
            else:
                cycles += 1
        if converged is not None:
            a, d, record = converged
            res_a, res_d = record.attacker_residual, record.defender_residual
            status, status_text = CONVERGED, f"converged in {total_rounds} rounds"
        elif best is not None:
            _, a, d = best
            res_a, res_d = self.residuals(a, d)
            status_text = status_text or f"no stationary pair within {o.max_rounds} rounds"
        else:
            status = SOLVER_FAILED
            status_text = status_text or "no valid attacker path found"
            res_a, res_d = self.residuals(a, d)
        hazard = cumulative_hazard(a, d, site, self.consts)
        solution = GameSolution(
            site=site, options=o, status=status, status_text=status_text, path=a, positions=d, hazard=hazard,
            detection_probability=detection_probability(hazard), attacker_residual=res_a,
            defender_residual=res_d, rounds=total_rounds, reinitializations=restarts_used,
            solve_seconds=0.0, build_seconds=self.build_seconds, initial_path=first_path,
            initial_positions=first_positions, history=history, limit_cycles=cycles,
        )
        if o.exploitability:
            g = self.global_attacker(d)
            if g.success:
                solution.global_path = g.solution
                solution.global_detection_probability = detection_probability(g.hazard)
                if o.robust_rounds > 0:
                    from .robust import robust_placement

                    solution.robust = robust_placement(self, d, a, g.solution, o.robust_rounds)
        solution.solve_seconds = time.perf_counter() - t_start + self.build_seconds
        solution.timings = dict(self.timings)
        return solution


def valid_path(path: np.ndarray, site: Site) -> bool:
    """Finite, within the speed limit (1e-6 relative slack) and never inside a building."""
    return (bool(np.all(np.isfinite(path))) and max_speed_violation(path, site) <= 1e-6 * site.mission.max_speed
            and not path_collisions(path, site))


def solve_game(site: Site, options: SolverOptions | None = None,
               progress: ProgressCallback | None = None) -> GameSolution:
    """Build the solvers for `site` and run the bilevel scheme once."""
    return GameSolver(site, options).solve(progress)
