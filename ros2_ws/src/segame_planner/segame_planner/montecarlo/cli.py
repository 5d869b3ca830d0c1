"""`segame montecarlo run | summary`.

The subcommand's flags come from the scenario ranges and the solver's defaults, whose modules take most of a
second to import: `segame` registers a stand-in that takes the rest of the command line, and the real parser
is built only when `segame montecarlo ...` runs, so `segame --help` and the other subcommands never pay for it.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import fields, replace
from pathlib import Path

HELP = "the paper's Monte Carlo study (Table II, Fig. 5)"
# the stand-in treats no argument as an option of its own: every one goes to the real parser, --help included
NO_OPTIONS = "\x01"


def add_montecarlo_parser(sub) -> None:
    """The stand-in `montecarlo` subcommand: its help line, and the rest of the arguments for cmd_montecarlo."""
    stand_in = sub.add_parser("montecarlo", help=HELP, add_help=False, prefix_chars=NO_OPTIONS)
    stand_in.add_argument("arguments", nargs=argparse.REMAINDER)
    stand_in.set_defaults(func=cmd_montecarlo)


def cmd_montecarlo(args: argparse.Namespace) -> int:
    """Build the real `segame montecarlo` parser, parse the arguments the stand-in took, and run the command."""
    parser = argparse.ArgumentParser(prog="segame montecarlo", description=HELP)
    build_montecarlo_parser(parser)
    inner = parser.parse_args(args.arguments)
    return inner.func(inner)


def build_montecarlo_parser(mc: argparse.ArgumentParser) -> None:
    from .runner import StudyConfig
    from .scenario import ScenarioRanges

    mcs = mc.add_subparsers(dest="mc_command", required=True)
    run = mcs.add_parser("run", help="run (or resume) trials; finished trials are skipped")
    run.add_argument("--trials", type=int, default=500)
    run.add_argument("--out", required=True, help="CSV file, appended as trials finish")
    run.add_argument("--first-seed", type=int, default=0)
    run.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="local processes (default: all cores)")
    run.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (instead of --workers)")
    run.add_argument("--scheduler-timeout", type=float, default=10.0,
                     help="[s] to reach the scheduler before giving up")
    run.add_argument("--max-rounds", type=int, default=StudyConfig.max_rounds)
    run.add_argument("--max-reinitializations", type=int, default=StudyConfig.max_reinitializations)
    run.add_argument("--descent-rounds", type=int, default=StudyConfig.descent_rounds,
                     help="rounds of the last-resort descent start (0 = off)")
    run.add_argument("--tolerance", type=float, default=StudyConfig.tolerance,
                     help="delta of the stopping rule (relative residual) [1/m]; the paper's is 1e-5")
    defaults = ScenarioRanges()
    for f in fields(ScenarioRanges):
        run.add_argument("--" + f.name.replace("_", "-"), type=type(getattr(defaults, f.name)),
                         default=getattr(defaults, f.name))
    run.add_argument("--round-budget", type=int, default=StudyConfig.round_budget,
                     help="Alg. 1's rounds over all starts of one trial; past it the trial returns as without a "
                          "stationary pair, marked in round_budget_spent (0 = none)")
    run.add_argument("--schedule-rounds", type=int, default=StudyConfig.schedule_rounds,
                     help="rounds of the joint alternation (the defender chooses its sweeps too) from the "
                          "fixed-sweep equilibrium (0 = not played)")
    run.add_argument("--schedule-robust-rounds", type=int, default=StudyConfig.schedule_robust_rounds,
                     help="double-oracle rounds of its robust placement (0 = none)")
    run.add_argument("--schedule-robust-settled", type=float, default=StudyConfig.schedule_robust_settled,
                     help="the robust rounds end once their best level is within this fraction of their path set's "
                          "least value (0 = they always run out)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=cmd_run)
    summ = mcs.add_parser("summary", help="print Table II and write the figures")
    summ.add_argument("file")
    summ.add_argument("--figures", help="directory for the boxplot and baseline figures")
    summ.set_defaults(func=cmd_summary)


def cmd_run(args: argparse.Namespace) -> int:
    from ..site import SiteError
    from .runner import StudyConfig, StudyFileError, run_study
    from .scenario import ScenarioRanges

    ranges = replace(ScenarioRanges(), **{f.name: getattr(args, f.name) for f in fields(ScenarioRanges)})
    config = StudyConfig(ranges=ranges, max_rounds=args.max_rounds, max_reinitializations=args.max_reinitializations,
                         descent_rounds=args.descent_rounds, tolerance=args.tolerance,
                         schedule_rounds=args.schedule_rounds, schedule_robust_rounds=args.schedule_robust_rounds,
                         round_budget=args.round_budget, schedule_robust_settled=args.schedule_robust_settled)
    if args.workers < 1:
        raise SiteError("--workers", f"must be >= 1, got {args.workers}")
    if not 0.0 < args.scheduler_timeout < 3600.0:
        raise SiteError("--scheduler-timeout", f"must be in (0, 3600) s, got {args.scheduler_timeout}")
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=args.trials, unit="trial", file=sys.stderr, dynamic_ncols=True)

    def progress(record: dict, done: int, todo: int) -> None:
        if bar is not None:
            if bar.n == 0 and todo < args.trials:
                bar.update(args.trials - todo)
            bar.update(1)
            bar.set_postfix(status=record["status"], seed=record["seed"])

    t0 = time.perf_counter()
    try:
        ran = run_study(Path(args.out), args.trials, config, args.first_seed, args.workers, args.scheduler,
                        progress, scheduler_timeout=args.scheduler_timeout)
    except SiteError:
        raise
    except (StudyFileError, ValueError) as exc:
        raise SiteError("montecarlo", str(exc)) from None
    finally:
        if bar is not None:
            bar.close()
    print(f"segame: {ran} trials run in {time.perf_counter() - t0:.1f} s; results in {args.out}")
    return 0


def cmd_summary(args: argparse.Namespace) -> int:
    from ..site import SiteError
    from .runner import read_records
    from .summary import summary_lines, write_figures

    path = Path(args.file)
    if not path.exists():
        raise SiteError("montecarlo summary", f"{path} does not exist; run `segame montecarlo run --out {path}` first")
    records = read_records(path)
    print("\n".join(summary_lines(records)))
    if args.figures and records:
        for p in write_figures(records, Path(args.figures)):
            print(f"wrote {p}")
    return 0
