#!/usr/bin/env python3
"""Why the shipped clutter model (segame_detector/models/clutter_model.json) scores a slow drone low: renders the
live bench's two-camera view (320x180, 30 deg, 10 fps, through libx264; a drone 3.8 m away before a plain wall,
14 px across) with the drone hovering, then crossing at 0.05 m/s, puts it through the detector with the model, and
prints the drone's track features every `--every` scored frames with each feature's contribution to the trees'
log-odds (the change of the node value along the decision path, summed per feature: Saabas's attribution). With
--logs, the training split's drone and clutter tracks (proposal logs, record_proposals.py) are replayed and each
feature's quantiles printed beside the slow drone's median. Training-split logs only (others are refused).

  python scripts/bench/diagnose_clutter_model.py [--logs DIR_OR_NPZ ...] [--model FILE] [--seconds 8] [--every 8]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
from segame_detector.clutter_model import DEFAULT_MODEL, FEATURES, load_clutter_model
from segame_detector.detector import Detector, DetectorConfig
from segame_detector.intrinsics import CameraGeometry
from segame_detector.proposal_log import read_log
from segame_detector.replay import replay
from segame_sim.render.clips import ClipSpec, _codec, _roundtrip
from segame_sim.render.frame import Exposure, render_frame
from segame_sim.render.pinhole import PinholeCamera
from segame_sim.world.objects import Clutter, Drone, Prism


def contributions(spec: dict, x: np.ndarray) -> tuple[float, np.ndarray]:
    """(the trees' log-odds with every split's change left out, each feature's summed change along the path)."""
    per_feature = np.zeros(len(FEATURES))
    base = spec["init"]
    for tree in spec["trees"]:
        node = 0
        base += spec["learning_rate"] * tree["value"][0]
        while tree["feature"][node] >= 0:
            f = tree["feature"][node]
            child = tree["left"][node] if x[f] <= tree["threshold"][node] else tree["right"][node]
            per_feature[f] += spec["learning_rate"] * (tree["value"][child] - tree["value"][node])
            node = child
    return base, per_feature


def slow_drone_rows(model, crossing_speed: float, seconds: float) -> list[tuple[float, np.ndarray]]:
    """(time, features) of every scored track extended by the drone's blob."""
    width, height, fps = 320, 180, 10
    camera = PinholeCamera(width, height, math.radians(30.0), (0.0, 0.0, 4.0), 0.0, 0.0)
    wall = [Prism(np.array([[12.0, -8.0], [14.0, -8.0], [14.0, 8.0], [12.0, 8.0]]), 10.0)]
    clutter = Clutter(seed=3, clouds=0, flocks=0, trees=0, area=(-20.0, 20.0, -20.0, 20.0))
    detector = Detector(CameraGeometry(width, height, camera.focal, *camera.centre, 0.0), DetectorConfig(), model)
    codec = _codec(ClipSpec(width=width, height=height, fps=fps))
    rows = []
    for n in range(int(seconds * fps)):
        t = n / fps
        drone = Drone(np.array([3.8, -0.3 + crossing_speed * (t - 1.0), 4.0])) if t >= 1.0 else None
        image, truth = render_frame(camera, t, wall, drone, clutter, Exposure(1.0 / 60.0, 0.0), frame_seed=n)
        detector.process(_roundtrip(*codec, image, n), t, 0.0)
        for _track, m, row in detector.tracker.features:
            if truth is not None and math.hypot(m.proposal.u - truth.u, m.proposal.v - truth.v) <= truth.size:
                rows.append((t, row))
    return rows


def training_rows(paths: list[str]) -> tuple[np.ndarray, np.ndarray]:
    files = sorted(q for p in paths for q in (Path(p).glob("*.npz") if Path(p).is_dir() else [Path(p)]))
    xs, ys = [], []
    for path in files:
        log = read_log(path)
        if log.about.get("split") != "train":
            raise SystemExit(f"diagnose_clutter_model: {path} is not of the train split")
        r = replay(log, collect=True)
        xs += r.rows
        ys += r.labels
        print(f"replayed {path.name}: {len(r.rows)} scored rows, {sum(r.labels)} of the drone", flush=True)
    return np.array(xs), np.array(ys, bool)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--logs", nargs="*", default=[])
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--every", type=int, default=8)
    ap.add_argument("--model", default=str(DEFAULT_MODEL), help="a trees model file (default: the shipped one)")
    args = ap.parse_args()
    spec = json.loads(Path(args.model).read_text())
    if spec.get("kind") != "trees":
        raise SystemExit(f"diagnose_clutter_model: {args.model} is not a trees model")
    model = load_clutter_model(args.model)
    medians = {}
    for label, speed in (("hovering", 0.0), ("crossing at 0.05 m/s", 0.05)):
        rows = slow_drone_rows(model, speed, args.seconds)
        print(f"== {label}: {len(rows)} scored frames of the drone's track")
        for t, row in rows[::args.every]:
            base, c = contributions(spec, row)
            p = float(model.probability(row[None])[0])
            order = np.argsort(c)
            print(f"t={t:.1f} s  p={p:.3f}  log-odds {base + c.sum():+.2f} (base {base:+.2f})")
            print("   " + " ".join(f"{f}={v:.3g}" for f, v in zip(FEATURES, row, strict=True)))
            print("   most against: " + ", ".join(f"{FEATURES[i]} {c[i]:+.2f}" for i in order[:4]))
            print("   most for:     " + ", ".join(f"{FEATURES[i]} {c[i]:+.2f}" for i in order[::-1][:3]))
        medians[label] = np.median(np.array([r for _, r in rows]), axis=0) if rows else np.full(len(FEATURES), np.nan)
    if args.logs:
        x, y = training_rows(args.logs)
        print("feature            training drone q01 q10 q50 q90 | training clutter q10 q50 q90 | hovering, crossing")
        for i, f in enumerate(FEATURES):
            d = " ".join(f"{v:.3g}" for v in np.quantile(x[y, i], [0.01, 0.1, 0.5, 0.9])) if y.any() else "-"
            c = " ".join(f"{v:.3g}" for v in np.quantile(x[~y, i], [0.1, 0.5, 0.9])) if (~y).any() else "-"
            print(f"{f:18s} {d:34s} | {c:30s} | " + ", ".join(f"{m[i]:.3g}" for m in medians.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
