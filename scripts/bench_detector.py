#!/usr/bin/env python3
"""Detector benchmark on rendered scenes (segame_sim's renderer, H.264 through libx264 and back).

Encounters: drone passes through a sweeping camera's view at seeded ranges, altitudes, bearings and
pan rates; scored per frame against the renderer's truth. Clutter: the same scenes without a drone,
every reported track a false track. Throughput: the detector alone on pre-rendered frames.

  python scripts/bench_detector.py [--passes 12] [--clutter-minutes 5] [--clutter-first 0] [--figure recall.png]

Matching: a sighting is the drone's when its centroid is within max(3 px, the drone's span) of the
drone's projection. Frame recall counts frames where the drone is in view and spans >= 4 px. An
encounter is a run of >= 1 s of such frames; it is detected if any of its frames is, and its first
sighting delay is from the run's start. The pan fed to the detector is the camera's true pan.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np
from segame_ptz.detector import Detector
from segame_ptz.intrinsics import CameraGeometry
from segame_sim.clips import ClipSpec, PassSpec, render_clip
from segame_sim.scene import Prism

MIN_SPAN = 4.0  # [px]


def site() -> tuple[list[Prism], tuple[float, float, float, float]]:
    rng = np.random.default_rng(11)
    buildings = []
    for cx, cy in ((30, 20), (62, 18), (25, 58), (55, 48), (82, 54), (50, 82), (15, 85), (88, 88)):
        r, n = rng.uniform(5, 9), int(rng.integers(4, 7))
        a = np.sort(rng.uniform(0, 2 * math.pi, n))
        buildings.append(Prism(np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)]), rng.uniform(6, 18)))
    return buildings, (0.0, 100.0, 0.0, 100.0)


def geometry(spec: ClipSpec) -> CameraGeometry:
    return CameraGeometry(spec.width, spec.height, 0.5 * spec.width / math.tan(0.5 * spec.hfov),
                          0.5 * (spec.width - 1), 0.5 * (spec.height - 1), spec.tilt)


def encounter_spec(i: int, width: int, height: int) -> ClipSpec:
    rng = np.random.default_rng([i, 404])
    psi0 = math.radians(90.0)
    drone = PassSpec(bearing=psi0 + rng.uniform(-0.4, 0.4), range=float(rng.uniform(6.0, 40.0)),
                     altitude=float(rng.uniform(1.5, 9.0)), speed=float(rng.uniform(0.4, 1.0)),
                     crossing=float(rng.choice([1, -1]) * rng.uniform(0.8, 2.3)), t_mid=15.0)
    return ClipSpec(width=width, height=height, duration=30.0, mount=(50.0, 0.5, 4.0), psi0=psi0,
                    half_sweep=math.radians(float(rng.uniform(25, 45))),
                    pan_rate=math.radians(float(rng.uniform(1.5, 8.0))),
                    sweep_phase=float(rng.uniform(0, 10)), seed=100 + i, drone=drone)


@dataclass
class Tally:
    frames: int = 0
    eligible: int = 0
    hits: int = 0
    encounters: int = 0
    detected: int = 0
    delays: list = field(default_factory=list)
    bearing_errors: list = field(default_factory=list)
    false_tracks: int = 0
    seconds: float = 0.0
    per_frame: list = field(default_factory=list)  # (span px, range m, hit)


def run_encounter(spec: ClipSpec, buildings, area, tally: Tally) -> None:
    detector = Detector(geometry(spec))
    run_start, run_hit, run_frames = None, False, 0
    true_tracks, all_tracks = set(), set()
    for f in render_clip(spec, buildings, area):
        result = detector.process(f.image, f.time, f.yaw)
        tally.frames += 1
        truth = f.truth
        hit = False
        for s in result.sightings:
            all_tracks.add(s.track_id)
            if truth.status == "in_view" and math.hypot(s.u - truth.u, s.v - truth.v) <= max(3.0, truth.size):
                hit = True
                true_tracks.add(s.track_id)
                d = f.drone - np.asarray(spec.mount)
                tally.bearing_errors.append((s.bearing - math.atan2(d[1], d[0]) + math.pi) % (2 * math.pi) - math.pi)
        eligible = truth.status == "in_view" and truth.size >= MIN_SPAN
        if truth.status == "in_view":
            tally.per_frame.append((truth.size, truth.range, hit))
        if eligible:
            tally.eligible += 1
            tally.hits += hit
            if run_start is None:
                run_start, run_hit, run_frames = f.time, False, 0
            run_frames += 1
            if hit and not run_hit:
                run_hit = True
                tally.delays.append(f.time - run_start)
        elif run_start is not None:
            _close_run(tally, run_frames, run_hit, spec.fps)
            run_start = None
    if run_start is not None:
        _close_run(tally, run_frames, run_hit, spec.fps)
    tally.false_tracks += len(all_tracks - true_tracks)
    tally.seconds += spec.duration


def _close_run(tally: Tally, frames: int, hit: bool, fps: float) -> None:
    if frames >= fps:  # at least 1 s
        tally.encounters += 1
        tally.detected += hit
    elif hit:
        tally.delays.pop()


def run_clutter(spec: ClipSpec, buildings, area, tally: Tally) -> None:
    detector = Detector(geometry(spec))
    tracks = set()
    for f in render_clip(spec, buildings, area):
        tracks.update(s.track_id for s in detector.process(f.image, f.time, f.yaw).sightings)
        tally.frames += 1
    tally.false_tracks += len(tracks)
    tally.seconds += spec.duration


def throughput(width: int, height: int, frames: int, buildings, area) -> tuple[float, float]:
    spec = encounter_spec(0, width, height)
    clip = list(render_clip(ClipSpec(**{**spec.__dict__, "duration": frames / spec.fps}), buildings, area))
    detector = Detector(geometry(spec))
    times = []
    for f in clip:
        t0 = time.perf_counter()
        detector.process(f.image, f.time, f.yaw)
        times.append(time.perf_counter() - t0)
    times = np.array(times[5:])
    return 1.0 / float(np.mean(times)), float(np.percentile(times, 99))


def figure(path: str, per_frame: list) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = np.array(per_frame, dtype=float)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, col, edges, label in ((axes[0], 0, [1, 2, 3, 4, 6, 8, 12, 20], "drone span [px]"),
                                  (axes[1], 1, [5, 10, 15, 20, 30, 40, 60], "range [m]")):
        centres, recall = [], []
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            sel = (data[:, col] >= lo) & (data[:, col] < hi)
            if sel.sum() >= 10:
                centres.append(0.5 * (lo + hi))
                recall.append(data[sel, 2].mean())
        ax.plot(centres, recall, "o-")
        ax.set_xlabel(label)
        ax.set_ylabel("frame recall")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    fig.suptitle("Detector frame recall, 1280x720 H.264, panning 1.5-8 deg/s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--passes", type=int, default=12)
    ap.add_argument("--clutter-minutes", type=float, default=5.0)
    ap.add_argument("--clutter-first", type=int, default=0, help="first clutter clip (seed 1000 + this)")
    ap.add_argument("--throughput-frames", type=int, default=60, help="0: no throughput part")
    ap.add_argument("--figure", default="")
    ap.add_argument("--cpu", type=int, default=0, help="pin to this core (-1: no pinning)")
    args = ap.parse_args()
    if args.cpu >= 0:
        os.sched_setaffinity(0, {args.cpu})
    buildings, area = site()
    for width, height in ((640, 360), (1280, 720), (1920, 1080)) if args.throughput_frames > 0 else ():
        fps, p99 = throughput(width, height, args.throughput_frames, buildings, area)
        print(f"throughput {width}x{height}: {fps:.1f} fps (p99 {1000 * p99:.1f} ms per frame)")
    if args.passes > 0:
        encounters(args.passes, buildings, area, args.figure)
    clutter = Tally()
    k = args.clutter_first
    while clutter.seconds < 60.0 * args.clutter_minutes:
        spec = encounter_spec(1000 + k, 1280, 720)
        run_clutter(ClipSpec(**{**spec.__dict__, "drone": None, "duration": 60.0}), buildings, area, clutter)
        k += 1
    if clutter.seconds:
        rate = clutter.false_tracks / (clutter.seconds / 3600)
        print(f"clutter only (clips {args.clutter_first}-{k - 1}): {clutter.false_tracks} false tracks in "
              f"{clutter.seconds / 60:.1f} min = {rate:.1f} per hour per camera")


def encounters(passes: int, buildings, area, figure_path: str) -> None:
    tally = Tally()
    for i in range(passes):
        run_encounter(encounter_spec(i, 1280, 720), buildings, area, tally)
    errors = np.degrees(np.array(tally.bearing_errors))
    print(f"encounters: {tally.detected}/{tally.encounters} detected; frame recall {tally.hits}/{tally.eligible} = "
          f"{tally.hits / max(tally.eligible, 1):.3f}; first sighting after {np.median(tally.delays):.2f} s median, "
          f"{np.max(tally.delays):.2f} s max; bearing error RMS {np.sqrt(np.mean(errors ** 2)):.3f} deg "
          f"({len(errors)} sightings); false tracks in the encounter runs {tally.false_tracks}")
    if figure_path:
        figure(figure_path, tally.per_frame)
        print(f"figure: {figure_path}")


if __name__ == "__main__":
    main()
