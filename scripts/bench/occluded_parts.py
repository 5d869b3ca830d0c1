#!/usr/bin/env python3
"""Where an occluded solve's CPU goes, by part, on Table I sites (tuning seeds; never the held-out ones).

  scripts/bench/occluded_parts.py SEED... [--option key=value ...] [--robust-tolerance T] [--robust-barrier MU]
                                  [--robust-iterations K]

Each seed: GameSolver(scenario(seed), SolverOptions(seed=0, occlusion=True, **options)).solve(), the process's CPU
time (time.process_time) of the solve and of each part (the alternation's rounds, the robust stage, its NLP solves
and builds, the global attacker's calls and their lattice searches, every attacker NLP), with how many calls; the
status, P_d, and the robust stage's level per round and why it stopped. The --robust-* flags replace the robust
NLP's IPOPT tolerance, first barrier parameter or iteration cap (the ideas docs/benchmarks.md checked). numba's
first use is paid before the first seed (a one-round solve of 9005). Timings are load-sensitive: give the load.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import ast  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402

from segame_planner import attacker, bilevel, robust  # noqa: E402
from segame_planner.bilevel import GameSolver  # noqa: E402
from segame_planner.montecarlo.scenario import HELD_OUT_SEEDS, scenario  # noqa: E402
from segame_planner.options import SolverOptions  # noqa: E402

cpu: dict[str, float] = defaultdict(float)
calls: dict[str, int] = defaultdict(int)


def timed(owner, name: str, label: str) -> None:
    """Replace owner.name by a wrapper adding its CPU time to cpu[label]."""
    inner = getattr(owner, name)

    def wrapper(*args, **kwargs):
        t0 = time.process_time()
        try:
            return inner(*args, **kwargs)
        finally:
            cpu[label] += time.process_time() - t0
            calls[label] += 1

    setattr(owner, name, wrapper)


def robust_ipopt(args) -> None:
    """The robust NLP's IPOPT settings as the flags ask."""
    if args.robust_iterations:
        robust.ROBUST_MAX_ITERATIONS = args.robust_iterations
    base_options = robust.ipopt_options

    def options(tolerance, max_iterations):
        chosen = base_options(args.robust_tolerance or tolerance, max_iterations)
        if args.robust_barrier:
            chosen["ipopt.mu_init"] = args.robust_barrier
        return chosen

    robust.ipopt_options = options


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("seeds", type=int, nargs="+")
    ap.add_argument("--option", action="append", default=[], help="key=value of SolverOptions (a Python literal)")
    ap.add_argument("--robust-tolerance", type=float, default=0.0)
    ap.add_argument("--robust-barrier", type=float, default=0.0)
    ap.add_argument("--robust-iterations", type=int, default=0)
    args = ap.parse_args()
    if set(args.seeds) & set(HELD_OUT_SEEDS):
        raise SystemExit("occluded_parts: held-out seeds are not for tuning (montecarlo.scenario.HELD_OUT_SEEDS)")
    options = {k: ast.literal_eval(v) for k, v in (o.split("=", 1) for o in args.option)}
    robust_ipopt(args)
    for owner, name, label in ((GameSolver, "play_round", "alternation rounds"),
                               (robust, "robust_placement", "robust stage"),
                               (robust.RobustDefenderNlp, "solve", "robust NLP solves"),
                               (robust.RobustDefenderNlp, "__init__", "robust NLP builds"),
                               (GameSolver, "global_attacker", "global attacker"),
                               (bilevel, "grid_best_path", "lattice searches"),
                               (attacker.AttackerNlp, "solve", "attacker NLPs")):
        timed(owner, name, label)
    GameSolver(scenario(9005), SolverOptions(seed=0, occlusion=True, round_budget=1,
                                             unconverged_robust_rounds=1)).solve()
    print(f"load before {' '.join(open('/proc/loadavg').read().split()[:3])}")
    for seed in args.seeds:
        cpu.clear()
        calls.clear()
        t0 = time.process_time()
        sol = GameSolver(scenario(seed), SolverOptions(seed=0, occlusion=True, **options)).solve()
        r = sol.robust
        stage = "" if r is None else (f" robust {r.start_detection_probability:.4f} -> {r.detection_probability:.4f}, "
                                      f"levels {' '.join(f'{v:.4f}' for v in r.levels)} ({r.stop})")
        print(f"{seed}: CPU {time.process_time() - t0:.2f} s {sol.status} {sol.rounds} rounds P_d "
              f"{sol.detection_probability:.4f} exploitability {sol.exploitability:.4f}{stage}")
        print("   " + "; ".join(f"{k} {v:.2f} s / {calls[k]}" for k, v in cpu.items()), flush=True)
    print(f"load after {' '.join(open('/proc/loadavg').read().split()[:3])}")


if __name__ == "__main__":
    main()
