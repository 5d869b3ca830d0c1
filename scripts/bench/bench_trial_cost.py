#!/usr/bin/env python3
"""CPU and outcome of single Monte Carlo trials (the fixed-sweep solve and its baselines), seed by seed.

  PYTHONPATH=TREE/ros2_ws/src/segame_planner:TREE/ros2_ws/src/segame_common:$PYTHONPATH \\
      python scripts/bench/bench_trial_cost.py --seeds 0-7 [--first-start]

TREE is any checkout or `git archive` of the project (older ones too: the study's configuration without the
chosen sweeps where it has them), so two trees can run side by side on the same seeds. --first-start solves only
the first start of Alg. 1 (no restart, no descent) of each seed's site and prints how it ended.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import segame_planner
from segame_planner.bilevel import GameSolver
from segame_planner.montecarlo.runner import StudyConfig, run_trial
from segame_planner.montecarlo.scenario import scenario


def seed_list(text: str) -> list[int]:
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="0-7")
    ap.add_argument("--first-start", action="store_true")
    args = ap.parse_args()
    fields = StudyConfig.__dataclass_fields__
    config = StudyConfig(**({"schedule_rounds": 0} if "schedule_rounds" in fields else {}))
    print(f"source {Path(segame_planner.__file__).parent}; load {Path('/proc/loadavg').read_text().split()[:3]}")
    for seed in seed_list(args.seeds):
        t0 = time.process_time()
        if args.first_start:
            options = replace(config.options(seed), max_reinitializations=0, descent_rounds=0)
            sol = GameSolver(scenario(seed, config.ranges), options).solve()
            out = {"status": sol.status, "rounds": sol.rounds}
        else:
            record = run_trial(seed, config)
            out = {"status": record["status"], "rounds": record["rounds"], "restarts": record["reinitializations"]}
        print(json.dumps({"seed": seed, "cpu_seconds": round(time.process_time() - t0, 2), **out}), flush=True)
    print(f"load after {Path('/proc/loadavg').read_text().split()[:3]}")


if __name__ == "__main__":
    main()
