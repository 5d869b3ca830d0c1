#!/usr/bin/env python3
"""The detector's CPU per frame at 1280x720 on one core, with and without an RLC-823A-class lens and an inexact pan,
and its detection figures under those conditions, on segame_scenegen's encounter clips of the TRAINING split.

  python scripts/bench/bench_detcost.py --encounters 4 --cache DIR [--offset 0] [--seconds 20] [--cpu 0]

Each clip is rendered twice from its seed (kept in --cache): `exact`, the draw with no lens distortion and an exact
pan log; `rlc`, the same scene through a barrel lens k1 = -0.05 (given in its intrinsics file, as docs/detector.md
says) with a pan log quantised to 0.05 deg (20 counts/deg, the project's fake RLC-823A), stamped 20 ms late with
3 ms jitter, and a mount vibrating 0.01-0.05 deg (drawn per clip, 4-15 Hz) that the log does not show. A third
condition, `rawlens`, runs the `rlc` clip with its distortion left out of the geometry (a lens not undone: every
edge away from the centre moves against the model, the frame full of edges the budgets are for). Frames are
decoded before timing; each `Detector.process` call is timed with time.process_time (this process, one thread).
Prints, per condition: frames per CPU-second, CPU per frame median / p99 / max, frames over 200 ms, each stage's
median over the frames and the stages of the costliest frame (PanningBackground.seconds, the tracking stage) and its
work counts, what the budgets dropped, and the detection figures of segame_scenegen.score (frames >= 4 px found,
encounters first sighted within 3 s, tracks that never matched the drone, bearing error RMS); with the load average;
then each clip's frames >= 4 px found under the three conditions side by side. The drone is never >= 4 px found in
encounters 0-1; it is in 2-6 (`--encounters 5 --offset 2`), where the conditions' detection can be compared.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

DEG = math.pi / 180.0
QUANTUM = 0.05 * DEG  # [rad] 20 counts per degree
LENS_K1 = -0.05


def rlc(p, seed: int):
    """The clip's parameters with the lens and the inexact pan of an RLC-823A-class camera."""
    rng = np.random.default_rng([seed, 4040])
    optics = dataclasses.replace(p.optics, distortion=(LENS_K1, 0.0, 1e-4, -1e-4, 0.0))
    pan = dataclasses.replace(p.pan, quantum=QUANTUM, latency=0.02, stamp_jitter=0.003,
                              vibration=float(rng.uniform(0.01, 0.05)) * DEG, vibration_hz=float(rng.uniform(4, 15)))
    return dataclasses.replace(p, optics=optics, pan=pan)


def exact(p):
    optics = dataclasses.replace(p.optics, distortion=(0.0,) * 5)
    pan = dataclasses.replace(p.pan, quantum=0.0, latency=0.0, stamp_jitter=0.0, vibration=0.0)
    return dataclasses.replace(p, optics=optics, pan=pan)


def clip_dirs(cache: Path, seeds: list[int], seconds: float | None) -> dict[str, list[Path]]:
    from segame_scenegen.clip import write_clip
    from segame_scenegen.params import draw_clip

    out: dict[str, list[Path]] = {"exact": [], "rlc": []}
    for seed in seeds:
        p = draw_clip(seed, "encounter", duration=seconds)
        for name, variant in (("exact", exact(p)), ("rlc", rlc(p, seed))):
            d = cache / f"{name}_{seed:06d}_{p.duration:g}s"
            if not (d / "meta.json").exists():
                write_clip(variant, d)
            out[name].append(d)
    return out


def run_clip(d: Path, lens: bool = True, model: str = "") -> dict:
    """The detector over clip d, its lens undone (lens) or left out of the geometry; its clutter test the model
    file `model` ('' the shipped one, as the node's default; 'none' the hand-set cues)."""
    import cv2
    from segame_detector.clutter_model import chosen_clutter_model
    from segame_detector.detect_cli import SIGHTING_COLUMNS, Recording, read_pan_log
    from segame_detector.detector import Detector
    from segame_detector.intrinsics import CameraGeometry, load_intrinsics

    meta = json.loads((d / "meta.json").read_text())
    history = read_pan_log(str(d / "pan.csv"))
    geometry = CameraGeometry.from_file(load_intrinsics(d / "intrinsics.yaml"))
    clutter = chosen_clutter_model(model)
    detector = Detector(geometry if lens else dataclasses.replace(geometry, distortion=(0.0,) * 5),
                        clutter_model=clutter)
    recording = Recording(str(d / "video.mp4"), meta["video_start_s"], 0.0)
    frames = [(k, t, cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img)
              for k, t, img in recording.frames()]
    recording.release()
    cpu, dropped, aligned, worst, stages = [], 0, 0, (0.0, ""), {}
    with open(d / "sightings_bench.csv", "w", newline="") as fh:
        table = csv.writer(fh)
        table.writerow(SIGHTING_COLUMNS)
        for k, t, grey in frames:
            yaw = history.at(t)
            t0 = time.process_time()
            result = detector.process(grey, t, yaw)
            cpu.append(time.process_time() - t0)
            if cpu[-1] > worst[0]:
                worst = (cpu[-1], _stages(detector, result, cpu[-1]))
            for stage, seconds in _stage_seconds(detector, cpu[-1]).items():
                stages.setdefault(stage, []).append(seconds)
            dropped += result.work.blobs_dropped + result.track_work.measurements_dropped
            aligned += result.work.residual_px > 0
            for s in result.sightings:
                table.writerow([f"{t:.6f}", k, s.track_id, f"{s.bearing:.7f}", f"{s.elevation:.7f}",
                                f"{s.bearing_sigma:.7f}", f"{s.elevation_sigma:.7f}", f"{s.u:.2f}", f"{s.v:.2f}",
                                *s.box, f"{s.score:.3f}"])
    return {"cpu": cpu, "dropped": dropped, "aligned": aligned, "fps": meta["params"]["fps"], "worst": worst,
            "stages": stages}


def _stage_seconds(detector, seconds: float) -> dict[str, float]:
    """The last frame's process time per stage [s]: the proposal stage's own (PanningBackground.seconds), the
    tracking stage what is left of the frame's."""
    stages = dict(detector.background.seconds)
    stages["track"] = seconds - sum(stages.values())
    return stages


def _stages(detector, result, seconds: float) -> str:
    """One frame's process time per stage [ms] and its work counts."""
    stages = _stage_seconds(detector, seconds)
    w, t = result.work, result.track_work
    return (" ".join(f"{k} {1000.0 * v:.1f}" for k, v in stages.items())
            + f"; blobs {w.blobs}, tests {w.examined} reading {w.test_pixels} px, changes {w.changes_searched} "
              f"reading {w.change_pixels} px, tracks {t.tracks}, proposals {t.measurements}, "
              f"assignment steps {t.assignment_steps}")


def report(name: str, dirs: list[Path], runs: list[dict]) -> list:
    """Prints the condition's cost and detection; returns its clips' scores."""
    from segame_scenegen.score import rms, score_clip

    ms = 1000.0 * np.array([c for r in runs for c in r["cpu"]])
    load = open("/proc/loadavg").read().split()[:3]
    print(f"{name}: {len(ms)} frames at 1280x720, {1000.0 * len(ms) / ms.sum():.1f} frames per CPU-second; CPU per "
          f"frame median {np.median(ms):.1f} ms, p99 {np.percentile(ms, 99):.1f} ms, max {ms.max():.1f} ms, "
          f"{int((ms > 200).sum())} over 200 ms; {sum(r['dropped'] for r in runs)} blobs and proposals dropped by "
          f"the budgets; warp aligned in {sum(r['aligned'] for r in runs)} frames; load {' '.join(load)}")
    worst = max((r["worst"] for r in runs), key=lambda w: w[0])
    print(f"  {name} costliest frame [ms]: {worst[1]}")
    names = dict.fromkeys(k for r in runs for k in r["stages"])
    medians = {k: 1000.0 * np.median([v for r in runs for v in r["stages"].get(k, [])]) for k in names}
    print(f"  {name} median per stage [ms]: " + " ".join(f"{k} {v:.1f}" for k, v in medians.items()))
    scores = [score_clip(d / "truth.csv", d / "sightings_bench.csv", r["fps"]) for d, r in zip(dirs, runs,
                                                                                                strict=True)]
    eligible, found = sum(s.eligible for s in scores), sum(s.eligible_found for s in scores)
    encounters = [s for s in scores if s.encounter]
    errors = [e for s in scores for e in s.bearing_errors]
    print(f"  {name} detection (training split): frames >= 4 px found {found}/{eligible}"
          + (f" = {found / eligible:.3f}" if eligible else "")
          + f"; encounters first sighted within 3 s {sum(s.sighted_in_time for s in encounters)}/{len(encounters)}"
          f"; tracks never matching the drone {sum(s.false_tracks for s in scores)}"
          f"; bearing error RMS {math.degrees(rms(errors)) if errors else float('nan'):.3f} deg "
          f"over {len(errors)} sightings")
    return scores


def side_by_side(dirs: list[Path], scores: dict[str, list]) -> None:
    """Each clip's frames >= 4 px found under every condition, so a lens or pan that loses the drone shows by clip."""
    names = " / ".join(scores)
    for k, d in enumerate(dirs):
        found = " / ".join(f"{s[k].eligible_found}/{s[k].eligible}" for s in scores.values())
        print(f"  {d.name.split('_', 1)[1]}: frames >= 4 px found {names} {found}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--encounters", type=int, default=4)
    ap.add_argument("--offset", type=int, default=0, help="first encounter clip within the training split")
    ap.add_argument("--seconds", type=float, default=None, help="[s] clip length (default the split's 20)")
    ap.add_argument("--cache", required=True, help="folder for the rendered clips (kept, reused)")
    ap.add_argument("--cpu", type=int, default=0, help="pin to this core (-1: no pinning)")
    ap.add_argument("--model", default="", help="clutter model file ('' the shipped one, the node's default; none: "
                    "the hand-set cues)")
    args = ap.parse_args()
    from segame_scenegen.splits import SCENEGEN
    from segame_testing.splits import one_core

    one_core(args.cpu)
    seeds = list(SCENEGEN["train"]["encounter"].seeds(args.encounters, args.offset))
    dirs = clip_dirs(Path(args.cache), seeds, args.seconds)
    print(f"segame_scenegen training-split encounter seeds {seeds[0]}-{seeds[-1]}; one core, one thread")
    scores = {name: report(name, dirs[name], [run_clip(d, model=args.model) for d in dirs[name]])
              for name in ("exact", "rlc")}
    scores["rawlens"] = report("rawlens", dirs["rlc"], [run_clip(d, lens=False, model=args.model) for d in dirs["rlc"]])
    print("by clip (training split):")
    side_by_side(dirs["exact"], scores)
    return 0


if __name__ == "__main__":
    sys.exit(main())
