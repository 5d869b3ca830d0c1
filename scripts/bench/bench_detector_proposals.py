#!/usr/bin/env python3
"""The detector's proposal stage alone on segame_scenegen clips: how often the drone gets a proposal, how many
proposals a frame the clutter gives, and the CPU each stage takes per frame.

  python scripts/bench/bench_detector_proposals.py --split train --encounters 4 [--offset 0] [--clutter 1]
         [--clutter-offset 0] [--seconds S] --cache DIR [--window 2] [--set field=value ...] [--log DIR] [--cpu 0]
         [--model FILE|none]
  python scripts/bench/bench_detector_proposals.py --clips CLIP_DIR ... [--window 2] [--set ...]

Clips are segame_scenegen's (docs/scenegen.md), rendered from their seeds into --cache (kept, reused) or given as
folders. An encounter clip is judged from --window seconds before the first frame where the drone spans >= 4 px in
view to the last such frame (the model learns the scene in that lead); a clutter clip whole. A frame where the drone
is in view at >= 4 px is found when a proposal's centroid is within max(3 px, its span) of the truth's pixel
(segame detect --truth's rule). Prints per clip and in all: frames found by span, proposals a frame (clutter clips:
all of them; encounter clips: those away from the drone), the work counters, and the process time per stage
(background.PanningBackground.seconds, the tracking stage after it) per frame, with the load average: a figure of the
machine's load, taken with one OpenCV thread. --set changes a field of BackgroundConfig (`min_area=3`) or of its
FaintConfig (`faint.k_sigma=3.5`, `faint.levels=1,2`). --log DIR writes each clip's judged frames as a proposal
log (segame_detector.proposal_log) for `segame detect-train`. The held-out split is refused (segame_testing.splits).
The tracking stage is the node's: the shipped clutter model scores its tracks (--model FILE another model file,
--model none the hand-set cues).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

SPAN_BINS = ((4, 6), (6, 10), (10, 20), (20, math.inf))  # [px]


def parse_settings(items: list[str]):
    """BackgroundConfig with the --set fields changed."""
    from segame_detector.background import BackgroundConfig

    config = BackgroundConfig()
    for item in items:
        key, _, text = item.partition("=")
        owner, _, name = key.rpartition(".")
        target = config.faint if owner == "faint" else config
        fields = {f.name: f for f in dataclasses.fields(target)}
        if owner not in ("", "faint") or name not in fields:
            raise SystemExit(f"bench_detector_proposals: --set {item}: no field {key}")
        current = getattr(target, name)
        if isinstance(current, tuple):
            value = tuple(int(v) for v in text.split(",") if v)
        else:
            value = type(current)(float(text)) if isinstance(current, int) else type(current)(text)
        target = dataclasses.replace(target, **{name: value})
        config = dataclasses.replace(config, faint=target) if owner == "faint" else target
    return config


def rendered(cache: Path, split: str, kind: str, count: int, offset: int, seconds: float | None) -> list[Path]:
    from segame_scenegen.clip import write_clip
    from segame_scenegen.params import draw_clip
    from segame_scenegen.splits import SCENEGEN

    out = []
    for seed in SCENEGEN[split][kind].seeds(count, offset):
        p = draw_clip(seed, kind, duration=seconds)
        d = cache / f"{kind}_{seed:06d}_{p.duration:g}s"
        if not (d / "meta.json").exists():
            write_clip(p, d)
        out.append(d)
    return out


def run_clip(clip: Path, background, window: float, max_frames: int, log_dir: str = "", model: str = "") -> dict:
    """One clip's proposals and each stage's process time; its tracks scored by the clutter test `model` names
    (clutter_model.chosen_clutter_model)."""
    import cv2
    from segame_detector.clutter_model import chosen_clutter_model
    from segame_detector.detect_cli import Recording, read_pan_log
    from segame_detector.detector import Detector, DetectorConfig
    from segame_detector.intrinsics import CameraGeometry, load_intrinsics
    from segame_detector.scoring import MATCH_PX, MIN_SPAN, read_truth

    meta = json.loads((clip / "meta.json").read_text())
    kind = meta["params"]["kind"]
    history = read_pan_log(str(clip / "pan.csv"))
    truth = read_truth(str(clip / "truth.csv"))
    eligible = truth.in_view & (truth.span >= MIN_SPAN)
    if kind == "encounter" and not eligible.any():
        return {"clip": clip.name, "kind": kind, "frames": 0}
    first, last = (np.flatnonzero(eligible)[[0, -1]] if kind == "encounter" else (0, len(truth.time) - 1))
    lead = int(round(window * float(meta["params"]["fps"])))
    detector = Detector(CameraGeometry.from_file(load_intrinsics(clip / "intrinsics.yaml")),
                        DetectorConfig(background=background), chosen_clutter_model(model))
    recording = Recording(str(clip / "video.mp4"), float(meta["video_start_s"]), float(meta["params"]["fps"]))
    r = {"clip": clip.name, "kind": kind, "frames": 0, "eligible": defaultdict(int), "found": defaultdict(int),
         "others": 0, "seconds": defaultdict(float), "work": defaultdict(int)}
    judged: list[tuple[int, float, float, list]] = []  # (frame, time, yaw, proposals): the --log
    for k, t, image in recording.frames():
        if k < first - lead:
            continue
        if k > last or r["frames"] >= max_frames:
            break
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        yaw = history.at(t)
        t0 = time.process_time()
        proposals, _ = detector.propose(grey, t, yaw)
        t1 = time.process_time()
        if yaw is not None:
            detector.track(t, yaw, proposals)
        r["seconds"]["tracking"] += time.process_time() - t1
        r["seconds"]["proposal stage"] += t1 - t0
        for stage, s in getattr(detector.background, "seconds", {}).items():
            r["seconds"][stage] += s
        work = detector.background.work
        for name in ("blobs", "faint_blobs", "examined", "blobs_dropped", "changes_skipped", "blobs_cut",
                     "test_pixels"):
            r["work"][name] += getattr(work, name, 0)
        r["frames"] += 1
        judged.append((k, t, math.nan if yaw is None else yaw, proposals))
        near = np.zeros(len(proposals), bool)
        if eligible[k]:
            span = float(truth.span[k])
            uv = np.array([[p.u, p.v] for p in proposals]).reshape(-1, 2)
            near = np.hypot(uv[:, 0] - truth.u[k], uv[:, 1] - truth.v[k]) <= max(MATCH_PX, span)
            size = next(b for b in SPAN_BINS if b[0] <= span < b[1])
            r["eligible"][size] += 1
            r["found"][size] += bool(near.any())
        r["others"] += int(np.count_nonzero(~near))
    recording.release()
    if log_dir and judged:
        write_judged(Path(log_dir), meta, detector.geometry, truth, judged)
    return r


def write_judged(log_dir: Path, meta: dict, geometry, truth, judged: list) -> None:
    """The judged frames' proposals as a proposal log (segame_detector.proposal_log, what `segame detect-train`
    reads), with the truth of those frames only."""
    from segame_detector.proposal_log import write_log
    from segame_detector.scoring import Truth
    from segame_scenegen.splits import split_of

    p = meta["params"]
    rows = np.array([k for k, *_ in judged])
    part = Truth(*(np.asarray(a)[rows] for a in (truth.time, truth.bearing, truth.u, truth.v, truth.span,
                                                  truth.in_view)))
    about = {"source": "segame_scenegen", "kind": p["kind"], "seed": int(p["seed"]),
             "split": split_of("segame_scenegen", p["kind"], int(p["seed"])),
             "duration": float(len(judged) / float(p["fps"]))}
    log_dir.mkdir(parents=True, exist_ok=True)
    write_log(log_dir / f"scenegen_{p['kind']}_{int(p['seed']):06d}.npz", [t for _, t, _, _ in judged],
              [y for _, _, y, _ in judged], [q for *_, q in judged], geometry, float(p["fps"]), part, about)


def line(name: str, runs: list[dict]) -> str:
    frames = sum(r["frames"] for r in runs)
    parts = []
    eligible = sum(sum(r.get("eligible", {}).values()) for r in runs)
    if eligible:
        found = sum(sum(r["found"].values()) for r in runs)
        bins = []
        for b in SPAN_BINS:
            e, f = sum(r["eligible"][b] for r in runs), sum(r["found"][b] for r in runs)
            if e:
                bins.append(f"{b[0]}-{b[1] if b[1] < math.inf else ''} px {f}/{e}")
        parts.append(f"drone proposed in {found}/{eligible} = {found / eligible:.3f} of the frames >= 4 px "
                     f"({', '.join(bins)})")
    if frames:
        parts.append(f"{sum(r['others'] for r in runs) / frames:.1f} other proposals a frame over {frames} frames")
    return f"{name}: " + "; ".join(parts)


def stage_line(runs: list[dict]) -> str:
    frames = max(sum(r["frames"] for r in runs), 1)
    seconds: dict[str, float] = defaultdict(float)
    work: dict[str, int] = defaultdict(int)
    for r in runs:
        for k, v in r.get("seconds", {}).items():
            seconds[k] += v
        for k, v in r.get("work", {}).items():
            work[k] += v
    order = ["proposal stage", "align", "warp", "foreground", "faint", "blobs", "changes", "learn", "tracking"]
    ms = ", ".join(f"{k} {1000 * seconds[k] / frames:.1f}" for k in order if k in seconds)
    counts = ", ".join(f"{k} {v / frames:.1f}" for k, v in work.items())
    return f"CPU per frame [ms]: {ms}; a frame's work: {counts}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clips", nargs="*", default=[], help="segame_scenegen clip folders")
    ap.add_argument("--split", default="train", choices=("train", "validation", "held_out"))
    ap.add_argument("--held-out-ok", action="store_true", help="the lead's decision to run the held-out split")
    ap.add_argument("--encounters", type=int, default=0)
    ap.add_argument("--offset", type=int, default=0, help="first encounter seed's place within the split")
    ap.add_argument("--clutter", type=int, default=0)
    ap.add_argument("--clutter-offset", type=int, default=0)
    ap.add_argument("--seconds", type=float, default=None, help="[s] clip length (default the split's)")
    ap.add_argument("--cache", default="", help="folder for the rendered clips (kept, reused)")
    ap.add_argument("--window", type=float, default=2.0, help="[s] judged before the drone first spans 4 px")
    ap.add_argument("--max-frames", type=int, default=10 ** 9, help="judged per clip at most")
    ap.add_argument("--log", default="", help="also write each clip's judged frames as a proposal log here")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    ap.add_argument("--cpu", type=int, default=0, help="pin to this core (-1: no pinning)")
    ap.add_argument("--model", default="", help="clutter model file ('' the shipped one, the node's default; none: "
                    "the hand-set cues)")
    args = ap.parse_args()
    from segame_scenegen.splits import split_of
    from segame_testing.splits import one_core, refused

    clips = [Path(c) for c in args.clips]
    splits = {split_of("segame_scenegen", *(lambda m: (m["kind"], int(m["seed"])))(
        json.loads((c / "meta.json").read_text())["params"])) for c in clips}
    if refused("bench_detector_proposals", splits | ({args.split} if args.encounters or args.clutter else set()),
               args.held_out_ok):
        return 2
    if (args.encounters or args.clutter) and not args.cache:
        print("bench_detector_proposals: --cache is needed to render clips", file=sys.stderr)
        return 2
    one_core(args.cpu)
    background = parse_settings(args.set)
    if args.encounters or args.clutter:
        cache = Path(args.cache)
        clips += rendered(cache, args.split, "encounter", args.encounters, args.offset, args.seconds)
        clips += rendered(cache, args.split, "clutter", args.clutter, args.clutter_offset, args.seconds)
        splits.add(args.split)
    print(f"segame_scenegen clips of the {'/'.join(sorted(s or '?' for s in splits))} split; settings: "
          f"{' '.join(args.set) or 'as shipped'}", flush=True)
    runs = []
    for clip in clips:
        r = run_clip(clip, background, args.window, args.max_frames, args.log, args.model)
        runs.append(r)
        print("  " + line(r["clip"], [r]), flush=True)
    load = " ".join(open("/proc/loadavg").read().split()[:3])
    encounters = [r for r in runs if r["kind"] == "encounter"]
    clutter = [r for r in runs if r["kind"] == "clutter"]
    if encounters:
        print(line("encounter clips", encounters))
    if clutter:
        print(line("clutter clips", clutter))
    print(f"{stage_line(runs)}; load {load}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
