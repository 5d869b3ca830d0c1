"""`segame trial-report`: the HTML page of a `segame trial` folder (trial_report.py). Registered in the `segame`
CLI's command group; nothing heavy is imported until the command runs (`segame --help` stays light)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

EXIT_OK, EXIT_BAD_INPUT = 0, 2


def add_trial_report_parser(sub) -> None:
    p = sub.add_parser("trial-report", help="one HTML page of a trial: predicted against empirical P_d, maps, "
                                            "bearing errors, camera timelines")
    p.add_argument("site", help="the trial's site (file or bundled name)")
    p.add_argument("out", help="the trial's folder (records.jsonl, solution.json, flights/*/flight.mcap)")
    p.add_argument("--html", help="the page (default: DIR/report.html)")
    model = p.add_mutually_exclusive_group()
    model.add_argument("--calibrated", help="a `segame calibrate-model` output for the calibrated column "
                                            "(default: DIR/calibrated.yaml when there is one)")
    model.add_argument("--no-calibrated", action="store_true", help="no calibrated column")
    p.add_argument("--title", default="", help="the page's title (default: trial DIR)")
    p.set_defaults(func=cmd_trial_report)


def cmd_trial_report(args: argparse.Namespace) -> int:
    from .trial_report import write_trial_report

    out = Path(args.out)
    page = Path(args.html) if args.html else out / "report.html"
    default = out / "calibrated.yaml"
    model = None if args.no_calibrated else Path(args.calibrated) if args.calibrated else \
        default if default.exists() else None
    try:
        notes = write_trial_report(args.site, out, page, model, args.title)
    except (ValueError, OSError) as exc:
        print(f"segame trial-report: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for note in notes:
        print(f"segame trial-report: {note}", file=sys.stderr)
    print(f"segame trial-report: {page}")
    return EXIT_OK
