"""Alternating best responses to a local Nash equilibrium (paper Alg. 1), with an honest stopping rule.

Update order (Gauss-Seidel, one round = attacker then defender):
    a^{k+1} = BR_A(d^k),   d^{k+1} = BR_D(a^{k+1})
Tracked per round: J_A^{k+1} = J(a^{k+1}, d^k) (the attacker's value against the placement it
answered) and J_D^{k+1} = J(a^{k+1}, d^{k+1}) (the defender's value against that path).

Stopping (paper eq. 13, on first-order residuals that are honest at a constrained optimum): the
pair (a^k, d^k) is a first-order LNE when both residuals are below `tolerance` relative to J: the
attacker's KKT residual (multipliers fitted by NNLS on the active constraints) and the defender's
projected gradient along the boundaries. A placement that leaves and returns to an earlier one is a
limit cycle (one the defender stays at is not, and the attacker answers it undamped); a residual
that stops improving is damped by a proximal term, then counts as a limit cycle too. A cycle or
`max_rounds` triggers a reinitialisation from a new random placement, up to `max_reinitializations`,
and then one descent start (descent.py), which cannot cycle.
The returned pair is the first converged pair, with the global attacker's answer to its placement
(exploitability, never negative: the global value is the cheaper of that answer and a* itself).
Without a converged pair, each start's placement with the highest local attacker value is a
candidate; the one the global attacker does worst against returns with the global path, so the
reported P_d is that placement's security level.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from .attacker import AttackerNlp, NlpResult, max_speed_violation, path_collisions
from .defender import defender_best_response, initial_placement, make_defender_nlp, random_placement
from .grid_search import Grid, build_grid, grid_best_path
from .model import cumulative_hazard, detection_probability, sensor_constants
from .mounts import check_on_boundary
from .options import OCCLUDED_ROUND_BUDGET, SolverOptions
from .records import (
    CONVERGED,
    LIMIT_CYCLE,
    MAX_ROUNDS,
    SOLVER_FAILED,
    GameSolution,
    PairEvaluation,
    PlayedRound,
    ProgressCallback,
    RoundRecord,
    SecurityLevel,
    StartOutcome,
)
from .site import Site

LATTICE_ANSWERS_KEPT = 16  # placements whose lattice path GameSolver.lattice_answer remembers


@dataclass
class SolveRun:
    """The state one solve threads through its rounds: its random stream and its record."""

    rng: np.random.Generator
    progress: ProgressCallback | None = None
    history: list[RoundRecord] = field(default_factory=list)

    def record(self, record: RoundRecord) -> None:
        self.history.append(record)
        if self.progress:
            self.progress(record)


def straight_path(site: Site) -> np.ndarray:
    m = site.mission
    s = np.linspace(0.0, 1.0, m.steps + 1)[:, None]
    return m.start + s * (m.goal - m.start)


class GameSolver:
    """Holds the two NLPs of one site (built once) and runs the bilevel scheme."""

    def __init__(self, site: Site, options: SolverOptions | None = None, within: GameSolver | None = None) -> None:
        """`within`: the solve this one is part of (its fixed-sweep sub-solve): this one stops at that one's deadline
        and when that one is cancelled, not at a deadline of its own."""
        self.options = options or SolverOptions()
        self.within = within
        if self.options.occlusion is not None:
            site = site.with_model(occlusion=self.options.occlusion)
        self.site = site
        t0 = time.perf_counter()
        o = self.options
        self.consts = sensor_constants(site)
        self.attacker = AttackerNlp(site, o.ipopt_tolerance, o.ipopt_max_iterations,
                                    barrier_start=o.attacker_barrier_start)
        self.defender = make_defender_nlp(site, o.ipopt_tolerance, o.ipopt_max_iterations)
        self.grid: Grid = build_grid(site, o.grid_cell or None)
        self._lattice_answers: dict[bytes, tuple[np.ndarray, float]] = {}
        self.build_seconds = time.perf_counter() - t0
        self.timings: dict[str, float] = {"build": self.build_seconds, "init": 0.0, "attacker": 0.0,
                                          "defender": 0.0, "residual": 0.0, "global": 0.0}
        self.deadline = np.inf  # perf_counter time past which no round begins (options.deadline, set by solve)
        budget = self.options.round_budget
        self.round_budget = (OCCLUDED_ROUND_BUDGET if site.model.occlusion else 0) if budget is None else budget
        self.rounds_played = 0
        self.cancelled = False  # set from another thread (a newer request): the solve stops as at its deadline

    def past_deadline(self) -> bool:
        if self.within is not None and self.within.past_deadline():
            return True
        return self.cancelled or time.perf_counter() > self.deadline

    def out_of_rounds(self) -> bool:
        """The alternation's rounds over all starts reached the budget (options.round_budget)."""
        return 0 < self.round_budget <= self.rounds_played

    def no_new_round(self) -> bool:
        return self.past_deadline() or self.out_of_rounds()

    def stop_reason(self) -> str:
        if self.cancelled or (self.within is not None and self.within.cancelled):
            return "cancelled"
        if self.past_deadline():
            return f"deadline of {self.options.deadline:g} s passed"
        return f"round budget of {self.round_budget} spent"

    # ------------------------------------------------------------ attacker
    def initial_attacker_path(self, positions: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        t0 = time.perf_counter()
        kind = self.options.initializer
        if kind == "grid":
            path, _ = self.lattice_answer(positions)
        elif kind == "stp_rrt":
            from .stp_rrt import stp_rrt_star

            path = stp_rrt_star(self.site, positions, rng, iterations=self.options.rrt_iterations)
        else:
            path = straight_path(self.site)
        self.timings["init"] += time.perf_counter() - t0
        return path

    def lattice_answer(self, positions: np.ndarray) -> tuple[np.ndarray, float]:
        """The cheapest lattice path against `positions` and its J [-], remembered for the last few
        placements: the first start's placement is asked about again (its first path, then the global
        attacker of a study), and the search is deterministic, so a remembered answer is the answer."""
        key = np.ascontiguousarray(positions, dtype=float).tobytes()
        if key not in self._lattice_answers:
            if len(self._lattice_answers) >= LATTICE_ANSWERS_KEPT:
                del self._lattice_answers[next(iter(self._lattice_answers))]
            self._lattice_answers[key] = grid_best_path(self.site, positions, self.grid, self.consts)
        path, hazard = self._lattice_answers[key]
        return path.copy(), hazard

    def attacker_best_response(self, positions: np.ndarray, warm_path: np.ndarray | None,
                               rng: np.random.Generator, proximal_weight: float = 0.0) -> NlpResult:
        """NLP from the initialiser's path (first round) or from the previous path (warm start, local)."""
        start = self.initial_attacker_path(positions, rng) if warm_path is None else warm_path
        result = self.attacker.solve(positions, start, proximal_weight)
        self.timings["attacker"] += result.seconds
        return result

    def global_attacker(self, positions: np.ndarray, local_path: np.ndarray | None = None) -> NlpResult:
        """The global attacker best response: the lattice path (grid_search.py) polished by the NLP.

        The cheapest valid path of the polished one, the lattice path itself (the NLP keeps a smooth
        bound of the clearance, so near a corner its answer can cost more than the exact lattice path)
        and `local_path` (an answer found another way) is returned: the global value is never above a
        path the solver holds, and exploitability is never negative.
        """
        t0 = time.perf_counter()
        lattice, lattice_hazard = self.lattice_answer(positions)
        result = self.attacker.solve(positions, lattice)
        best = result.hazard if valid_path(result.solution, self.site) else np.inf
        for path, name, known in ((lattice, "lattice path", lattice_hazard), (local_path, "local path", None)):
            if path is not None and valid_path(path, self.site):
                hazard = known if known is not None else cumulative_hazard(path, positions, self.site, self.consts)
                if hazard < best:
                    best = hazard
                    result = NlpResult(path.copy(), hazard, True, f"{name} ({result.status} in the polish)",
                                       result.iterations, result.seconds)
        if not np.isfinite(best):
            result.success = False
        self.timings["global"] += time.perf_counter() - t0
        return result

    def play_round(self, run: SolveRun, path: np.ndarray, positions: np.ndarray, *, restart: int, round_index: int,
                   attacker_rho: float = 0.0, defender_rho: float = 0.0, first_round: bool = False) -> PlayedRound:
        """One round: the attacker answers `positions`, the defender answers that path; recorded and reported.

        An invalid attacker answer is replaced by the previous path when that one was valid, so the
        defender always answers a feasible path (the round is then not `valid`).
        """
        site = self.site
        self.rounds_played += 1
        ra = self.attacker_best_response(positions, path, run.rng, attacker_rho)
        answer_valid = valid_path(ra.solution, site)
        a_new = ra.solution if answer_valid or not valid_path(path, site) else path
        j_a = cumulative_hazard(a_new, positions, site, self.consts)
        rd = self.defender_response(a_new, positions, first_round, defender_rho)
        j_d = cumulative_hazard(a_new, rd.solution, site, self.consts)
        res_a, res_d = self.residuals(a_new, rd.solution)
        attacker_ok = ra.success and answer_valid
        record = RoundRecord(restart, round_index, j_a, j_d, res_a, res_d, ra.iterations, rd.iterations, ra.seconds,
                             rd.seconds, valid=attacker_ok and rd.success)
        run.record(record)
        return PlayedRound(record, a_new, positions, rd.solution, ra, rd, attacker_ok)

    def alternate(self, run: SolveRun, restart: int, path: np.ndarray, positions: np.ndarray,
                  scan_first: bool = True) -> StartOutcome:
        """One start of Alg. 1's inner loop from (a^0, d^0), until a stationary pair, a cycle or K_max rounds.
        `scan_first`: the first defender answer scans the boundary (a random start); False for a start that is
        already an equilibrium of a nearby game, which the rounds only move locally."""
        o = self.options
        seen = [positions.copy()]
        residual_trace: list[float] = []
        rho = 0.0  # proximal damping weight [1/m^2], raised when the rounds oscillate
        standing = False  # the defender's last answer left the placement where it was
        best: SecurityLevel | None = None
        text = ""
        for k in range(1, o.max_rounds + 1):
            if k > 1 and self.no_new_round():
                return StartOutcome(None, best, k - 1, MAX_ROUNDS,
                                    f"{self.stop_reason()} before round {k} of start {restart}", path, positions)
            # against a placement that stood still the attacker's damping only slows its answer (a proximal-point
            # iteration to its own best response): it answers undamped
            rnd = self.play_round(run, path, positions, restart=restart, round_index=k,
                                  attacker_rho=0.0 if standing else rho, defender_rho=rho,
                                  first_round=scan_first and k == 1)
            if not rnd.attacker_ok:
                text = f"attacker NLP: {rnd.attacker.status}"
            if not rnd.defender.success:
                text = f"defender NLP: {rnd.defender.status}"
            security = rnd.security()
            best = security.better(best) if security else best
            path, positions = rnd.path, rnd.positions
            if rnd.converged(o.tolerance):
                return StartOutcome(rnd, best, k, CONVERGED, text, path, positions)
            standing = bool(np.max(np.abs(positions - seen[-1])) < o.cycle_tolerance)
            if not standing:
                # a placement the defender left and came back to is a cycle; one it stays at is not: on the
                # polygon a mount held at a vertex (or by a rule) answers nearby paths with the same point,
                # and the attacker's answers to a placement that stands still still converge
                if any(np.max(np.abs(positions - old)) < o.cycle_tolerance for old in seen[:-1]):
                    return StartOutcome(None, best, k, LIMIT_CYCLE,
                                        f"placement revisited at round {k} of start {restart}", path, positions)
                seen.append(positions.copy())
            residual_trace.append(rnd.record.relative_residual)
            w = o.stall_rounds
            if len(residual_trace) > w and min(residual_trace[-w:]) >= min(residual_trace[:-w]):
                # no new best residual in w rounds: the pair oscillates instead of converging.
                # First damp the best responses (proximal term, exact at a fixed point), then restart.
                if rho >= o.proximal_max:
                    values = [r.defender_value for r in run.history[-w:]]
                    return StartOutcome(None, best, k, LIMIT_CYCLE,
                                        f"oscillation at round {k} of start {restart}: J_D in [{min(values):.5f}, "
                                        f"{max(values):.5f}], residual stuck at {min(residual_trace):.2e}",
                                        path, positions)
                rho = o.proximal_start if rho == 0.0 else 10.0 * rho
                residual_trace = [min(residual_trace)]
        return StartOutcome(None, best, o.max_rounds, MAX_ROUNDS, text, path, positions)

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
            g = self.global_attacker(positions, path)
            if g.success:
                ev.global_detection_probability = detection_probability(g.hazard)
        return ev

    def defender_response(self, path: np.ndarray, positions: np.ndarray, first_round: bool,
                          proximal_weight: float = 0.0) -> NlpResult:
        """First round: scan + NLP (global on the boundary). Later rounds: NLP from the current placement."""
        if first_round:
            result = defender_best_response(self.site, path, self.defender, self.options.scan_points, positions)
        else:
            result = self.defender.solve(path, positions, proximal_weight)
            if not result.success:
                result = defender_best_response(self.site, path, self.defender, self.options.scan_points, positions)
        self.timings["defender"] += result.seconds
        return result

    def solve(self, progress: ProgressCallback | None = None) -> GameSolution:
        """Alg. 1: starts until one converges (R_max + 1 of them), then the descent start; the pair and its record."""
        from .descent import descent_start

        t_start = time.perf_counter()
        o, site = self.options, self.site
        if self.within is None:
            self.deadline = t_start + o.deadline - self.build_seconds if o.deadline > 0 else np.inf
        self.rounds_played = 0
        run = SolveRun(np.random.default_rng(o.seed), progress)
        outcomes: list[StartOutcome] = []
        first: tuple[np.ndarray, np.ndarray] | None = None
        for restart in range(o.max_reinitializations + 1):
            d = initial_placement(site, run.rng) if restart == 0 else random_placement(site, run.rng)
            a = self.initial_attacker_path(d, run.rng)
            first = first or (a.copy(), d.copy())
            outcomes.append(self.alternate(run, restart, a, d))
            if outcomes[-1].converged is not None or self.no_new_round():
                break
        if outcomes[-1].converged is None and o.descent_rounds > 0 and not self.no_new_round():
            outcomes.append(descent_start(self, run, first[1], restart=len(outcomes)))
        solution = self.with_robust(self._solution(outcomes, first, run.history))
        solution.solve_seconds = time.perf_counter() - t_start + self.build_seconds
        solution.timings = dict(self.timings)
        return solution

    def with_robust(self, solution: GameSolution) -> GameSolution:
        """The double-oracle placement (robust.py) beside the solution when asked for; without a stationary pair,
        also by default, and then it is the returned placement when its security level is the higher."""
        o = self.options
        unsettled = solution.status != CONVERGED
        rounds = o.robust_rounds or (o.unconverged_robust_rounds if unsettled else 0)
        if rounds == 0 or solution.global_path is None or self.past_deadline():
            return solution
        from .robust import robust_placement

        start = (solution.positions, solution.path, solution.global_path)
        level = cumulative_hazard(solution.global_path, solution.positions, self.site, self.consts)
        for positions, path in self.fixed_schedule_starts():
            g = self.global_attacker(positions, path)
            if g.success and g.hazard > level:
                start, level = (positions, path, g.solution), g.hazard
        solution.robust = robust_placement(self, *start, rounds)
        level, robust = solution.detection_probability, solution.robust.detection_probability
        if not unsettled or robust <= level:
            return solution
        res_a, res_d = self.residuals(solution.robust.path, solution.robust.positions)
        return replace(solution.robust_plan(), attacker_residual=res_a, defender_residual=res_d,
                       status_text=f"{solution.status_text}; then the robust placement ({solution.robust.rounds} "
                                   f"double-oracle rounds, {solution.robust.stop}), whose security level P_d "
                                   f"{robust:.4f} is above {level:.4f}, with the global attacker's path against it")

    def fixed_schedule_starts(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """With the schedules the defender's (`schedules.optimise`): the game solved with the site's own sweeps (these
        options, within this solve's deadline), and its returned and robust placements with those sweeps projected
        onto the schedule limits at their mounts (schedules.initial_schedules), each with its attacker path. They are
        placements the joint defender may play, so its robust placement starts from the most secure of them and its
        own: a defender free to choose its sweeps never ends below the fixed sweeps kept to the same limits. Empty
        otherwise."""
        from .schedules import initial_schedules, optimised

        if not optimised(self.site) or self.past_deadline():
            return []
        fixed_site = replace(self.site, schedules=replace(self.site.schedules, optimise=False))
        fixed = GameSolver(fixed_site, self.options, within=self).solve()
        pairs = [(fixed.positions, fixed.path)] + ([] if fixed.robust is None else
                                                   [(fixed.robust.positions, fixed.robust.path)])
        return [(initial_schedules(self.site, positions), path) for positions, path in pairs]

    def _solution(self, outcomes: list[StartOutcome], first: tuple[np.ndarray, np.ndarray],
                  history: list[RoundRecord]) -> GameSolution:
        """The returned pair: the converged one with the global attacker's answer to its placement, or
        without a stationary pair, of each start's placement with the highest local attacker value, the
        one the global attacker does worst against, with that attacker's path: its P_d is a security level."""
        o = self.options
        rounds = sum(x.rounds for x in outcomes)
        done = outcomes[-1].converged
        if done is not None:
            g = self.global_attacker(done.positions, done.path) if o.exploitability else None
            return self._package(outcomes, first, history, CONVERGED, f"converged in {rounds} rounds", done.path,
                                 done.positions, done.record, g if g is not None and g.success else None)
        reason = next((x.text for x in reversed(outcomes) if x.text), "")
        text = reason or f"no stationary pair within {o.max_rounds} rounds"
        # the last alternation start names the status (a failed descent start does not change it)
        status = next(x.status for x in reversed(outcomes[:o.max_reinitializations + 1]))
        candidates = [x.best for x in outcomes if x.best is not None]
        if not candidates:
            return self._package(outcomes, first, history, SOLVER_FAILED, reason or "no valid attacker path found",
                                 outcomes[-1].path, outcomes[-1].positions, None, None)
        answers = [self.global_attacker(c.positions, c.path) for c in candidates] if o.exploitability else []
        levels = [x.hazard if x.success else -np.inf for x in answers]
        if not answers or not np.isfinite(max(levels)):  # no global attacker: the local one's highest value
            best = max(candidates, key=lambda c: c.value)
            return self._package(outcomes, first, history, status, text, best.path, best.positions, best.record, None)
        i = int(np.argmax(levels))
        returned = candidates[i].record
        text += (f"; returned: the placement answered in start {returned.restart} round {returned.round} (highest "
                 f"security level of {len(candidates)} candidates) with the global attacker's path against it")
        return self._package(outcomes, first, history, status, text, answers[i].solution, candidates[i].positions,
                             returned, answers[i])

    def _package(self, outcomes: list[StartOutcome], first: tuple[np.ndarray, np.ndarray], history: list[RoundRecord],
                 status: str, text: str, a: np.ndarray, d: np.ndarray, returned: RoundRecord | None,
                 global_answer: NlpResult | None) -> GameSolution:
        """The GameSolution of pair (a, d): residuals from the round when it converged, else evaluated."""
        if status == CONVERGED:
            res_a, res_d = returned.attacker_residual, returned.defender_residual
        else:
            res_a, res_d = self.residuals(a, d)
        check_on_boundary(self.site, d, "returned placement")
        check_on_boundary(self.site, first[1], "initial placement")
        hazard = cumulative_hazard(a, d, self.site, self.consts)
        g = global_answer
        return GameSolution(
            site=self.site, options=self.options, status=status, status_text=text, path=a, positions=d,
            hazard=hazard, detection_probability=detection_probability(hazard), attacker_residual=res_a,
            defender_residual=res_d, rounds=sum(x.rounds for x in outcomes), reinitializations=len(outcomes) - 1,
            solve_seconds=0.0, build_seconds=self.build_seconds, initial_path=first[0], initial_positions=first[1],
            history=history, returned_round=returned, limit_cycles=sum(x.status == LIMIT_CYCLE for x in outcomes),
            global_path=None if g is None else g.solution,
            global_detection_probability=None if g is None else detection_probability(g.hazard))


def valid_path(path: np.ndarray, site: Site) -> bool:
    """Finite, within the speed limit (1e-6 relative slack) and never inside a building."""
    return (bool(np.all(np.isfinite(path))) and max_speed_violation(path, site) <= 1e-6 * site.mission.max_speed
            and not path_collisions(path, site))


def solve_game(site: Site, options: SolverOptions | None = None,
               progress: ProgressCallback | None = None) -> GameSolution:
    """Build the solvers for `site` and run the bilevel scheme once."""
    return GameSolver(site, options).solve(progress)
