"""`segame export`'s parser: registered as an entry point (setup.py), so `segame --help` loads it; the export
itself (numpy, CasADi, pydantic, matplotlib, pyproj) is imported only when the command runs."""

from __future__ import annotations


def cmd_export(args) -> int:
    from .export import cmd_export as run

    return run(args)


def add_export_parser(sub) -> None:
    e = sub.add_parser("export", help="write GeoJSON and a one-page deployment sheet (PDF) of a solution")
    e.add_argument("solution", help="solution JSON from `segame solve --out`")
    e.add_argument("--site", required=True, help="the site YAML the solution was solved on")
    e.add_argument("--out", required=True, help="directory to write into (created)")
    e.set_defaults(func=cmd_export)
