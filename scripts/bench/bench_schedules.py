#!/usr/bin/env python3
"""Fixed against optimised pan schedules on bundled sites: the same solve with `schedules.optimise` off and on.

Prints, per site and mode, the status, the returned pair's P_d, the global attacker's P_d against the returned
placement (its security level) and the CPU seconds; with schedules, the schedule limits the placement breaks
(none expected). Options are the solver's defaults unless given (the schedule NLP costs ~3 s of CPU per solve on
the case study, so a default solve that does not settle runs many minutes; --max-rounds and --restarts cap it).

    python scripts/bench/bench_schedules.py --sites case_study airfield --max-rounds 6 --restarts 1
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from segame_planner.bilevel import solve_game
from segame_planner.options import SolverOptions
from segame_planner.schedules import schedule_violations
from segame_planner.site import bundled_site, load_site


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sites", nargs="+", default=["case_study", "airfield"])
    ap.add_argument("--max-rounds", type=int, default=SolverOptions.max_rounds)
    ap.add_argument("--restarts", type=int, default=SolverOptions.max_reinitializations)
    ap.add_argument("--descent-rounds", type=int, default=0)
    ap.add_argument("--robust-rounds", type=int, default=2, help="unconverged_robust_rounds")
    ap.add_argument("--robust-placement", type=int, default=0,
                    help="robust_rounds: also the double-oracle placement, and its security level")
    args = ap.parse_args()
    options = SolverOptions(max_rounds=args.max_rounds, max_reinitializations=args.restarts,
                            descent_rounds=args.descent_rounds, unconverged_robust_rounds=args.robust_rounds,
                            robust_rounds=args.robust_placement)
    print(f"options: max_rounds {options.max_rounds}, restarts {options.max_reinitializations}, descent "
          f"{options.descent_rounds}, unconverged robust rounds {options.unconverged_robust_rounds}")
    print("| site | schedules | status | rounds | P_d (returned pair) | global attacker P_d | robust placement's P_d "
          "| CPU s | limits broken |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in args.sites:
        site = load_site(bundled_site(name))
        for optimise in (False, True):
            s = dataclasses.replace(site, schedules=dataclasses.replace(site.schedules, optimise=optimise))
            t0 = time.process_time()
            sol = solve_game(s, options)
            cpu = time.process_time() - t0
            g = sol.global_detection_probability
            broken = len(schedule_violations(s, sol.positions)) if optimise else "-"
            robust = "-" if sol.robust is None else f"{sol.robust.detection_probability:.4f}"
            if optimise and sol.robust is not None:
                broken = f"{broken} + {len(schedule_violations(s, sol.robust.positions))}"
            level = "-" if g is None else f"{g:.4f}"
            print(f"| {name} | {'optimised' if optimise else 'fixed'} | {sol.status} | {sol.rounds} | "
                  f"{sol.detection_probability:.4f} | {level} | {robust} | {cpu:.1f} | {broken} |", flush=True)


if __name__ == "__main__":
    main()
