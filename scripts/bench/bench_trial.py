"""The trial's floors (issue 31): `segame trial` flown on a site, then, from its records, the table the floors
ask for: flights detected among those where truth had the drone in view >= 4 px for >= 2 s, the pooled live
bearing RMS, predicted against empirical P_d per scenario (site and calibrated models), wall time per flight.

  python scripts/bench/bench_trial.py [--site airfield] [--flights 10] [--out out/bench_trial]
      [--width 640 --height 360 --fps 10] [--scenario '(a0,d0)' ...]

`--site short` is the short trial's one-camera site (segame_testing). The trial folder is kept: a rerun with
the same --out flies only what is missing, then prints the table over every recorded flight. Run from the
repository after `source scripts/env.sh`; every node runs under `nice`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[2]


def site_argument(name: str, out: Path) -> str:
    if name != "short":
        return name
    from segame_testing.sites import short_trial_site_dict

    path = out / "short_trial.yaml"
    path.write_text(yaml.safe_dump(short_trial_site_dict()))
    return str(path)


def floors(records: list[dict]) -> list[str]:
    from segame_trial.scoring import IN_VIEW_SECONDS
    from segame_trial.trial import FlightRecord, records_in_view

    found = records_in_view(FlightRecord.model_validate(r) for r in records)
    matched = sum(r["matched"] for r in records)
    rms = math.sqrt(sum((r["bearing_rms"] or 0.0) ** 2 * r["matched"] for r in records) / matched) if matched else None
    walls = [r["wall"] for r in records if r.get("wall")]
    lines = ["| floor | asked | measured |", "|---|---|---|"]
    share = f"{found.detected}/{found.in_view} ({100.0 * found.fraction:.0f}%)" if found.in_view else \
        "no flight in view"
    lines.append(f"| flights in view >= 4 px for >= {IN_VIEW_SECONDS:g} s in one stretch, detected | >= 90% | "
                 f"{share} |")
    lines.append(f"| live bearing RMS over {matched} matched sightings | <= 0.5 deg | "
                 f"{'-' if rms is None else f'{math.degrees(rms):.3f} deg'} |")
    if walls:
        forty = 40 * np.mean(walls) / 60
        lines.append(f"| wall time per flight (start-up, flight, stop) | 40 flights <= 60 min | median "
                     f"{np.median(walls):.1f} s, max {max(walls):.1f} s; 40 flights ~ {forty:.0f} min |")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--site", default="airfield", help="a site file, a bundled name, or 'short'")
    ap.add_argument("--flights", type=int, default=10)
    ap.add_argument("--out", default=str(REPO / "out" / "bench_trial"))
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=360)
    ap.add_argument("--fps", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scenario", action="append", default=[], help="fly only these scenarios (repeatable)")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    argv = ["nice", "-n", "10", sys.executable, "-m", "segame_planner.cli", "trial", site_argument(args.site, out),
            "--flights", str(args.flights), "--out", str(out), "--width", str(args.width), "--height",
            str(args.height), "--fps", str(args.fps), "--seed", str(args.seed), "--quiet"]
    for name in args.scenario:
        argv += ["--scenario", name]
    t0 = time.monotonic()
    proc = subprocess.run(argv, text=True, capture_output=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    wall = time.monotonic() - t0
    sys.stderr.write(proc.stderr[-4000:])
    records_file = out / "records.jsonl"
    records = [json.loads(line) for line in records_file.read_text().splitlines()] if records_file.exists() else []
    print(f"{args.site}: {len(records)} flights recorded in {out}; this run {wall:.0f} s wall, exit "
          f"{proc.returncode}; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} cores")
    print(proc.stdout.strip())
    print()
    print("\n".join(floors(records)))
    return 0 if records else 1


if __name__ == "__main__":
    sys.exit(main())
