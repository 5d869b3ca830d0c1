"""Monte Carlo trials: one pure function per trial, local-process or Dask executors, resumable CSV output."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import mounting
from ..bilevel import GameSolver
from ..model import cumulative_hazard, detection_probability, mounts_of
from ..mounts import check_on_boundary
from ..options import SolverOptions, parse_options
from ..records import CONVERGED, GameSolution
from ..robust import ROBUST_SETTLED
from ..site import ScheduleRules, Site, SiteError
from .baselines import evenly_spaced_placement, greedy_coverage_placement
from .scenario import ScenarioRanges, scenario

# Columns of the output file, in order (docs/montecarlo.md describes each).
COLUMNS = (
    "seed", "status", "converged", "limit_cycles", "reinitializations", "rounds", "sensors", "buildings",
    "pd_attacker_init", "pd_defender_init", "pd_attacker_lne", "pd_defender_lne",
    "pd_global_vs_d0", "pd_global_vs_dstar", "pd_global_vs_greedy", "pd_global_vs_even",
    "pd_global_vs_dstar_schedules", "pd_global_vs_robust_schedules", "schedule_rounds", "robust_schedule_rounds",
    "robust_schedule_bound", "round_budget_spent", "mounting_violations",
    "defender_gain", "exploitability", "attacker_residual", "defender_residual",
    "min_relative_residual", "wall_seconds", "cpu_seconds",
)
TIMING_COLUMNS = ("wall_seconds", "cpu_seconds")
MAX_TRIALS = 1_000_000  # per run; a study file holds one row per trial
MAX_SEED = 2**32 - 1
# Alg. 1's rounds per trial over all its starts (SolverOptions.round_budget): on seeds 0-19 the trials that settle
# in their first start take at most 20 rounds, and the few that cycle spent 89-255 rounds in restarts, most of the
# study's CPU (docs/montecarlo.md); past the budget a trial returns as without a stationary pair (the placement of
# highest security level seen, then the robust rounds), marked in `round_budget_spent`
STUDY_ROUND_BUDGET = 60


@dataclass(frozen=True)
class StudyConfig:
    ranges: ScenarioRanges = field(default_factory=ScenarioRanges)
    # The solver as shipped (its defaults): the study measures what the planner node runs.
    max_rounds: int = SolverOptions.max_rounds  # K_max per start
    max_reinitializations: int = SolverOptions.max_reinitializations  # R_max
    descent_rounds: int = SolverOptions.descent_rounds  # the last-resort descent start (0 = off)
    tolerance: float = SolverOptions.tolerance
    initializer: str = SolverOptions.initializer
    # the placements with the schedules the defender's (schedules.optimise): the joint alternation's rounds from the
    # fixed-sweep equilibrium (0 = not played: both columns NaN) and the robust placement's double-oracle rounds
    schedule_rounds: int = 1
    schedule_robust_rounds: int = 2
    # the relative gap between the robust rounds' best level and their set's least value that ends them
    # (robust.ROBUST_SETTLED, as the planner runs; 0 = the rounds always run out)
    schedule_robust_settled: float = ROBUST_SETTLED
    round_budget: int = STUDY_ROUND_BUDGET  # Alg. 1's rounds over all starts of a trial (0 = none)

    def options(self, seed: int) -> SolverOptions:
        return SolverOptions(seed=seed, max_rounds=self.max_rounds, max_reinitializations=self.max_reinitializations,
                             descent_rounds=self.descent_rounds, tolerance=self.tolerance,
                             initializer=self.initializer, exploitability=True, round_budget=self.round_budget)

    def validate(self) -> None:
        """Ranges and solver settings, through the solver's own option checks; errors name the CLI flag."""
        self.ranges.validate()
        # the schedule rounds and the trial's round budget are both checked as a round_budget: one mapping each
        for values, flags in (({"max_rounds": self.max_rounds, "max_reinitializations": self.max_reinitializations,
                                "descent_rounds": self.descent_rounds, "tolerance": self.tolerance,
                                "initializer": self.initializer, "round_budget": self.schedule_rounds,
                                "robust_rounds": self.schedule_robust_rounds},
                               {"options.round_budget": "--schedule-rounds",
                                "options.robust_rounds": "--schedule-robust-rounds"}),
                              ({"round_budget": self.round_budget}, {"options.round_budget": "--round-budget"})):
            try:
                parse_options(values)
            except SiteError as exc:
                raise SiteError(flags.get(exc.field, "--" + exc.field.removeprefix("options.").replace("_", "-")),
                                exc.problem) from None
        if not (math.isfinite(self.schedule_robust_settled) and 0.0 <= self.schedule_robust_settled < 1.0):
            raise SiteError("--schedule-robust-settled", f"must be in [0, 1), got {self.schedule_robust_settled}")

    def fingerprint(self) -> str:
        """Configuration and record schema: a file written with other columns is another study."""
        doc = {"config": asdict(self), "columns": COLUMNS}
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


def run_trial(seed: int, config: StudyConfig) -> dict:
    """One trial, deterministic in (seed, config): the same record on any executor, timing aside.

    A trial that raises is recorded with status "error" (and NaN figures) instead of ending the study.
    """
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        record = _trial(seed, config, t0)
    except Exception as exc:  # noqa: BLE001 - one bad trial must not lose the others
        record = {c: math.nan for c in COLUMNS}
        record.update(seed=seed, status=f"error: {type(exc).__name__}", converged=0, limit_cycles=0,
                      reinitializations=0, rounds=0, sensors=0, buildings=0, schedule_rounds=0,
                      robust_schedule_rounds=0, round_budget_spent=0, mounting_violations=0,
                      wall_seconds=time.perf_counter() - t0)
    record["cpu_seconds"] = time.process_time() - c0  # this process's CPU: what the trial costs on an idle core
    return record


def _trial(seed: int, config: StudyConfig, t0: float) -> dict:
    site = scenario(seed, config.ranges)
    solver = GameSolver(site, config.options(seed))
    sol = solver.solve()
    d0 = sol.initial_positions  # the random placement the first start began from

    check_on_boundary(site, sol.positions, f"trial {seed}: returned placement")

    def global_pd(positions: np.ndarray, what: str) -> float:
        check_on_boundary(site, positions, f"trial {seed}: {what}")
        g = solver.global_attacker(positions)
        return detection_probability(g.hazard) if g.success else math.nan

    first = sol.history[0]
    pd_d0 = global_pd(d0, "initial placement")
    greedy, even = greedy_coverage_placement(site), evenly_spaced_placement(site)
    joint = schedule_placements(site, sol, config, seed)
    placements = [d0, sol.positions, greedy, even] + [p for p in (joint.lne, joint.robust) if p is not None]
    pd_star = sol.global_detection_probability if sol.global_detection_probability is not None else math.nan
    record = {
        "seed": seed, "status": sol.status, "converged": int(sol.status == CONVERGED),
        "limit_cycles": sol.limit_cycles,
        "reinitializations": sol.reinitializations, "rounds": sol.rounds, "sensors": len(site.sensors),
        "buildings": len(site.buildings),
        "pd_attacker_init": detection_probability(first.attacker_value),
        "pd_defender_init": detection_probability(cumulative_hazard(sol.initial_path, d0, site)),
        # J_A* of the returned pair's own round, so J_A* and J_D* never mix two pairs
        "pd_attacker_lne": detection_probability(sol.attacker_value) if sol.attacker_value is not None else math.nan,
        "pd_defender_lne": sol.detection_probability,
        "pd_global_vs_d0": pd_d0, "pd_global_vs_dstar": pd_star,
        "pd_global_vs_greedy": global_pd(greedy, "greedy placement"),
        "pd_global_vs_even": global_pd(even, "evenly spaced placement"),
        "pd_global_vs_dstar_schedules": joint.lne_level, "pd_global_vs_robust_schedules": joint.robust_level,
        "schedule_rounds": joint.rounds, "robust_schedule_rounds": joint.robust_rounds,
        "robust_schedule_bound": joint.robust_bound,
        "round_budget_spent": int(sol.status != CONVERGED and solver.out_of_rounds()),
        "mounting_violations": sum(len(mounting.violations(site, mounts_of(p))) for p in placements),
        "defender_gain": pd_star / pd_d0 if pd_d0 > 0 else math.nan,
        "exploitability": sol.exploitability if sol.exploitability is not None else math.nan,
        "attacker_residual": sol.attacker_residual, "defender_residual": sol.defender_residual,
        "min_relative_residual": sol.min_relative_residual,
        "wall_seconds": time.perf_counter() - t0,
    }
    return record


@dataclass(frozen=True)
class SchedulePlacements:
    """The placements of the defender that chooses its sweeps too, and the global attacker's P_d against each."""

    lne: np.ndarray | None = None  # (M, 6) the joint alternation's returned placement
    lne_level: float = math.nan
    robust: np.ndarray | None = None  # (M, 6) the robust placement
    robust_level: float = math.nan
    rounds: int = 0  # rounds of the joint alternation
    robust_rounds: int = 0  # double-oracle rounds of the robust placement
    # P_d of the least value of the robust rounds' path set: no placement the robust NLP reaches holds more against
    # the global attacker than this (up to the NLP's local optima; robust.RobustResult.bound)
    robust_bound: float = math.nan


def schedule_placements(site: Site, fixed: GameSolution, config: StudyConfig, seed: int) -> SchedulePlacements:
    """The trial's site with `schedules.optimise`, started from the fixed-sweep equilibrium the trial solved: its
    mounts with the site's sweeps projected onto the schedule limits (schedules.initial_schedules) and its path,
    then up to `schedule_rounds` rounds of the joint alternation (local answers: the start is an equilibrium of the
    game with the sweeps held). The defender keeps, of that start and the alternation's placements, the one the
    global attacker does worst against (a defender free to choose its sweeps never ends below the fixed sweeps kept
    to the same limits), and the robust placement starts from it."""
    if config.schedule_rounds == 0:
        return SchedulePlacements()
    from ..bilevel import SolveRun
    from ..robust import robust_placement
    from ..schedules import initial_schedules

    joint = replace(site, schedules=ScheduleRules(optimise=True))
    # the joint alternation's rounds are `schedule_rounds`, not a share of the fixed-sweep solve's round budget
    options = replace(config.options(seed), max_rounds=config.schedule_rounds, robust_rounds=0,
                      unconverged_robust_rounds=0, round_budget=0)
    solver = GameSolver(joint, options)
    start = initial_schedules(joint, mounts_of(fixed.positions))
    outcome = solver.alternate(SolveRun(np.random.default_rng(seed)), 0, fixed.path, start, scan_first=False)
    candidates = [(start, fixed.path), (outcome.positions, outcome.path)]
    if outcome.best is not None:
        candidates.append((outcome.best.positions, outcome.best.path))
    secure: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None
    for i, (positions, path) in enumerate(candidates):
        if any(np.array_equal(positions, earlier) for earlier, _ in candidates[:i]):
            continue
        g = solver.global_attacker(positions, path)
        if g.success and (secure is None or g.hazard > secure[0]):
            secure = (g.hazard, positions, path, g.solution)
    if secure is None:
        return SchedulePlacements(rounds=outcome.rounds)
    level, positions, path, global_path = secure
    out = SchedulePlacements(lne=positions, lne_level=detection_probability(level), rounds=outcome.rounds)
    if config.schedule_robust_rounds == 0:
        return out
    robust = robust_placement(solver, positions, path, global_path, config.schedule_robust_rounds,
                              settled=config.schedule_robust_settled)
    return replace(out, robust=robust.positions, robust_level=robust.detection_probability, robust_rounds=robust.rounds,
                   robust_bound=robust.bound if robust.bound < 1.0 else math.nan)


class StudyFileError(ValueError):
    """The output file belongs to another configuration, or cannot be used."""


def meta_path(out: Path) -> Path:
    return out.with_name(out.name + ".meta.json")


def open_study(out: Path, config: StudyConfig) -> set[int]:
    """Check (or create) the output's configuration sidecar; return the seeds already finished."""
    meta = meta_path(out)
    fp = config.fingerprint()
    if meta.exists():
        stored = json.loads(meta.read_text())
        if stored.get("fingerprint") != fp:
            raise StudyFileError(f"{out} was written by a different configuration (fingerprint "
                                 f"{stored.get('fingerprint')} vs {fp}); pass another --out or the same options")
    elif out.exists() and out.stat().st_size > 0:
        raise StudyFileError(f"{out} exists without {meta.name}; it is not a segame study, refusing to overwrite it")
    else:
        meta.write_text(json.dumps({"fingerprint": fp, "config": asdict(config), "columns": COLUMNS}, indent=1))
    return {r["seed"] for r in read_records(out)} if out.exists() else set()


def read_records(out: Path) -> list[dict]:
    """Every complete record of a study file (a line cut short by a crash is ignored)."""
    if not out.exists():
        return []
    records = []
    with open(out, newline="") as f:
        for row in csv.DictReader(f):
            if any(row.get(c) in (None, "") for c in COLUMNS):
                continue
            try:
                records.append({c: _parse(c, row[c]) for c in COLUMNS})
            except ValueError:
                continue
    return records


def _parse(column: str, text: str):
    if column == "status":
        return text
    value = float(text)
    return int(value) if column in ("seed", "converged", "limit_cycles", "reinitializations", "rounds", "sensors",
                                    "buildings", "schedule_rounds", "robust_schedule_rounds", "round_budget_spent",
                                    "mounting_violations") else value


def append_record(out: Path, record: dict) -> None:
    """Append one record and flush it to disk (a crash loses at most the trial in flight)."""
    new = not out.exists() or out.stat().st_size == 0
    with open(out, "a", newline="") as f:
        if not new:
            f.seek(0, os.SEEK_END)
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        if new:
            w.writeheader()
        w.writerow({c: (repr(record[c]) if isinstance(record[c], float) else record[c]) for c in COLUMNS})
        f.flush()
        os.fsync(f.fileno())


def local_executor(seeds: Iterable[int], config: StudyConfig, workers: int) -> Iterable[dict]:
    """Trials in `workers` local processes, yielded as they finish."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    seeds = list(seeds)
    if workers <= 1:
        for s in seeds:
            yield run_trial(s, config)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(run_trial, s, config) for s in seeds]
        for f in as_completed(futures):
            yield f.result()


def dask_executor(seeds: Iterable[int], config: StudyConfig, address: str, connect_timeout: float = 10.0):
    """Trials on a Dask distributed cluster at `address`, yielded as they finish."""
    from distributed import Client, as_completed

    try:
        client = Client(address, timeout=f"{connect_timeout}s")
    except (OSError, TimeoutError) as exc:
        raise StudyFileError(f"cannot reach the Dask scheduler at {address}: {exc}; start it with "
                             "`dask scheduler` or check --scheduler") from None
    try:
        futures = [client.submit(run_trial, s, config, pure=False, key=f"segame-trial-{s}") for s in seeds]
        for f in as_completed(futures):
            yield f.result()
    finally:
        client.close()


def run_study(out: Path, trials: int, config: StudyConfig, first_seed: int = 0, workers: int = 1,
              scheduler: str | None = None, progress: Callable[[dict, int, int], None] | None = None,
              scheduler_timeout: float = 10.0) -> int:
    """Run the missing trials of seeds first_seed .. first_seed + trials - 1; returns how many ran."""
    if trials <= 0:
        raise SiteError("--trials", f"must be > 0, got {trials}")
    if trials > MAX_TRIALS or not 0 <= first_seed <= MAX_SEED:
        raise SiteError("--trials" if trials > MAX_TRIALS else "--first-seed",
                        f"must keep seeds within 0..{MAX_SEED} and at most {MAX_TRIALS} trials per run")
    config.validate()
    done = open_study(out, config)
    todo = [s for s in range(first_seed, first_seed + trials) if s not in done]
    stream = (dask_executor(todo, config, scheduler, scheduler_timeout) if scheduler
              else local_executor(todo, config, workers))
    finished = 0
    for record in stream:
        append_record(out, record)
        finished += 1
        if progress:
            progress(record, finished, len(todo))
    return finished
