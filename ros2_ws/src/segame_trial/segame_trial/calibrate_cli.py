"""`segame calibrate-model`: the detection model's constants fitted to a hit/miss record, as a site-file section.

    segame calibrate-model SITE RECORDS.csv --out calibrated.yaml [--dt S] [--fit-sigma]

RECORDS.csv (header row) has one row per frame per camera: `camera_id` (the site's sensor id), `time_s` [s],
`range_m` (camera to drone [m]), `off_axis_rad` (angle between the camera's heading and the drone [rad]) and
`hit` (1 when the detector's confirmed sighting of that frame matched truth, else 0). Frames are folded into
steps of the site's dt (or --dt) before the fit (segame_trial/calibration.py says why). The output's `model:`
mapping is what a site file's `model:` section takes; `fit:` holds standard errors, log-likelihoods and the
calibration tables. Errors are one line naming the file, row and field.
"""

from __future__ import annotations

import argparse
import csv
import sys

MAX_ROWS = 10_000_000
EXIT_OK, EXIT_BAD_INPUT = 0, 2  # the `segame` CLI's codes
COLUMNS = ("camera_id", "time_s", "range_m", "off_axis_rad", "hit")


def read_records(path: str) -> list:
    from segame_common.validation import validate

    from .calibration import FrameRecord
    from .record_schema import RecordRow

    records = []
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise ValueError(f"{path}: header lacks {', '.join(missing)}")
            for line, row in enumerate(reader, start=2):
                if line > MAX_ROWS:
                    raise ValueError(f"{path}: more than {MAX_ROWS} rows")
                r = validate(RecordRow, row, prefix=f"{path}:{line}")
                records.append(FrameRecord(r.camera_id, r.time_s, r.range_m, r.off_axis_rad, bool(r.hit)))
    except OSError as exc:
        raise ValueError(f"{path}: {exc.strerror}") from None
    if not records:
        raise ValueError(f"{path}: no rows")
    return records


def fit_document(fit) -> dict:
    """The YAML document: `model:` for the site file, `fit:` for the reader."""
    tables = {by: [{"trials": b.trials, "predicted": round(b.predicted, 6), "observed": round(b.observed, 6)}
                   for b in rows] for by, rows in fit.tables.items()}
    return {
        "model": {k: float(v) for k, v in fit.params.items()},
        "fit": {
            "standard_errors": fit.standard_errors,
            "log_likelihood": fit.log_likelihood,
            "null_log_likelihood": fit.null_log_likelihood,
            "trials": fit.trials,
            "hits": fit.hits,
            "converged": fit.converged,
            "at_bound": dict(fit.at_bound),
            "chi_square_p": fit.chi_square_p,
            "calibration_tables": tables,
        },
    }


def cmd_calibrate(args: argparse.Namespace) -> int:
    import yaml
    from segame_planner.cli import resolve_site
    from segame_planner.site import load_site

    from .calibration import FITTED, Camera, fit_model, fold_into_steps

    site = load_site(resolve_site(args.site))
    try:
        records = read_records(args.records)
        cameras = {s.id: Camera(s.range, s.fov, s.directional) for s in site.sensors}
        trials = fold_into_steps(records, cameras, args.dt or site.mission.dt)
    except ValueError as exc:
        print(f"segame calibrate-model: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    fit = fit_model(trials, {n: getattr(site.model, n) for n in FITTED}, fit_sigma=args.fit_sigma)
    doc = fit_document(fit)
    with open(args.out, "w") as f:
        yaml.safe_dump(doc, f, sort_keys=False)
    for name in fit.standard_errors:
        print(f"{name:16s} {fit.params[name]:.6g} +- {fit.standard_errors[name]:.2g}")
    for name, side in fit.at_bound.items():
        print(f"{name:16s} {fit.params[name]:.6g} at the site schema's {side} bound (the record pushes it past; "
              "no standard error)")
    print(f"log-likelihood   {fit.log_likelihood:.2f} (constant rate {fit.null_log_likelihood:.2f}), "
          f"{fit.trials} steps, {fit.hits} hits")
    for by, p in fit.chi_square_p.items():
        print(f"calibration by {by}: Hosmer-Lemeshow p = {p:.3g}")
    if not fit.converged:
        print("segame calibrate-model: warning: the optimiser did not converge", file=sys.stderr)
    return EXIT_OK


def add_calibrate_parser(sub) -> None:
    p = sub.add_parser("calibrate-model", help="fit the detection model to the detector's hit/miss record")
    p.add_argument("site", help="site YAML file, or a bundled site name (its sensors' range and FOV, its dt)")
    p.add_argument("records", help="CSV: camera_id, time_s, range_m, off_axis_rad, hit (one row per frame)")
    p.add_argument("--out", required=True, help="write the model section and the fit (YAML) here")
    p.add_argument("--dt", type=float, help="step [s] the frames are folded into (default: the site's dt)")
    p.add_argument("--fit-sigma", action="store_true", help="fit sigma too (needs records far past the range)")
    p.set_defaults(func=cmd_calibrate)
