#!/usr/bin/env python3
"""Checks the solver's global attacker against the exhaustive lattice written apart from it.

  scripts/bench/check_global_attacker.py [--seeds 0-5] [--moves-per-step 5] [--quick]

--quick checks segame_testing's tiny site (one building, 8 steps) instead of the Monte Carlo sites.

For each Monte Carlo site: solve it (the shipped defaults), then run the independent lattice attacker
of ros2_ws/src/segame_testing/segame_testing/independent_attacker.py (its own model and lattice, from the site
and solution documents only) against the returned placement. Prints the LNE P_d, the global
attacker's P_d, the independent lattice's P_d, the reported exploitability and the exploitability
against the better of the two attackers (a lower bound of the true one).
"""

from __future__ import annotations

import argparse
import statistics
import time

from segame_planner.bilevel import solve_game
from segame_planner.montecarlo.scenario import scenario, scenario_dict
from segame_planner.options import SolverOptions
from segame_planner.site import parse_site
from segame_planner.solution_io import solution_to_dict
from segame_testing.independent_attacker import lattice_attacker
from segame_testing.sites import tiny_site_dict


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="0-5", help="first-last")
    ap.add_argument("--moves-per-step", type=int, default=5, help="the independent lattice's cell is v_max dt / this")
    ap.add_argument("--quick", action="store_true", help="the tiny test site only (the smoke test's run)")
    args = ap.parse_args()
    first, last = (int(x) for x in args.seeds.split("-"))
    seeds = [0] if args.quick else range(first, last + 1)
    reported, bounded = [], []
    for seed in seeds:
        doc = tiny_site_dict(steps=8) if args.quick else scenario_dict(seed)
        t0 = time.perf_counter()
        sol = solve_game(parse_site(doc) if args.quick else scenario(seed), SolverOptions(seed=seed))
        wall = time.perf_counter() - t0
        independent = lattice_attacker(doc, solution_to_dict(sol), args.moves_per_step)
        g = sol.global_detection_probability
        reported.append(sol.exploitability)
        bounded.append(sol.detection_probability - min(g, independent))
        print(f"site {seed:3d}: {sol.status:<11} {wall:5.1f} s  P_d {sol.detection_probability:.4f}  global {g:.4f}"
              f"  independent lattice {independent:.4f}  exploitability {reported[-1]:.4f}"
              f"  against the better attacker {bounded[-1]:.4f}", flush=True)
    print(f"mean exploitability {statistics.mean(reported):.4f}, against the better attacker "
          f"{statistics.mean(bounded):.4f}; sites where the independent lattice is cheaper by > 1e-4: "
          f"{sum(b - r > 1e-4 for r, b in zip(reported, bounded, strict=True))}/{len(reported)}")


if __name__ == "__main__":
    main()
