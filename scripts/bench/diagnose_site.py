#!/usr/bin/env python3
"""Why does a site not converge? Plain alternation on one Monte Carlo site, round by round.

  scripts/bench/diagnose_site.py SEED [--rounds 12] [--occlusion] [--start-seed S]

Runs undamped Gauss-Seidel rounds from the solver's first start (no proximal term, no restart)
and prints per round: J_D, the stopping rule's residual / J, how far the path moved, and the
sensors that moved most, with their type and their share of J. Oscillating sites show the
same few sensors jumping back and forth by metres while J hardly changes; in a two-round cycle the
placement returns near the one two rounds before ("back 2 rounds", the largest mount distance to it) while
each round still moves it by metres.
"""

from __future__ import annotations

import argparse

import numpy as np
from segame_planner.bilevel import GameSolver, SolveRun
from segame_planner.defender import initial_placement
from segame_planner.model import hazard_per_sensor
from segame_planner.montecarlo.scenario import scenario
from segame_planner.options import SolverOptions


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("seed", type=int)
    ap.add_argument("--rounds", type=int, default=12)
    ap.add_argument("--top", type=int, default=3, help="sensors listed per round")
    ap.add_argument("--occlusion", action="store_true", help="buildings block sight (the site's model otherwise)")
    ap.add_argument("--start-seed", type=int, help="the solver's seed, so its first start (default: SEED; "
                    "bench_solver's solves take 0)")
    args = ap.parse_args()
    start_seed = args.seed if args.start_seed is None else args.start_seed
    solver = GameSolver(scenario(args.seed), SolverOptions(seed=start_seed, occlusion=True if args.occlusion else None))
    site = solver.site
    run = SolveRun(np.random.default_rng(start_seed))
    d = initial_placement(site, run.rng)
    a = solver.initial_attacker_path(d, run.rng)
    kinds = ["dir" if s.directional else "omni" for s in site.sensors]
    print(f"site {args.seed}: {len(site.sensors)} sensors, {len(site.buildings)} buildings, N = {site.mission.steps}")
    earlier = [d]  # the placements two rounds back and one round back
    for k in range(1, args.rounds + 1):
        rnd = solver.play_round(run, a, d, restart=0, round_index=k, first_round=k == 1)
        a_new, d_new = rnd.path, rnd.positions
        hazard, residual = rnd.record.defender_value, rnd.record.relative_residual
        per_sensor = hazard_per_sensor(a_new, d_new, site).sum(axis=1)
        moves = np.linalg.norm(d_new - d, axis=1)
        top = np.argsort(-moves)[: args.top]
        listed = ", ".join(f"s{j} {kinds[j]} {moves[j]:.1f} m ({100 * per_sensor[j] / hazard:.1f}% of J)" for j in top)
        back = f"{np.linalg.norm(d_new - earlier[-2], axis=1).max():5.2f} m" if len(earlier) > 1 else "    -  "
        print(f"round {k:2d}: J_D {hazard:.5f}  residual/J {residual:.1e}  path moved {np.abs(a_new - a).max():5.1f} m"
              f"  back 2 rounds {back}  | {listed}")
        earlier = [earlier[-1], d_new]
        a, d = a_new, d_new


if __name__ == "__main__":
    main()
