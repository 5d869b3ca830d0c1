"""`segame detect-train`'s parser (clutter_train.py does the work): `segame --help` loads this module only, not
OpenCV, the detector or scikit-learn."""

from __future__ import annotations

import argparse

from .cli_errors import reporting


def add_train_parser(sub) -> None:
    d = sub.add_parser("detect-train", help="fit the detector's clutter classifier on proposal logs")
    d.add_argument("--logs", nargs="+", required=True, help="proposal logs (.npz) or folders of them")
    d.add_argument("--out", required=True, help="model file to write (JSON)")
    d.add_argument("--card", default="", help="model card to write (Markdown)")
    d.add_argument("--seed", type=int, default=0)
    d.set_defaults(func=run_reporting)


def run_reporting(args: argparse.Namespace) -> int:
    """clutter_train.run, with logs it refuses told in one line (exit 2)."""
    from .clutter_train import run

    return reporting(run, args)
