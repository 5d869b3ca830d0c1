#!/usr/bin/env python3
"""Solver benchmark: prints every figure the README quotes for the solver.

  scripts/bench/bench_solver.py [--repeats 5] [--sites 20] [--first-seed 0] [--skip-occlusion] [--occlusion-seeds 5]
                           [--scale] [--cpu 0]

1. Case study, full solve including solver build, `--repeats` seeds: median wall time,
   attacker / defender solve times and IPOPT iterations per round, P_d, exploitability.
2. Convergence on `--sites` random Monte Carlo sites (Table I ranges).
3. Occlusion on the case study: P_d of the LNE placement with line of sight on vs off, and the LNE
   solved with occlusion on and off from `--occlusion-seeds` seeds: wall times, the time per round of
   the alternation, and the cost of an IPOPT iteration of each NLP (the defender's first round, which
   adds the perimeter scan, left out).
4. With --held-out: every held-out Table I site (montecarlo.scenario.HELD_OUT_SEEDS, seeds 95001-95020; or with
   --held-out-set tuning the seeds the occluded solve was tuned on, TUNING_SEEDS 9001-9020) solved with occlusion
   on and off, side by side: CPU time of this process beside wall time (the machine is shared: give the load
   average printed with it), status, rounds, P_d and exploitability (0 where the robust placement is returned with the
   global attacker's path against it), the ratio; and the floors of issue 39 (every occluded solve <= 30 s,
   median <= 10 s, within 3x of the unoccluded one). --held-out-offset / --held-out-sites split the set between
   two runs (one per core).
6. With --cli K: the installed `segame` as a user runs it, K times each, one process per run: `segame --help`, a
   refused input (a site file that does not exist) and `segame solve case_study`, each with the process's wall and
   CPU time (user + sys of the child), and for the solve the solve time it prints (solver build included): the gap
   is the process's start, its imports and writing the answer.
7. With --cli-phases: one child process that runs what `segame solve case_study --out FILE` runs, with the CPU time
   (time.process_time) of each import and step, and the rest of the child's user + sys (the interpreter's own
   start and exit): where the CLI's time goes.
5. With --scale: the bundled 1 km x 1 km site (N = 300, 40 sensors), full solve; and the case study's
   solve time against N (horizon fixed, dt = T / N) and against M (the first M sensors), one seed
   each, drawn in out/solver_scaling.png.
Run with one core: the script pins itself to CPU `--cpu` (0) where the OS allows.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core: BLAS threads only contend (segame_planner/cli.py)

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from segame_planner.bilevel import GameSolver, solve_game  # noqa: E402
from segame_planner.hazard_jets import POINTS, SENSORS, hazard_jets  # noqa: E402
from segame_planner.model import cumulative_hazard, detection_probability, headings, sensor_constants  # noqa: E402
from segame_planner.montecarlo.scenario import HELD_OUT_SEEDS, TUNING_SEEDS, scenario  # noqa: E402
from segame_planner.montecarlo.summary import SENSITIVITY_TOLERANCES  # noqa: E402
from segame_planner.options import SolverOptions  # noqa: E402
from segame_planner.records import CONVERGED  # noqa: E402
from segame_planner.site import bundled_site, load_site  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sites", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=0, help="random sites are seeds first..first+sites-1")
    ap.add_argument("--skip-occlusion", action="store_true", help="leave out part 3 (about a minute)")
    ap.add_argument("--occlusion-seeds", type=int, default=5, help="part 3 solves the LNE from seeds 0..n-1")
    ap.add_argument("--tolerance", type=float, default=SolverOptions.tolerance,
                    help="delta of part 2's solves (the paper's is 1e-5)")
    ap.add_argument("--held-out", action="store_true", help="also part 4: the held-out sites, occlusion on and off")
    ap.add_argument("--held-out-sites", type=int, default=20, help="part 4 takes this many sites of its set")
    ap.add_argument("--held-out-offset", type=int, default=0, help="part 4 starts at this index of its set")
    ap.add_argument("--held-out-set", choices=("held-out", "tuning"), default="held-out",
                    help="part 4's seeds: the held-out set, or the set the occluded solve was tuned on")
    ap.add_argument("--held-out-quick", action="store_true", help="part 4 on the tiny test site (the smoke run)")
    ap.add_argument("--scale", action="store_true", help="also part 5: the 1 km site and the growth figure")
    ap.add_argument("--cli", type=int, default=0, metavar="K", help="also part 6: the installed CLI, K runs each")
    ap.add_argument("--cli-phases", action="store_true", help="also part 7: the case-study CLI's CPU by step")
    ap.add_argument("--cpu", type=int, default=0, help="the core to pin to")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.cpu})
    site = load_site(bundled_site("case_study"))

    if args.repeats > 0:
        case_study(site, args.repeats)
    sites(args)
    if args.held_out:
        held_out(args)
    if args.scale:
        scale(site)
    if not args.skip_occlusion:
        occlusion(site, args.occlusion_seeds)
    if args.cli > 0:
        cli_timing(args.cli)
    if args.cli_phases:
        cli_phases()


def case_study(site, repeats: int) -> None:
    """Part 1."""
    print("== case study: full solve (build + bilevel + global attacker), one core")
    walls, a_t, d_t, a_it, d_it, rounds, pds, exps = [], [], [], [], [], [], [], []
    for seed in range(repeats):
        t0 = time.perf_counter()
        sol = GameSolver(site, SolverOptions(seed=seed)).solve()
        walls.append(time.perf_counter() - t0)
        a_t += [r.attacker_seconds for r in sol.history]
        d_t += [r.defender_seconds for r in sol.history]
        a_it += [r.attacker_iterations for r in sol.history]
        d_it += [r.defender_iterations for r in sol.history]
        rounds.append(sol.rounds)
        pds.append(sol.detection_probability)
        exps.append(sol.exploitability)
        print(f"  seed {seed}: {sol.status:<11} {walls[-1]:.2f} s  rounds {sol.rounds}"
              f"  P_d {sol.detection_probability:.4f}  global attacker P_d {sol.global_detection_probability:.4f}"
              f"  exploitability {sol.exploitability:.4f}"
              f"  build {sol.build_seconds:.2f} s")
    print(f"  median wall time        {statistics.median(walls):.2f} s (min {min(walls):.2f}, max {max(walls):.2f})")
    print(f"  attacker NLP per round  {statistics.mean(a_t) * 1e3:.0f} ms, "
          f"{statistics.mean(a_it):.0f} IPOPT iterations")
    print(f"  defender BR per round   {statistics.mean(d_t) * 1e3:.0f} ms, "
          f"{statistics.mean(d_it):.0f} IPOPT iterations")
    print(f"  rounds (median)         {statistics.median(rounds)}")
    print(f"  P_d (median)            {statistics.median(pds):.4f}")
    share = 100 * statistics.median(exps) / statistics.median(pds)
    print(f"  exploitability (median) {statistics.median(exps):.4f} = {share:.1f}% of P_d")



def sites(args) -> None:
    """Part 2."""
    if args.sites > 0:
        seeds = range(args.first_seed, args.first_seed + args.sites)
        print(f"== convergence on {args.sites} random sites (Table I ranges, seeds {seeds[0]}..{seeds[-1]}, "
              f"delta {args.tolerance:g})")
        converged, times, expl, smallest = 0, [], [], []
        for seed in seeds:
            t0 = time.perf_counter()
            sol = solve_game(scenario(seed), SolverOptions(seed=seed, tolerance=args.tolerance))
            times.append(time.perf_counter() - t0)
            converged += sol.status == CONVERGED
            expl.append(sol.exploitability or 0.0)
            smallest.append(sol.min_relative_residual)
            print(f"  site {seed:2d}: {sol.status:<11} rounds {sol.rounds:3d} restarts {sol.reinitializations}"
                  f"  P_d {sol.detection_probability:.4f}  exploitability {expl[-1]:.4f}  {times[-1]:.1f} s"
                  f"  min residual/J {smallest[-1]:.1e}")
        print(f"  converged               {converged}/{args.sites} = {100 * converged / args.sites:.0f}%")
        at = ", ".join(f"{d:.0e}: {sum(r < d for r in smallest)}/{args.sites}" for d in SENSITIVITY_TOLERANCES)
        print(f"  converged at delta      {at}")
        print(f"  time per site           median {statistics.median(times):.1f} s, mean {statistics.mean(times):.1f} s")



def occlusion(site, seeds: int) -> None:
    """Part 3."""
    print("== occlusion on the case study")
    sol = solve_game(site, SolverOptions(seed=0))
    occluded = site.with_model(occlusion=True)
    pd_off = sol.detection_probability
    pd_on = detection_probability(cumulative_hazard(sol.path, sol.positions, occluded))
    print(f"  paper LNE pair (seed 0), no occlusion  P_d {pd_off:.4f}")
    print(f"  same pair, buildings block sight       P_d {pd_on:.4f} ({100 * (pd_on - pd_off) / pd_off:+.1f}%)")
    walls, cost = {False: [], True: []}, {False: [0.0, 0, 0.0, 0], True: [0.0, 0, 0.0, 0]}
    rounds = {False: 0, True: 0}
    for seed in range(seeds):
        for on in (False, True):
            t0 = time.perf_counter()
            s = solve_game(site, SolverOptions(seed=seed, occlusion=on))
            if on and seed == min(1, seeds - 1):
                jets_timing(occluded, s.path, s.positions, seed)
            walls[on].append(time.perf_counter() - t0)
            rounds[on] += s.rounds
            c = cost[on]
            c[0] += s.timings["attacker"]
            c[1] += sum(r.attacker_iterations for r in s.history)
            c[2] += sum(r.defender_seconds for r in s.history if r.round > 1)  # round 1 adds the perimeter scan
            c[3] += sum(r.defender_iterations for r in s.history if r.round > 1)
            if on:
                print(f"  seed {seed}: LNE with occlusion {walls[on][-1]:5.1f} s, {s.status}, {s.rounds} rounds "
                      f"({s.reinitializations} restarts), P_d {s.detection_probability:.4f}, global attacker P_d "
                      f"{s.global_detection_probability:.4f}; without occlusion {walls[False][-1]:.2f} s")
    per_round = {on: sum(walls[on]) / max(rounds[on], 1) for on in walls}
    print(f"  LNE with occlusion: median {statistics.median(walls[True]):.1f} s, max {max(walls[True]):.1f} s; "
          f"without: median {statistics.median(walls[False]):.2f} s ({seeds} seeds)")
    print(f"  per round of the alternation: {1e3 * per_round[True]:.0f} ms with occlusion ({rounds[True]} rounds) "
          f"against {1e3 * per_round[False]:.0f} ms without ({rounds[False]} rounds), "
          f"{per_round[True] / per_round[False]:.1f}x")
    per = {on: (1e3 * c[0] / max(c[1], 1), 1e3 * c[2] / max(c[3], 1)) for on, c in cost.items()}
    print(f"  per IPOPT iteration: attacker {per[True][0]:.2f} ms against {per[False][0]:.2f} ms without occlusion "
          f"({per[True][0] / per[False][0]:.1f}x), defender {per[True][1]:.2f} against {per[False][1]:.2f} ms "
          f"({per[True][1] / per[False][1]:.1f}x)")


def timed(site, options: SolverOptions):
    """(wall s, CPU s of this process, solution) of one solve, solver build included."""
    t0, c0 = time.perf_counter(), time.process_time()
    sol = solve_game(site, options)
    return time.perf_counter() - t0, time.process_time() - c0, sol


def held_out(args) -> None:
    """Part 4: each site occluded and unoccluded, side by side, CPU time beside wall time (the machine is shared)."""
    if args.held_out_quick:
        from segame_planner.site import parse_site
        from segame_testing.sites import tiny_site_dict

        sites = [("tiny", parse_site(tiny_site_dict(steps=8)))]
        print("== the tiny test site (--held-out-quick), occlusion on and off, one core")
    else:
        pool = HELD_OUT_SEEDS if args.held_out_set == "held-out" else TUNING_SEEDS
        seeds = list(pool)[args.held_out_offset:args.held_out_offset + args.held_out_sites]
        sites = [(str(seed), scenario(seed)) for seed in seeds]
        print(f"== {args.held_out_set} Table I sites (seeds {seeds[0]}..{seeds[-1]}), occlusion on and off, one core")
    print(f"  load average before {' '.join(open('/proc/loadavg').read().split()[:3])} (a shared machine: wall time is "
          f"loaded, CPU time is this process's)")
    runs: dict[bool, list] = {False: [], True: []}
    for name, site in sites:
        line = []
        for on in (False, True):
            wall, cpu, sol = timed(site, SolverOptions(seed=0, occlusion=on))
            runs[on].append((wall, cpu))
            r = sol.robust
            exploitability = "-" if sol.exploitability is None else f"{sol.exploitability:.4f}"
            robust = "" if r is None else (f" robust P_d {r.start_detection_probability:.4f} -> "
                                           f"{r.detection_probability:.4f} in {r.rounds} rounds "
                                           f"{r.seconds:.1f} s (per round {' '.join(f'{v:.4f}' for v in r.levels)}; "
                                           f"{r.stop})")
            line.append(f"{'on ' if on else 'off'} CPU {cpu:5.1f} s wall {wall:6.1f} s {sol.status:<11} "
                        f"{sol.rounds:3d} rounds {sol.reinitializations} restarts P_d {sol.detection_probability:.4f}"
                        f" exploitability {exploitability} global attacker {sol.timings['global']:.1f} s{robust}")
        ratio = runs[True][-1][1] / runs[False][-1][1]
        print(f"  site {name}: " + " | ".join(line) + f" | CPU on/off {ratio:.1f}x", flush=True)
    print(f"  load average after {' '.join(open('/proc/loadavg').read().split()[:3])}")
    for label, index in (("CPU", 1), ("wall", 0)):
        on, off = ([r[index] for r in runs[v]] for v in (True, False))
        ratios = [a / b for a, b in zip(on, off, strict=True)]
        print(f"  {label}: occluded max {max(on):.1f} s, median {statistics.median(on):.1f} s, "
              f"{sum(w <= 30.0 for w in on)}/{len(on)} within 30 s; unoccluded max {max(off):.1f} s, median "
              f"{statistics.median(off):.1f} s; occluded / unoccluded max {max(ratios):.1f}x, median "
              f"{statistics.median(ratios):.1f}x, {sum(r <= 3.0 for r in ratios)}/{len(ratios)} within 3x")


def run_child(argv: list[str]) -> tuple[float, float, int, str]:
    """(wall s, CPU s of the child: user + sys, exit code, its output) of one process; the children's CPU totals
    before and after it (it is the only child running) are its CPU."""
    import resource
    import subprocess

    def children_cpu() -> float:
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        return usage.ru_utime + usage.ru_stime

    c0, t0 = children_cpu(), time.perf_counter()
    proc = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, check=False)
    return time.perf_counter() - t0, children_cpu() - c0, proc.returncode, proc.stdout


def cli_timing(repeats: int) -> None:
    """Part 6."""
    import re
    import shutil
    import tempfile

    exe = shutil.which("segame")
    if exe is None:
        raise SystemExit("bench_solver: `segame` is not on PATH (source scripts/env.sh)")
    print(f"== the installed CLI ({exe}), {repeats} run(s) each; load average "
          f"{' '.join(open('/proc/loadavg').read().split()[:3])}")
    with tempfile.TemporaryDirectory() as tmp:
        runs = (("segame --help", [exe, "--help"], 0),
                ("segame solve MISSING.yaml (refused)", [exe, "solve", f"{tmp}/missing.yaml"], 2),
                ("segame solve case_study --out FILE", [exe, "solve", "case_study", "--out", f"{tmp}/cs.json"], 0))
        for label, argv, expected in runs:
            walls, cpus, solves = [], [], []
            for _ in range(repeats):
                wall, cpu, code, output = run_child(argv)
                if code != expected:
                    raise SystemExit(f"bench_solver: {label} exited {code}, expected {expected}:\n{output}")
                walls.append(wall)
                cpus.append(cpu)
                found = re.search(r"solve time\s+([0-9.]+) s", output)
                if found:
                    solves.append(float(found.group(1)))
            solve = f"; solve time it prints {', '.join(f'{v:.2f}' for v in solves)} s" if solves else ""
            print(f"  {label}: wall {', '.join(f'{v:.2f}' for v in walls)} s, CPU {', '.join(f'{v:.2f}' for v in cpus)}"
                  f" s{solve}")
    print(f"  load average after {' '.join(open('/proc/loadavg').read().split()[:3])}")


CLI_PHASES = """
import os, sys, tempfile, time
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # both as segame_planner.cli sets them before its imports
os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
marks = [time.process_time()]
def mark(name):
    marks.append(time.process_time())
    print(f"  {name:<44} {marks[-1] - marks[-2]:.3f} s CPU")
import numpy; mark("import numpy")
import pydantic; mark("import pydantic")
import yaml; mark("import yaml")
import segame_common.site_schema; mark("import segame_common.site_schema")
from segame_planner.site import bundled_site, load_site; from segame_planner.options import parse_options
mark("import segame_planner.site, .options")
import casadi; mark("import casadi")
from segame_planner.bilevel import GameSolver; from segame_planner.records import summary_text
from segame_planner.solution_io import write_solution; mark("import the solver's modules")
site = load_site(bundled_site("case_study")); options = parse_options({}); mark("read the site and the options")
solver = GameSolver(site, options); mark("build the solvers (NLPs, lattice)")
solution = solver.solve(); mark("solve")
summary_text(solution)
with tempfile.TemporaryDirectory() as tmp:
    write_solution(solution, os.path.join(tmp, "cs.json"))
mark("summary and solution file")
print(f"  total {marks[-1] - marks[0]:.3f} s CPU (the interpreter's own start not included); the solve's parts "
      + ", ".join(f"{k} {v:.3f}" for k, v in solution.timings.items()) + " s wall", flush=True)
import gc; gc.freeze()  # as bin/segame exits
"""


def cli_phases() -> None:
    """Part 7."""
    import re
    import sys

    print(f"== the case-study CLI's CPU by import and step, one child process; load average "
          f"{' '.join(open('/proc/loadavg').read().split()[:3])}")
    wall, cpu, code, output = run_child([sys.executable, "-c", CLI_PHASES])
    if code != 0:
        raise SystemExit(f"bench_solver: the CLI phases' child exited {code}:\n{output}")
    print(output, end="")
    inside = float(re.search(r"total ([0-9.]+) s CPU", output).group(1))
    print(f"  the interpreter's start and exit {cpu - inside:.3f} s CPU (the child's user + sys {cpu:.3f} s, "
          f"wall {wall:.3f} s)")


def jets_timing(site, path, positions, seed: int) -> None:
    """The occluded J with both gradients and one Hessian (hazard_jets), and J alone (model.cumulative_hazard), at
    one LNE pair: the least of 7 batches of 20 evaluations each [ms]."""
    consts = sensor_constants(site)
    cos_h, sin_h = headings(consts, site.mission.step_times[:-1])
    points = path[:site.mission.steps]

    def least(evaluate) -> float:
        evaluate()
        batches = []
        for _ in range(7):
            t0 = time.perf_counter()
            for _ in range(20):
                evaluate()
            batches.append((time.perf_counter() - t0) / 20)
        return 1e3 * min(batches)

    jets = {wrt: least(lambda wrt=wrt: hazard_jets(points, cos_h, sin_h, positions, consts, site, wrt=wrt))
            for wrt in (POINTS, SENSORS)}
    alone = least(lambda: cumulative_hazard(path, positions, site, consts))
    print(f"  at seed {seed}'s occluded LNE: J with both gradients and the Hessian in the points "
          f"{jets[POINTS]:.2f} ms, in the sensors {jets[SENSORS]:.2f} ms; J alone {alone:.2f} ms")


def timed_solve(site) -> tuple[float, object]:
    t0 = time.perf_counter()
    sol = solve_game(site, SolverOptions(seed=0))
    return time.perf_counter() - t0, sol


def scale(case) -> None:
    """Part 5: the 1 km site, then solve time against N and M on the case study."""
    import yaml
    from segame_planner.site import parse_site

    print("== 1 km x 1 km site (bundled kilometre.yaml), full solve, seed 0")
    wall, sol = timed_solve(load_site(bundled_site("kilometre")))
    print(f"  {sol.status} {wall:.1f} s  rounds {sol.rounds} restarts {sol.reinitializations}"
          f"  P_d {sol.detection_probability:.4f}  global attacker P_d {sol.global_detection_probability:.4f}"
          f"  timings {', '.join(f'{k} {v:.1f} s' for k, v in sol.timings.items())}")
    doc = yaml.safe_load(bundled_site("case_study").read_text())
    by_n, by_m = [], []
    for n in (50, 100, 200, 300):
        wall, sol = timed_solve(parse_site({**doc, "attacker": {**doc["attacker"], "steps": n}}))
        by_n.append((n, wall))
        print(f"  case study N = {n:3d}: {wall:.2f} s, {sol.status}, rounds {sol.rounds}")
    for m in (2, 4, 6, 8, 10):
        sensors = doc["sensors"][:m // 2] + doc["sensors"][5:5 + m - m // 2]
        wall, sol = timed_solve(parse_site({**doc, "sensors": sensors}))
        by_m.append((m, wall))
        print(f"  case study M = {m:2d}: {wall:.2f} s, {sol.status}, rounds {sol.rounds}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    for ax, data, label in ((axes[0], by_n, "steps N (M = 10)"), (axes[1], by_m, "sensors M (N = 100)")):
        ax.plot(*zip(*data, strict=True), "o-")
        ax.set_xlabel(label)
        ax.set_ylabel("full solve [s]")
        ax.grid(alpha=0.3)
    fig.suptitle("case study: solve time, one core, seed 0 (one run per point)")
    fig.tight_layout()
    os.makedirs("out", exist_ok=True)
    fig.savefig("out/solver_scaling.png", dpi=110)
    print("  wrote out/solver_scaling.png")


if __name__ == "__main__":
    main()
