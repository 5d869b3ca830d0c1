#!/usr/bin/env python3
"""`segame calibrate-model` on records drawn from known constants: the fitted constants beside the drawn ones.

The records are one frame per plan step of the site's first directional sensor, at distances uniform over
1 m .. 2.5 R and off-axis angles uniform over 0 .. 0.7 theta, each a hit with the model's K under the drawn
constants (segame_planner's sensor_hazard, so the fit is checked against the planner's own formula). The
figures say how well the fit recovers constants and what the command costs; they say nothing about how well
the model describes the real detector (that needs a flight's record, segame_trial/frames.py).

    python scripts/bench/bench_calibrate.py                       # 20000 frames, ~6 s of CPU
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from segame_planner.cli import main as segame
from segame_planner.cli import resolve_site
from segame_planner.model import sensor_constants, sensor_hazard
from segame_planner.site import load_site

DRAWN = {"peak_detection": 0.3, "decay_at_range": 0.2, "fov_sharpness": 5.0}


def write_records(path: Path, site_name: str, frames: int, seed: int) -> None:
    site = load_site(resolve_site(site_name)).with_model(**DRAWN)
    j = next(i for i, s in enumerate(site.sensors) if s.directional)
    sensor, consts = site.sensors[j], sensor_constants(site)
    rng = np.random.default_rng(seed)
    d = rng.uniform(1.0, 2.5 * sensor.range, frames)
    gamma = rng.uniform(0.0, 0.7 * sensor.fov, frames)
    k = -np.expm1(-sensor_hazard(d * np.cos(gamma), d * np.sin(gamma), 0.0, 0.0, 1.0, 0.0, j, consts, site))
    hit = rng.random(frames) < k
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["camera_id", "time_s", "range_m", "off_axis_rad", "hit"])
        w.writerows([sensor.id, i * site.mission.dt, d[i], gamma[i], int(hit[i])] for i in range(frames))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--site", default="case_study")
    ap.add_argument("--frames", type=int, default=20_000)
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        records, out = Path(tmp) / "records.csv", Path(tmp) / "model.yaml"
        write_records(records, args.site, args.frames, args.seed)
        cpu, wall = time.process_time(), time.perf_counter()
        rc = segame(["calibrate-model", args.site, str(records), "--out", str(out)])
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        if rc != 0:
            return rc
        doc = yaml.safe_load(out.read_text())
    print(f"\n{args.frames} frames of {args.site}, seed {args.seed}: CPU {cpu:.1f} s, wall {wall:.1f} s, "
          f"load {Path('/proc/loadavg').read_text().split()[0]}")
    print("| constant | drawn | fitted +- SE | (fitted - drawn) / SE |\n|---|---|---|---|")
    for name, value in DRAWN.items():
        fit, se = doc["model"][name], doc["fit"]["standard_errors"][name]
        print(f"| {name} | {value} | {fit:.4g} +- {se:.2g} | {(fit - value) / se:+.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
