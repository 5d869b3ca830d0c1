#!/usr/bin/env python3
"""Monte Carlo benchmark: runs the study and prints wall time, trials/min, convergence, Table II.

  scripts/bench/bench_montecarlo.py [--trials 500] [--workers 2] [--out out/bench_montecarlo.csv] [--quick]
                                    [--schedule-rounds 6] [--schedule-robust-rounds 2] [--round-budget 60]
                                    [--schedule-robust-settled 0.1] [--first-seed 0]

--trials N of the 500 is a subset: the wall time for 500 is then extrapolated (printed as such, with the load).

--quick: small sites (60 m, 2 sensors of each type, 2 buildings, 12 steps), so a trial takes seconds.

Resumes an interrupted run of the same configuration (the reported wall time is then that of the
last invocation only); delete the CSV and its .meta.json for a fresh measurement.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from segame_planner.montecarlo.runner import StudyConfig, read_records, run_study
from segame_planner.montecarlo.scenario import ScenarioRanges
from segame_planner.montecarlo.summary import summary_lines, write_figures


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=500)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", default="out/bench_montecarlo.csv")
    ap.add_argument("--quick", action="store_true", help="small sites (the smoke test's run)")
    ap.add_argument("--schedule-rounds", type=int, default=StudyConfig.schedule_rounds)
    ap.add_argument("--schedule-robust-rounds", type=int, default=StudyConfig.schedule_robust_rounds)
    ap.add_argument("--schedule-robust-settled", type=float, default=StudyConfig.schedule_robust_settled)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--round-budget", type=int, default=StudyConfig.round_budget,
                    help="Alg. 1's rounds over all starts of one trial (0 = none)")
    args = ap.parse_args()
    small = ScenarioRanges(map_size=60.0, sensors_min=2, sensors_max=2, buildings_min=2, buildings_max=2, steps=12,
                           horizon=60.0)
    config = StudyConfig(ranges=small if args.quick else ScenarioRanges(), schedule_rounds=args.schedule_rounds,
                         schedule_robust_rounds=args.schedule_robust_rounds, round_budget=args.round_budget,
                         schedule_robust_settled=args.schedule_robust_settled)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    load_before = Path("/proc/loadavg").read_text().split()[:3]
    t0 = time.perf_counter()
    ran = run_study(out, args.trials, config, first_seed=args.first_seed, workers=args.workers)
    wall = time.perf_counter() - t0
    load_after = Path("/proc/loadavg").read_text().split()[:3]
    records = read_records(out)
    print(f"trials run now       {ran} (file holds {len(records)}) with {args.workers} workers")
    print(f"wall time            {wall:.1f} s = {wall / 60:.1f} min")
    print(f"trials per minute    {60 * ran / wall:.1f}")
    print(f"load (1, 5, 15 min)  {' '.join(load_before)} before, {' '.join(load_after)} after")
    cpu = [r["cpu_seconds"] for r in records]
    print(f"CPU per trial        {sum(cpu) / len(cpu):.1f} s mean, {max(cpu):.1f} s max (the file's {len(cpu)} trials)")
    if 0 < ran < 500:
        print(f"500 trials           {500 * wall / ran / 60:.1f} min EXTRAPOLATED from these {ran} at this load; "
              f"{500 * sum(cpu) / len(cpu) / args.workers / 60:.1f} min EXTRAPOLATED from their CPU on "
              f"{args.workers} idle cores")
    print("\n".join(summary_lines(records)))
    for p in write_figures(records, out.parent):
        print(f"wrote {p}")


if __name__ == "__main__":
    main()
