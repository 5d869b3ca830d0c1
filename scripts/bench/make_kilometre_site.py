#!/usr/bin/env python3
"""Writes the bundled 1 km x 1 km scale site, ros2_ws/src/segame_planner/sites/kilometre.yaml.

  scripts/bench/make_kilometre_site.py [--seed 7] [--out ros2_ws/src/segame_planner/sites/kilometre.yaml]

30 rectangular buildings 30-60 m on a side, centred on a 160 m grid jittered by up to 20 m (the six
grid points nearest the start and goal corners stay open); 20 directional sensors (range 120 m,
FOV 40 deg, half-sweep 45 deg, |pan rate| 4-8 deg/s) and 20 omni sensors (range 100 m) on them;
v_max 10 m/s, horizon 300 s, N = 300, start (10, 10), goal (990, 990). Seeded: the same seed writes
the same file.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import yaml

GRID = 160.0  # building grid spacing [m]
JITTER = 20.0  # largest shift of a building centre [m]
SIDES = (30.0, 60.0)  # building side lengths [m]


def kilometre_site(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    slots = [(GRID * (i + 0.5), GRID * (j + 0.5)) for i in range(6) for j in range(6)]
    slots.sort(key=lambda c: min(np.hypot(c[0], c[1]), np.hypot(1000 - c[0], 1000 - c[1])))
    buildings = []
    for k, (cx, cy) in enumerate(slots[6:]):
        x, y = cx + float(rng.uniform(-JITTER, JITTER)), cy + float(rng.uniform(-JITTER, JITTER))
        w, h = (float(v) for v in rng.uniform(*SIDES, size=2) / 2.0)
        buildings.append({"id": f"b{k:02d}", "vertices": [[round(x - w, 2), round(y - h, 2)],
                                                          [round(x + w, 2), round(y - h, 2)],
                                                          [round(x + w, 2), round(y + h, 2)],
                                                          [round(x - w, 2), round(y + h, 2)]]})
    hosts = rng.permutation(len(buildings))
    sensors = []
    for i in range(20):
        rate = float(rng.choice([-1.0, 1.0]) * rng.uniform(4.0, 8.0))
        sensors.append({"id": f"d{i:02d}", "kind": "directional", "building": buildings[hosts[i % 30]]["id"],
                        "psi0_deg": round(float(rng.uniform(0.0, 360.0)), 1), "pan_rate_deg_s": round(rate, 2)})
    for i in range(20):
        sensors.append({"id": f"o{i:02d}", "kind": "omni", "building": buildings[hosts[(i + 20) % 30]]["id"]})
    return {
        "name": "kilometre", "frame_id": "map",
        "map": {"x_min": 0.0, "x_max": 1000.0, "y_min": 0.0, "y_max": 1000.0},
        "attacker": {"start": [10.0, 10.0], "goal": [990.0, 990.0], "max_speed": 10.0, "horizon": 300.0,
                     "steps": 300, "launch_offset": 0.0, "clearance": 2.0},
        "model": {"sigma": 0.01, "decay_at_range": 0.1, "peak_detection": 0.01, "fov_sharpness": 4.0,
                  "boundary_epsilon": 0.5, "occlusion": False},
        "sensor_types": {"directional": {"range": 120.0, "fov_deg": 40.0, "half_sweep_deg": 45.0},
                         "omni": {"range": 100.0}},
        "buildings": buildings, "sensors": sensors,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--out", default="ros2_ws/src/segame_planner/sites/kilometre.yaml")
    args = ap.parse_args()
    header = ("# 1 km x 1 km scale site, written by scripts/bench/make_kilometre_site.py "
              f"--seed {args.seed} (do not edit:\n"
              "# rerun the script). Schema: docs/site-format.md. Units: metres, seconds, degrees where _deg.\n")
    Path(args.out).write_text(header + yaml.safe_dump(kilometre_site(args.seed), sort_keys=False,
                                                      default_flow_style=None, width=120))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
