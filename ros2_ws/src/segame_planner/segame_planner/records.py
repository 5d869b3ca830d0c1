"""What a bilevel solve records: one row per round, the pair it returns and how it ended."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .options import SolverOptions
from .site import Site

if TYPE_CHECKING:  # `segame evaluate` reads a solution file before, or without, loading CasADi
    from .attacker import NlpResult

CONVERGED = "converged"
LIMIT_CYCLE = "limit_cycle"
MAX_ROUNDS = "max_rounds"
SOLVER_FAILED = "solver_failed"


def relative_residual(attacker_residual: float, defender_residual: float, hazard: float) -> float:
    """max of both residuals divided by J [1/m]: K, and so J and its gradients, scale with p0."""
    return max(attacker_residual, defender_residual) / max(hazard, 1e-12)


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


ProgressCallback = Callable[[RoundRecord], None]


@dataclass(frozen=True)
class SecurityLevel:
    """An attacker answer and the placement it answered: its value is what that placement guarantees
    against this (local) attacker."""

    value: float  # J_A = J(path, positions) [-]
    path: np.ndarray  # [m]
    positions: np.ndarray  # [m]
    record: RoundRecord

    def better(self, other: SecurityLevel | None) -> SecurityLevel:
        return self if other is None or self.value > other.value else other


@dataclass
class PlayedRound:
    record: RoundRecord
    path: np.ndarray  # the attacker's answer (or the previous path if the answer was invalid) [m]
    answered: np.ndarray  # the placement the attacker answered [m]
    positions: np.ndarray  # the defender's answer to that path [m]
    attacker: NlpResult
    defender: NlpResult
    attacker_ok: bool  # the attacker NLP succeeded with a valid path

    def converged(self, tolerance: float) -> bool:
        """The stopping rule: a valid round whose relative residual is below `tolerance`."""
        return self.record.valid and self.record.relative_residual < tolerance

    def security(self) -> SecurityLevel | None:
        """(J_A, path, the placement it answered) if the attacker's answer is usable."""
        if not self.attacker_ok:
            return None
        return SecurityLevel(self.record.attacker_value, self.path.copy(), self.answered.copy(), self.record)


@dataclass(frozen=True)
class StartOutcome:
    """How one start (a (re)initialisation or the descent) ended."""

    converged: PlayedRound | None  # the round whose pair is stationary
    best: SecurityLevel | None  # the best security level seen with an undamped attacker answer
    rounds: int
    status: str  # CONVERGED, LIMIT_CYCLE or MAX_ROUNDS
    text: str  # why it stopped, one line ("" when nothing went wrong but time)
    path: np.ndarray  # the pair at the end of the start [m]
    positions: np.ndarray  # [m]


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
    # the round the returned pair comes from: converged, its (a^k, d^k); else the best security level's
    # (a^k, d^{k-1}); None when no attacker answer was usable
    returned_round: RoundRecord | None = None
    global_path: np.ndarray | None = None  # global attacker best response against d*
    global_detection_probability: float | None = None
    timings: dict[str, float] = field(default_factory=dict)
    limit_cycles: int = 0  # starts that ended in an oscillation or a revisited placement
    robust: Any = None  # robust.RobustResult when options.robust_rounds > 0
    # a site of several missions (site.missions, entries.py): the mission `path` flies, the one the global attacker
    # takes against `positions` (its `global_path`), and that attacker's P_d on each mission [-]
    path_mission: int = 0
    attacker_mission: int | None = None
    mission_detection_probabilities: tuple[float, ...] = ()

    @property
    def min_relative_residual(self) -> float:
        """Smallest stopping-rule residual of any valid round [1/m] (inf if none was valid).

        The run is deterministic, so with a looser tolerance delta it would have stopped at the first
        valid round below delta: it converges at delta exactly when this number is below delta.
        """
        return min((r.relative_residual for r in self.history if r.valid), default=math.inf)

    @property
    def attacker_value(self) -> float | None:
        """J_A* of the returned pair: J(a*, the placement a* answered) [-] (None without a usable answer)."""
        return None if self.returned_round is None else self.returned_round.attacker_value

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
                       global_detection_probability=r.detection_probability, path_mission=r.mission,
                       attacker_mission=r.mission if self.attacker_mission is not None else None,
                       mission_detection_probabilities=r.mission_detection_probabilities,
                       status_text=f"{self.status_text}; robust placement ({r.rounds} double-oracle rounds, {r.stop})")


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


def summary_text(sol: GameSolution) -> str:
    """The lines `segame solve` prints and the figure shows."""
    g = sol.global_detection_probability
    lines = [
        f"status            {sol.status} ({sol.status_text})",
        f"P_d(a*, d*)       {sol.detection_probability:.4f}",
        f"J(a*, d*)         {sol.hazard:.4f}",
        f"P_d global vs d*  {'n/a' if g is None else f'{g:.4f}'}",
        f"exploitability    {'n/a' if g is None else f'{sol.exploitability:.4f}'}",
        f"attacker residual {sol.attacker_residual:.2e} 1/m",
        f"defender residual {sol.defender_residual:.2e} 1/m",
        f"rounds            {sol.rounds}   reinitialisations {sol.reinitializations}",
        f"solve time        {sol.solve_seconds:.2f} s (build {sol.build_seconds:.2f} s)",
    ]
    if sol.mission_detection_probabilities:
        levels = ", ".join(f"{p:.4f}" for p in sol.mission_detection_probabilities)
        lines += [f"missions          global attacker P_d per mission [{levels}]: it takes mission "
                  f"{sol.attacker_mission}; the path above flies mission {sol.path_mission}"]
    if sol.robust is not None:
        r = sol.robust
        lines += [f"robust placement  global attacker P_d {r.detection_probability:.4f} (LNE placement "
                  f"{r.start_detection_probability:.4f}), {r.rounds} rounds, {r.paths} paths, {r.seconds:.2f} s"]
    return "\n".join(lines)
