#!/usr/bin/env python3
"""CPU and outcome of single Monte Carlo trials (the fixed-sweep solve and its baselines), seed by seed.

  PYTHONPATH=TREE/ros2_ws/src/segame_planner:TREE/ros2_ws/src/segame_common:$PYTHONPATH \\
      python scripts/bench/bench_trial_cost.py --seeds 0-7 [--first-start]

TREE is any checkout or `git archive` of the project (older ones too: the study's configuration without the
chosen sweeps where it has them), so two trees can run side by side on the same seeds. --first-start solves only
the first start of Alg. 1 (no restart, no descent) of each seed's site and prints how it ended; --trace adds one
line per round of that start: J_A, J_D, both residuals and the mount that moved furthest (its building, arc length
along the perimeter before and after, and the building's vertex arc lengths), which shows where an alternation
cycles. --schedules runs the whole trial as the study does, with the chosen sweeps' placements (their P_d printed);
--round-budget N sets the trial's round budget (StudyConfig.round_budget) where the tree has one. --robust-starts
runs the whole trial as --schedules does, then the robust placement with chosen sweeps (the study's rounds and settle
gap) from the greedy coverage and the evenly spaced placements too (their mounts with the site's sweeps projected
onto the schedule limits, the global attacker's path against each): the P_d of each, and of the best of the three.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import segame_planner
from segame_planner.bilevel import GameSolver
from segame_planner.montecarlo.runner import StudyConfig, run_trial
from segame_planner.montecarlo.scenario import scenario


def seed_list(text: str) -> list[int]:
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


class TracingSolver(GameSolver):
    """Alg. 1 printing each round's largest mount move (--trace)."""

    def play_round(self, run, path, positions, **kw):
        played = super().play_round(run, path, positions, **kw)
        moves = np.linalg.norm(played.positions - positions, axis=1)
        j = int(np.argmax(moves))
        building = self.site.building(self.site.sensors[j].building)
        arcs = [float(building.nearest_on_boundary(p[j])[2]) for p in (positions, played.positions)]
        r = played.record
        print(json.dumps({"round": r.round, "rho": kw.get("defender_rho", 0.0), "J_A": round(r.attacker_value, 6),
                          "J_D": round(r.defender_value, 6), "res_A": f"{r.attacker_residual:.2e}",
                          "res_D": f"{r.defender_residual:.2e}", "move_m": round(float(moves[j]), 3),
                          "sensor": self.site.sensors[j].id, "building": building.id,
                          "arc_m": [round(a, 3) for a in arcs],
                          "vertices_m": [round(float(a), 2) for a in building.arc_starts[:-1]]}), flush=True)
        return played


def robust_from(site, config: StudyConfig, seed: int) -> dict[str, float]:
    """P_d of the global attacker against the robust placement with chosen sweeps started from each baseline."""
    from segame_planner.model import detection_probability
    from segame_planner.montecarlo.baselines import evenly_spaced_placement, greedy_coverage_placement
    from segame_planner.robust import robust_placement
    from segame_planner.schedules import initial_schedules
    from segame_planner.site import ScheduleRules

    joint = replace(site, schedules=ScheduleRules(optimise=True))
    options = replace(config.options(seed), robust_rounds=0, unconverged_robust_rounds=0, round_budget=0)
    solver = GameSolver(joint, options)
    out = {}
    for name, mounts in (("greedy", greedy_coverage_placement(site)), ("even", evenly_spaced_placement(site))):
        start = initial_schedules(joint, mounts)
        g = solver.global_attacker(start)
        if not g.success:
            out[name] = float("nan")
            continue
        r = robust_placement(solver, start, g.solution, g.solution, config.schedule_robust_rounds,
                             settled=config.schedule_robust_settled)
        out[name] = max(r.detection_probability, detection_probability(g.hazard))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="0-7")
    ap.add_argument("--first-start", action="store_true")
    ap.add_argument("--trace", action="store_true", help="with --first-start: one line per round")
    ap.add_argument("--schedules", action="store_true",
                    help="the whole trial, the chosen sweeps' placements too (the study's defaults)")
    ap.add_argument("--robust-starts", action="store_true",
                    help="as --schedules, and the robust placement from the greedy and evenly spaced placements too")
    ap.add_argument("--round-budget", type=int, help="the trial's round budget (default: the study's), where the "
                                                     "tree has one")
    args = ap.parse_args()
    fields = StudyConfig.__dataclass_fields__
    whole = args.schedules or args.robust_starts
    settings = {"schedule_rounds": 0} if "schedule_rounds" in fields and not whole else {}
    if args.round_budget is not None and "round_budget" in fields:
        settings["round_budget"] = args.round_budget
    config = StudyConfig(**settings)
    print(f"source {Path(segame_planner.__file__).parent}; load {Path('/proc/loadavg').read_text().split()[:3]}")
    for seed in seed_list(args.seeds):
        t0 = time.process_time()
        if args.first_start:
            options = replace(config.options(seed), max_reinitializations=0, descent_rounds=0)
            solver = TracingSolver if args.trace else GameSolver
            sol = solver(scenario(seed, config.ranges), options).solve()
            out = {"status": sol.status, "rounds": sol.rounds}
        else:
            record = run_trial(seed, config)
            out = {"status": record["status"], "rounds": record["rounds"], "restarts": record["reinitializations"],
                   **{k: round(record[k], 4) for k in ("pd_global_vs_d0", "pd_global_vs_dstar",
                                                        "pd_global_vs_dstar_schedules", "pd_global_vs_robust_schedules")
                      if k in record}}
            if args.robust_starts:
                starts = robust_from(scenario(seed, config.ranges), config, seed)
                out.update({f"robust_from_{k}": round(v, 4) for k, v in starts.items()})
                out["robust_best"] = round(max(record["pd_global_vs_robust_schedules"], *starts.values()), 4)
        print(json.dumps({"seed": seed, "cpu_seconds": round(time.process_time() - t0, 2), **out}), flush=True)
    print(f"load after {Path('/proc/loadavg').read_text().split()[:3]}")


if __name__ == "__main__":
    main()
