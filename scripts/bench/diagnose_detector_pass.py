#!/usr/bin/env python3
"""Why the proposal stage lost the drone: one of bench_detector's encounter passes rendered again, and frame by
frame over a time window the foreground blobs that touch the drone's projection and whether a proposal was made.

  python scripts/bench/diagnose_detector_pass.py PASS T0 T1

A blob larger than the target's image at min_range, a crescent or a sliver is discarded whole (background.py), so
a drone that touches a larger change (a wall's edge the warp misplaces, a crown) is lost with it; a pixel whose own
variance has grown (an edge swept over it) hides a drone that makes no foreground at all ("no blob").
"""

from __future__ import annotations

import argparse
import math
import os

import bench_detector as bench  # this folder is sys.path[0] when the script runs
import cv2
from segame_detector.detector import Detector
from segame_sim.render.clips import render_clip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pass_index", type=int)
    ap.add_argument("t0", type=float, help="[s] first frame time shown")
    ap.add_argument("t1", type=float, help="[s] last")
    ap.add_argument("--cpu", type=int, default=-1, help="pin to this core (-1: no pinning)")
    args = ap.parse_args()
    if args.cpu >= 0:
        os.sched_setaffinity(0, {args.cpu})
    spec = bench.encounter_spec(args.pass_index, 1280, 720)
    buildings, area = bench.site()
    detector = Detector(bench.geometry(spec))
    print(f"pass {args.pass_index}, frames at {args.t0:g}-{args.t1:g} s with the drone in view: the foreground there")
    for f in render_clip(spec, buildings, area):
        proposals, _ = detector.propose(f.image, f.time, f.yaw)
        if f.time > args.t1:
            break
        truth, foreground = f.truth, detector.background.foreground
        if not args.t0 <= f.time <= args.t1 or truth.status != "in_view" or foreground is None:
            continue
        r = int(max(3, math.ceil(truth.size)))
        u, v = int(round(truth.u)), int(round(truth.v))
        _, labels, stats, _ = cv2.connectedComponentsWithStats(foreground.view("uint8"), connectivity=8)
        touching = sorted({int(k) for k in labels[max(v - r, 0):v + r + 1, max(u - r, 0):u + r + 1].ravel() if k})
        blobs = ", ".join(f"{stats[k][2]}x{stats[k][3]} px ({stats[k][4]} px on)" for k in touching) or "no blob"
        drone = [p for p in proposals if bench.on_drone(p.u, p.v, truth)]
        box = drone[0] if drone else None
        proposal = f"{box.width}x{box.height} px, fill {box.area / (box.width * box.height):.2f}" if box else "none"
        print(f"t {f.time:6.2f} s  drone {truth.size:4.1f} px at ({truth.u:6.1f}, {truth.v:5.1f}), {truth.range:4.1f} m"
              f"  blobs there: {blobs}  proposal: {proposal}")


if __name__ == "__main__":
    main()
