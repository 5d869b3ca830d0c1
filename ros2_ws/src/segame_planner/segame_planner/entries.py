"""Several missions: the intruder chooses its start and goal among the site's (`attacker.missions`).

The global attacker against a placement is the cheapest of its answers on every mission (each mission's lattice
search polished by its NLP, bilevel.GameSolver.global_attacker), so a placement's security level is its worst case
over the missions. The two modes:
- LNE: Alg. 1 on one mission, the attacker's best entry. It starts on the mission whose lattice path is the
  cheapest against the initial placement; when the global attacker's best mission against the equilibrium's
  placement is another one, that mission is solved next. It ends at the first equilibrium whose own mission is the
  global attacker's best entry against it (the intruder gains nothing by changing its entry), or after each mission
  was tried once, with the placement of the highest security level.
- Robust (options.robust_rounds, or no stationary pair): the double oracle of robust.py over every mission's paths:
  max_d min_i J(a_i, d) with the set seeded by every mission's answer to the LNE placement, and the oracle the
  cheapest mission's global answer.
A site of one mission is bilevel.GameSolver's, untouched (`game_solver`).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from .attacker import NlpResult
from .bilevel import GameSolver
from .defender import initial_placement
from .model import detection_probability
from .options import SolverOptions
from .records import CONVERGED, GameSolution, PairEvaluation, ProgressCallback
from .site import Site


def game_solver(site: Site, options: SolverOptions | None = None) -> GameSolver | MissionGame:
    """The solver of a site: bilevel.GameSolver for one mission, MissionGame for several."""
    return GameSolver(site, options) if len(site.missions) == 1 else MissionGame(site, options)


class MissionGame:
    """One GameSolver per mission (each its own attacker NLP and lattice), one deadline and cancel flag for all."""

    def __init__(self, site: Site, options: SolverOptions | None = None) -> None:
        self.options = options or SolverOptions()
        if self.options.occlusion is not None:
            site = site.with_model(occlusion=self.options.occlusion)
        self.site = site
        self.cancelled = False  # set from another thread (a newer request): every mission's solve stops
        self.deadline = np.inf
        # the robust stage runs here, over every mission, not within one mission's solve
        per_mission = replace(self.options, robust_rounds=0, unconverged_robust_rounds=0)
        self.solvers = [GameSolver(site.for_mission(i), per_mission, within=self) for i in range(len(site.missions))]
        self.build_seconds = sum(s.build_seconds for s in self.solvers)
        self._mission_of: dict[bytes, int] = {}  # the mission of each path the oracle answered with

    def past_deadline(self) -> bool:
        return self.cancelled or time.perf_counter() > self.deadline

    # ------------------------------------------------------------ the global attacker over the missions
    def mission_answers(self, positions: np.ndarray, path: np.ndarray | None = None,
                        path_mission: int | None = None) -> list[NlpResult]:
        """The global attacker's answer to `positions` on each mission; `path` (flying `path_mission`) is one answer
        that mission's attacker already holds."""
        answers = [solver.global_attacker(positions, path if i == path_mission else None)
                   for i, solver in enumerate(self.solvers)]
        for i, answer in enumerate(answers):
            self._mission_of[np.ascontiguousarray(answer.solution).tobytes()] = i
        return answers

    def global_attacker(self, positions: np.ndarray, local_path: np.ndarray | None = None) -> NlpResult:
        """The cheapest mission's global answer (the oracle robust.robust_placement asks)."""
        answers = self.mission_answers(positions, local_path, self.mission_of(local_path))
        return answers[cheapest(answers)]

    def mission_of(self, path: np.ndarray | None) -> int | None:
        """The mission a path flies: one the oracle answered with, else the first whose ends it joins (Mission.flies:
        its start, or a point of its entry; its goal, or a point of its region)."""
        if path is None:
            return None
        known = self._mission_of.get(np.ascontiguousarray(path).tobytes())
        if known is not None:
            return known
        for i, m in enumerate(self.site.missions):
            if m.flies(path):
                return i
        return None

    # ------------------------------------------------------------ the game
    def first_mission(self) -> int:
        """The mission whose lattice path is the cheapest against the first start's placement."""
        positions = initial_placement(self.site, np.random.default_rng(self.options.seed))
        return int(np.argmin([solver.lattice_answer(positions)[1] for solver in self.solvers]))

    def solve(self, progress: ProgressCallback | None = None) -> GameSolution:
        t_start = time.perf_counter()
        o = self.options
        self.deadline = t_start + o.deadline - self.build_seconds if o.deadline > 0 else np.inf
        tried: dict[int, tuple[GameSolution, list[NlpResult]]] = {}
        mission = self.first_mission()
        while mission not in tried:
            sol = self.solvers[mission].solve(progress)
            answers = self.mission_answers(sol.positions, sol.path, mission)
            tried[mission] = (sol, answers)
            if self.past_deadline():
                break
            mission = cheapest(answers)
        settled = [i for i, (_, answers) in tried.items() if cheapest(answers) == i]
        chosen = settled[0] if settled else max(tried, key=lambda i: min(a.hazard for a in tried[i][1]))
        solution = self._package(chosen, *tried[chosen], tried, bool(settled))
        solution = self.with_robust(solution, tried[chosen][1])
        solution.solve_seconds = time.perf_counter() - t_start + self.build_seconds
        return solution

    def _package(self, mission: int, sol: GameSolution, answers: list[NlpResult],
                 tried: dict[int, tuple[GameSolution, list[NlpResult]]], settled: bool) -> GameSolution:
        """Mission `mission`'s solution on the whole site, with the global attacker's cheapest mission's answer."""
        best = cheapest(answers)
        levels = tuple(detection_probability(a.hazard) for a in answers)
        why = ("the global attacker's best mission against its placement" if settled else
               f"no mission's equilibrium was the global attacker's best entry against it; of the {len(tried)} "
               "tried, the placement of the highest security level")
        text = (f"mission {mission} of {len(self.solvers)} ({why}; missions tried {sorted(tried)}): "
                f"{sol.status_text}; the global attacker takes mission {best}")
        g = answers[best]
        plan = {"path_mission": mission}
        if sol.status != CONVERGED and g.success:  # as bilevel without a stationary pair: P_d is a security level
            plan = {"path": g.solution, "path_mission": best, "hazard": g.hazard,
                    "detection_probability": detection_probability(g.hazard)}
        return replace(sol, site=self.site, status_text=text, attacker_mission=best,
                       mission_detection_probabilities=levels,
                       global_path=g.solution if g.success else None,
                       global_detection_probability=detection_probability(g.hazard) if g.success else None,
                       **plan,
                       rounds=sum(s.rounds for s, _ in tried.values()),
                       reinitializations=sum(s.reinitializations for s, _ in tried.values()),
                       build_seconds=self.build_seconds, timings=merged_timings([s for s, _ in tried.values()]))

    def with_robust(self, solution: GameSolution, answers: list[NlpResult]) -> GameSolution:
        """The double oracle over every mission (bilevel.GameSolver.with_robust's rule for when, and when its
        placement is returned)."""
        o = self.options
        unsettled = solution.status != CONVERGED
        rounds = o.robust_rounds or (o.unconverged_robust_rounds if unsettled else 0)
        if rounds == 0 or solution.global_path is None or self.past_deadline():
            return solution
        from .robust import robust_placement

        others = tuple(a.solution for i, a in enumerate(answers) if i != solution.attacker_mission and a.success)
        robust = robust_placement(self, solution.positions, solution.path, solution.global_path, rounds, others)
        final = self.mission_answers(robust.positions, robust.path, self.mission_of(robust.path))
        best = final[cheapest(final)]
        if best.hazard < robust.hazard:  # the oracle asked again finds a cheaper path: that is the level
            robust = replace(robust, path=best.solution, hazard=best.hazard,
                             detection_probability=detection_probability(best.hazard))
        robust = replace(robust, mission=cheapest(final),
                         mission_detection_probabilities=tuple(detection_probability(a.hazard) for a in final))
        solution.robust = robust
        level = solution.global_detection_probability
        if not unsettled or robust.detection_probability <= level:
            return solution
        sub = self.solvers[robust.mission]
        res_a, res_d = sub.residuals(robust.path, robust.positions)
        return replace(solution.robust_plan(), attacker_residual=res_a, defender_residual=res_d,
                       status_text=f"{solution.status_text}; then the robust placement ({robust.rounds} double-oracle "
                                   f"rounds over the missions), whose security level P_d "
                                   f"{robust.detection_probability:.4f} is above {level:.4f}, "
                                   "with the global attacker's path against it")

    def evaluate(self, path: np.ndarray, positions: np.ndarray, global_attacker: bool = True) -> PairEvaluation:
        """GameSolver.evaluate on the mission `path` flies (the first when it joins none), the global attacker over
        every mission."""
        mission = self.mission_of(path)
        ev = self.solvers[mission or 0].evaluate(path, positions, global_attacker=False)
        if global_attacker:
            g = self.global_attacker(positions, path if mission is not None else None)
            if g.success:
                ev.global_detection_probability = detection_probability(g.hazard)
        return ev


def cheapest(answers: list[NlpResult]) -> int:
    """The mission of the cheapest successful answer (the first on a tie)."""
    return int(np.argmin([a.hazard if a.success else np.inf for a in answers]))


def merged_timings(solutions: list[GameSolution]) -> dict[str, float]:
    out: dict[str, float] = {}
    for sol in solutions:
        for key, seconds in sol.timings.items():
            out[key] = out.get(key, 0.0) + seconds
    return out
