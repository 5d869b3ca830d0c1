#!/usr/bin/env python3
"""Does the sim's truth depend on how loaded the machine is? Two runs of `sim`, one on an idle machine and
one beside `--load` busy processes (one per core by default), the same plan (live_facility.py: the drone
crosses in front of the camera, launched 3 s after the plan), the camera left at rest, every frame
published as an image (so every frame is drawn and logged).

The sim runs on the wall clock (docs/sim.md, "Clock"): what a frame shows must be a function of its instant
alone. So each loaded frame's truth (pixel position of the drone, its span) is compared with the idle run's
at the same flight time (time since launch), interpolated linearly between the idle run's neighbouring
frames; the Odometry likewise. Printed: frames drawn per run, the largest and the RMS differences. The
interpolation itself errs where the drone turns (a bound is printed: the same comparison of the idle run
against itself with every other frame left out).

  python scripts/bench/check_sim_clock.py [--seconds 30] [--load 2] [--size 640x360] [--fps 15]

Run from the repository after `source scripts/env.sh`.
"""

from __future__ import annotations

import argparse
import csv
import multiprocessing
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from live_facility import CAMERA, NodeProcesses, RosTestNode, publish_plan, seconds_of, start_sim, write_credentials
from nav_msgs.msg import Odometry
from segame_common.qos import STATE_QOS

LAUNCH_AFTER = 3.0  # [s] from the plan to the drone's launch


def busy() -> None:
    while True:
        pass


def run(seconds: float, width: int, height: int, fps: float, load: int) -> dict:
    """One sim run; returns its truth rows (flight time, u, v, size of in-view frames), Odometry (flight time,
    x, y, z) and the frames drawn."""
    hogs = [multiprocessing.Process(target=busy, daemon=True) for _ in range(load)]
    for hog in hogs:
        hog.start()
    odometry: list[tuple[float, float, float, float]] = []
    try:
        with tempfile.TemporaryDirectory(prefix="sim_clock_") as tmpdir:
            tmp = Path(tmpdir)
            procs = NodeProcesses(tmp)
            ros = RosTestNode("check_sim_clock")
            try:
                launch = time.time() + LAUNCH_AFTER
                plan = publish_plan(ros, launch, seconds + 10.0)  # noqa: F841 - latched while the sim runs
                start_sim(procs, tmp, write_credentials(tmp), video_width=width, video_height=height,
                          video_fps=fps, publish_images=True, truth_log_dir=str(tmp / "truth"))
                ros.node.create_subscription(Odometry, "/segame/sim/truth", lambda m: odometry.append(
                    (seconds_of(m.header.stamp) - launch, m.pose.pose.position.x, m.pose.pose.position.y,
                     m.pose.pose.position.z)), STATE_QOS)
                ros.spin_until(lambda: time.time() > launch + seconds, timeout=seconds + 60.0)
            finally:
                ros.close()
                procs.stop_all()
            rows = list(csv.DictReader((tmp / "truth" / f"{CAMERA}.csv").open()))
    finally:
        for hog in hogs:
            hog.terminate()
    frames = len({(r["stream"], r["frame"]) for r in rows})
    seen = np.array([(float(r["time_s"]) - launch, float(r["u_px"]), float(r["v_px"]), float(r["size_px"]))
                     for r in rows if r["status"] == "in_view"]).reshape(-1, 4)
    seen = seen[np.argsort(seen[:, 0])]
    flown = np.array(sorted(odometry)).reshape(-1, 4)
    return {"frames": frames, "truth": seen, "odometry": flown[flown[:, 0] > 0.0], "seconds": seconds}


def differences(reference: np.ndarray, other: np.ndarray, max_gap: float) -> np.ndarray:
    """|other - reference| per column after the time column, at other's times where reference has samples at
    most max_gap [s] apart around them (linear interpolation)."""
    t = reference[:, 0]
    i = np.searchsorted(t, other[:, 0])
    inside = (i > 0) & (i < len(t))
    i, rows = i[inside], other[inside]
    gap_ok = t[i] - t[i - 1] <= max_gap
    i, rows = i[gap_ok], rows[gap_ok]
    w = ((rows[:, 0] - t[i - 1]) / (t[i] - t[i - 1]))[:, None]
    interpolated = (1.0 - w) * reference[i - 1, 1:] + w * reference[i, 1:]
    return np.abs(rows[:, 1:] - interpolated)


def summarise(name: str, diff: np.ndarray, columns: tuple[str, ...], unit: str) -> None:
    if not len(diff):
        print(f"{name}: no common samples")
        return
    parts = [f"{c} max {diff[:, k].max():.3g} rms {np.sqrt(np.mean(diff[:, k] ** 2)):.3g}"
             for k, c in enumerate(columns)]
    print(f"{name} ({len(diff)} samples) [{unit}]: " + "; ".join(parts))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--load", type=int, default=os.cpu_count() or 2, help="busy processes beside the loaded run")
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--fps", type=float, default=15.0)
    args = ap.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    idle = run(args.seconds, width, height, args.fps, 0)
    loaded = run(args.seconds, width, height, args.fps, args.load)
    print(f"{width}x{height} at {args.fps:g} fps asked, {args.seconds:g} s of flight, {os.cpu_count()} cores")
    for name, r in (("idle", idle), (f"beside {args.load} busy processes", loaded)):
        print(f"{name}: {r['frames']} frames drawn ({r['frames'] / (r['seconds'] + LAUNCH_AFTER):.1f} per s), "
              f"{len(r['truth'])} with the drone in view, {len(r['odometry'])} Odometry messages")
    gap = 2.5 / args.fps
    summarise("interpolation bound: idle against its own every other frame",
              differences(idle["truth"][::2], idle["truth"][1::2], gap), ("u", "v", "span"), "px")
    summarise("camera truth, loaded against idle", differences(idle["truth"], loaded["truth"], gap),
              ("u", "v", "span"), "px")
    summarise("Odometry, loaded against idle", differences(idle["odometry"], loaded["odometry"], 0.03),
              ("x", "y", "z"), "m")


if __name__ == "__main__":
    main()
