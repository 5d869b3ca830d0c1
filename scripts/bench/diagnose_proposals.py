#!/usr/bin/env python3
"""Where the proposal stage loses segame_scenegen's drone, frame by frame (train and validation clips only).

  python scripts/bench/diagnose_proposals.py --clips CLIP_DIR ... [--window 2] [--set field=value ...]
         [--frames OUT.csv] [--cpu 0] [--model FILE|none]
  python scripts/bench/diagnose_proposals.py --split train --encounters N [--offset K] [--seconds S] --cache DIR ...

Runs `Detector.propose` and `track` over each clip as bench_detector_proposals.py does (judged from --window s before
the drone first spans 4 px in view to the last such frame) and, in every frame where truth.csv has the drone >= 4 px
in view, names the first stage that stopped it, within max(3 px, span) of its pixel:
  proposed        a proposal there (its track reported or not: `reported` says)
  model           no foreground pixel there: the background model's threshold (the residual, the pixel's 4 sigma)
  cut             its blob touches a pixel not judged yet or the frame's border
  small           its blobs are under min_area
  shape           its blob is not target shaped (too large, a crescent, a sliver): merged into a change
  budget          a target-shaped blob never examined (the tests' budget, max_examined / max_test_pixels)
  contrast        examined, but under min_local_contrast in the frame (the black-/top-hat test)
and, where it was proposed but not reported, the tracker's stage (`tracker`): `birth` (its proposal joined no track
and started one), `confirm` (its track not yet seen in 12 of 15 frames), `hold` (confirmed, its cues not yet held
for acquire_time), `score` (acquired, scoring under min_score) or `shape` (not resolved, tall or not compact);
with, per frame: the drone's span, its peak residual there and the threshold, its black-/top-hat in the frame, the
background's texture (the std of the frame over 41 x 41 px around it), the pan's rate and the drone's image motion.
Prints the stage counts per clip and by span, and the medians of each stage's frames. The held-out split is refused.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

STAGES = ("proposed", "model", "cut", "small", "shape", "budget", "contrast")
COLUMNS = ("clip", "frame", "stage", "tracker", "reported", "span", "residual", "threshold", "hat", "texture",
           "pan_rate", "image_motion", "examined", "candidates")


class Probe:
    """Wraps background._blobs and _examine: keeps what the last frame's blob stage saw."""

    def __init__(self) -> None:
        import segame_detector.background as bg

        self.bg = bg
        self.full = None
        self.examined: list[tuple[int, bool]] = []  # (label, proposed)
        blobs, examine = bg._blobs, bg._examine

        def probe_blobs(foreground, full, c, work, *args, **kwargs):
            self.full, self.examined, self.config = full, [], c
            return blobs(foreground, full, c, work, *args, **kwargs)

        def probe_examine(labels, group, rows, full, c, budget, gated):
            found = examine(labels, group, rows, full, c, budget, gated)
            self.examined.extend((i, p is not None) for i, p in found)
            return found

        bg._blobs, bg._examine = probe_blobs, probe_examine
        import segame_detector.tracks as tracks

        self.pairs: list = []
        assign = tracks.Tracker._assign

        def probe_assign(tracker, measurements, *rest):
            self.pairs = assign(tracker, measurements, *rest)
            return self.pairs

        tracks.Tracker._assign = probe_assign

    def tracker_stage(self, tracker, near) -> str:
        """Why the drone's proposal (near(proposal) true) was not reported by the tracker."""
        mine = [tr for tr, m in self.pairs if near(m.proposal)]
        if not mine:
            return "birth"
        return tracker.unreported_reason(mine[0]) or "reported"


def judge(probe: Probe, foreground: np.ndarray, u: float, v: float, radius: float) -> dict:
    """The stage that stopped the drone at (u, v) in the last frame, and the figures there."""
    import cv2

    bg, full, c = probe.bg, probe.full, probe.config
    h, w = foreground.shape
    x0, y0 = max(int(u - radius - 1), 0), max(int(v - radius - 1), 0)
    x1, y1 = min(int(u + radius + 2), w), min(int(v + radius + 2), h)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    near = (xx - u) ** 2 + (yy - v) ** 2 <= radius * radius
    diff = full.diff[y0:y1, x0:x1]
    out = {"residual": float(np.abs(diff[near]).max()) if near.any() else 0.0,
           "threshold": float(np.sqrt(full.thr2[y0:y1, x0:x1][near].min())) if near.any() else 0.0}
    darker = float(diff[near].sum()) < 0
    pad = 20
    bx0, by0, bx1, by1 = max(x0 - pad, 0), max(y0 - pad, 0), min(x1 + pad, w), min(y1 + pad, h)
    roi = full.gray[by0:by1, bx0:bx1]
    side = max(int(2 * radius) | 1, 5)
    hat = cv2.morphologyEx(roi, cv2.MORPH_BLACKHAT if darker else cv2.MORPH_TOPHAT, bg._square(side))
    out["hat"] = float(hat[y0 - by0:y1 - by0, x0 - bx0:x1 - bx0][near].max()) if near.any() else 0.0
    out["texture"] = float(np.std(full.gray[max(int(v) - 20, 0):int(v) + 21, max(int(u) - 20, 0):int(u) + 21]))
    fg = foreground[y0:y1, x0:x1] & near
    if not fg.any():
        return {**out, "stage": "model"}
    n, labels, stats, _ = cv2.connectedComponentsWithStats(foreground.view(np.uint8), connectivity=8)
    mine = set(np.unique(labels[y0:y1, x0:x1][fg]).tolist())
    examined = dict(probe.examined)
    stages = []
    cut = np.zeros(n, bool)
    cut[labels.ravel()[np.flatnonzero(cv2.bitwise_and(full.cut, foreground.view(np.uint8)))]] = True
    for i in mine:
        bw, bh, area = (int(s) for s in stats[i, 2:5])
        if area < c.min_area:
            stages.append("small")
        elif not bg._shaped(bw, bh, area, c):
            stages.append("shape")
        elif cut[i]:
            stages.append("cut")
        elif i not in examined:
            stages.append("budget")
        else:
            stages.append("contrast")
    order = ("contrast", "budget", "cut", "shape", "small")  # the stage it came furthest through
    return {**out, "stage": next(s for s in order if s in stages)}


def run_clip(clip: Path, probe: Probe, background, window: float, rows: list, model: str = "") -> Counter:
    """The clip's frames >= 4 px by the stage that stopped the drone; its tracks scored by the clutter test `model`
    names (clutter_model.chosen_clutter_model: '' the node's, the shipped model; 'none' the hand-set cues)."""
    import cv2
    from segame_detector.clutter_model import chosen_clutter_model
    from segame_detector.detect_cli import Recording, read_pan_log
    from segame_detector.detector import Detector, DetectorConfig
    from segame_detector.intrinsics import CameraGeometry, load_intrinsics
    from segame_detector.scoring import MATCH_PX, MIN_SPAN, read_truth

    meta = json.loads((clip / "meta.json").read_text())
    history = read_pan_log(str(clip / "pan.csv"))
    truth = read_truth(str(clip / "truth.csv"))
    eligible = truth.in_view & (truth.span >= MIN_SPAN)
    counts: Counter = Counter()
    if not eligible.any():
        return counts
    first, last = np.flatnonzero(eligible)[[0, -1]]
    fps = float(meta["params"]["fps"])
    detector = Detector(CameraGeometry.from_file(load_intrinsics(clip / "intrinsics.yaml")),
                        DetectorConfig(background=background), chosen_clutter_model(model))
    recording = Recording(str(clip / "video.mp4"), float(meta["video_start_s"]), fps)
    for k, t, image in recording.frames():
        if k < first - int(round(window * fps)):
            continue
        if k > last:
            break
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        yaw = history.at(t)
        proposals, _ = detector.propose(grey, t, yaw)
        sightings = detector.track(t, yaw, proposals) if yaw is not None else []
        if not eligible[k] or probe.full is None or detector.background.foreground is None:
            continue
        u, v, span = float(truth.u[k]), float(truth.v[k]), float(truth.span[k])
        radius = max(MATCH_PX, span)
        hit = any(math.hypot(p.u - u, p.v - v) <= radius for p in proposals)
        reported = any(math.hypot(s.u - u, s.v - v) <= radius for s in sightings)
        j = judge(probe, detector.background.foreground, u, v, radius)
        stage = "proposed" if hit else j["stage"]
        lost = "" if reported or not hit else probe.tracker_stage(
            detector.tracker, lambda p, u=u, v=v, r=radius: math.hypot(p.u - u, p.v - v) <= r)
        ahead, behind = history.at(t + 0.05), history.at(t - 0.05)
        rate = (ahead - behind) / 0.1 if ahead is not None and behind is not None else math.nan
        motion = (math.hypot(truth.u[k] - truth.u[k - 1], truth.v[k] - truth.v[k - 1])
                  if k > 0 and eligible[k - 1] else math.nan)
        counts[stage] += 1
        rows.append({"clip": clip.name, "frame": k, "stage": stage, "tracker": lost, "reported": int(reported),
                     "span": span, "residual": j["residual"], "threshold": j["threshold"], "hat": j["hat"],
                     "texture": j["texture"], "pan_rate": math.degrees(rate),
                     "image_motion": motion, "examined": detector.background.work.examined,
                     "candidates": detector.background.work.examined + detector.background.work.blobs_dropped})
    recording.release()
    return counts


def summary(rows: list[dict]) -> None:
    bins = ((4, 6), (6, 10), (10, 20), (20, math.inf))
    behind = Counter(r["tracker"] for r in rows if r["stage"] == "proposed" and not r["reported"])
    print("proposed, not reported, by the tracker's stage: " + ", ".join(f"{s} {n}" for s, n in behind.most_common()))
    print("by span: " + "; ".join(
        f"{a}-{'' if b == math.inf else b} px: " + ", ".join(
            f"{s} {n}" for s, n in Counter(r["stage"] for r in rows if a <= r["span"] < b).most_common())
        for a, b in bins))
    for stage in STAGES:
        mine = [r for r in rows if r["stage"] == stage]
        if not mine:
            continue
        med = {k: float(np.nanmedian([r[k] for r in mine])) for k in
               ("span", "residual", "threshold", "hat", "texture", "pan_rate", "image_motion")}
        print(f"  {stage} ({len(mine)} frames, {sum(r['reported'] for r in mine)} reported): median span "
              f"{med['span']:.1f} px, residual {med['residual']:.0f} against threshold {med['threshold']:.0f}, "
              f"hat {med['hat']:.0f}, texture {med['texture']:.1f}, pan {abs(med['pan_rate']):.1f} deg/s, "
              f"image motion {med['image_motion']:.2f} px/frame")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clips", nargs="*", default=[], help="segame_scenegen clip folders")
    ap.add_argument("--split", default="train", choices=("train", "validation"), help="of the clips rendered")
    ap.add_argument("--encounters", type=int, default=0, help="encounter clips of --split rendered into --cache")
    ap.add_argument("--offset", type=int, default=0, help="first encounter seed's place within the split")
    ap.add_argument("--seconds", type=float, default=None, help="[s] clip length (default the split's)")
    ap.add_argument("--cache", default="", help="folder for the rendered clips (kept, reused)")
    ap.add_argument("--window", type=float, default=2.0, help="[s] judged before the drone first spans 4 px")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    ap.add_argument("--frames", default="", help="write every judged frame's row to this CSV")
    ap.add_argument("--cpu", type=int, default=0, help="pin to this core (-1: no pinning)")
    ap.add_argument("--model", default="", help="clutter model file ('' the shipped one, the node's default; none: "
                    "the hand-set cues)")
    args = ap.parse_args()
    from bench_detector_proposals import parse_settings, rendered
    from segame_scenegen.splits import split_of
    from segame_testing.splits import one_core, refused

    clips = [Path(c) for c in args.clips]
    if args.encounters:
        if not args.cache:
            print("diagnose_proposals: --cache is needed to render clips", file=sys.stderr)
            return 2
        clips += rendered(Path(args.cache), args.split, "encounter", args.encounters, args.offset, args.seconds)
    metas = [json.loads((c / "meta.json").read_text())["params"] for c in clips]
    if refused("diagnose_proposals", [split_of("segame_scenegen", p["kind"], int(p["seed"])) for p in metas], False):
        return 2
    one_core(args.cpu)
    background = parse_settings(args.set)
    probe = Probe()
    rows: list[dict] = []
    total: Counter = Counter()
    for clip in clips:
        counts = run_clip(clip, probe, background, args.window, rows, args.model)
        total += counts
        print(f"{clip.name}: " + ", ".join(f"{s} {counts[s]}" for s in STAGES if counts[s]), flush=True)
    n = sum(total.values())
    print(f"all {n} frames >= 4 px: " + ", ".join(f"{s} {total[s]}" for s in STAGES if total[s])
          + f"; settings {' '.join(args.set) or 'as shipped'}")
    if rows:
        summary(rows)
    if args.frames and rows:
        with open(args.frames, "w", newline="") as fh:
            out = csv.DictWriter(fh, COLUMNS)
            out.writeheader()
            out.writerows(rows)
    print(f"load {' '.join(open('/proc/loadavg').read().split()[:3])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
