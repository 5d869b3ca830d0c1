#!/usr/bin/env python3
"""Why the hand-set track cues drop the drone: replays proposal logs (record_proposals.py) through the tracker
with its hand-set cues, and for every frame where the drone spans >= 4 px in view names the first stage it did
not pass, and for a track that was not reported, the cue that held it down; then replays with each cue
switched off in turn. Training-split logs only (the script refuses others).

  python scripts/bench/diagnose_cues.py --logs DIR [--figure out.png] [--source S] [--only NAME,...] [--per-clip]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
from segame_detector.detector import Detector, DetectorConfig
from segame_detector.proposal_log import read_log
from segame_detector.replay import evaluate, on_drone, truth_index
from segame_detector.scoring import MIN_SPAN
from segame_detector.tracks import TrackerConfig

# each cue off, one at a time (TrackerConfig fields)
ABLATIONS = {
    "as shipped": {},
    "flapping off": {"flap_limit": 1e9, "steady_flap": 1e9},
    "flock off": {"flock_radius": 0.0},
    "fill gate off": {"min_fill": 0.0},
    "aspect gate off": {"max_aspect": 100.0},
    "span gate off": {"min_span": 0.0},
    "holds off": {"acquire_time": 0.0, "steady_acquire_time": 0.0},
    "speed 1 m/s (before)": {"target_max_speed": 1.0},
}
ALL_OFF = {k: v for a in list(ABLATIONS.values())[1:7] for k, v in a.items()}


def first_failure(log, config: TrackerConfig) -> Counter:
    """Frames at >= MIN_SPAN without a sighting of the drone, by the first stage or cue that stopped it."""
    c = config
    detector = Detector(log.geometry, DetectorConfig(tracker=c))
    detector.tracker.collect = True
    reasons: Counter = Counter()
    for t, yaw, proposals in log.frames():
        k = truth_index(log, t)
        eligible = log.truth.in_view[k] and log.truth.span[k] >= MIN_SPAN
        if not math.isfinite(yaw):
            reasons["frame not placed in the pan log"] += eligible
            continue
        sightings = detector.track(t, yaw, proposals)
        if not eligible or any(on_drone(log, k, t, s.u, s.v) for s in sightings):
            continue
        if not any(on_drone(log, k, t, p.u, p.v) for p in proposals):
            reasons["no proposal of the drone"] += 1
            continue
        mine = [(tr, m) for tr, m, _ in detector.tracker.features if on_drone(log, k, t, m.proposal.u, m.proposal.v)]
        if not mine:
            reasons["its proposal in no track (gate, size, birth)"] += 1
            continue
        track, _ = mine[0]
        if not track.confirmed:
            reasons["track not confirmed (12 of 15)"] += 1
            continue
        flap_low = track.flap > c.flap_limit
        flock = track.cues < 0.25 and not flap_low
        if not track.acquired or track.score < c.min_score:
            what = "flapping cue" if flap_low else "flock cue" if flock else (
                "speed cue" if track.cues < c.acquire_score else "hold (acquire_time)")
            reasons[f"not acquired / low score: {what}"] += 1
            continue
        reasons["a shape gate (span, aspect, fill)"] += 1
    return reasons


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--logs", nargs="*", default=[])
    ap.add_argument("--quick", action="store_true", help="one 4 s sim pass at 320x180, recorded to a temporary folder")
    ap.add_argument("--figure", default="")
    ap.add_argument("--source", default="", help="only this source's logs (bench_detector, segame_scenegen)")
    ap.add_argument("--only", default="", help="comma-separated ablation names to run (default all)")
    ap.add_argument("--per-clip", action="store_true", help="the first failing stages of each clip too")
    args = ap.parse_args()
    tmp = tempfile.TemporaryDirectory() if args.quick else None
    if tmp:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from bench_clutter_model import quick_logs

        args.logs = quick_logs(Path(tmp.name))
    paths = sorted(p for d in args.logs for p in (Path(d).glob("*.npz") if Path(d).is_dir() else [Path(d)]))
    logs = [read_log(p) for p in paths]
    logs = [log for log in logs if log.about.get("split") == "train" and args.source in ("", log.about["source"])]
    if not logs:
        print("diagnose_cues: no training-split logs", file=sys.stderr)
        return 2
    by_source = defaultdict(list)
    for log in logs:
        by_source[log.about["source"]].append(log)
    results = {}
    for source, group in sorted(by_source.items()):
        names = ", ".join(f"{g.about['kind']} {g.about['seed']}" for g in group)
        print(f"{source} (train: {names})")
        reasons = Counter()
        for log in group:
            mine = first_failure(log, TrackerConfig())
            reasons += mine
            if args.per_clip and mine:
                named = "; ".join(f"{r} {n}" for r, n in mine.most_common())
                print(f"    {log.about['kind']} {log.about['seed']}: {named}")
        print("  frames >= 4 px unreported, first stage that stopped the drone: "
              + "; ".join(f"{r} {n}" for r, n in reasons.most_common()))
        rows = {}
        wanted = set(filter(None, args.only.split(",")))
        for name, change in {**ABLATIONS, "every cue off": ALL_OFF}.items():
            if wanted and name not in wanted:
                continue
            totals = evaluate(group, dataclasses.replace(TrackerConfig(), **change))
            rows[name] = totals
            print(f"  {name}: {totals.line()}")
        results[source] = (reasons, rows)
    if args.figure:
        figure(args.figure, results)
        print(f"figure: {args.figure}")
    return 0


def figure(path: str, results: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 2, figsize=(11, 3.2 * len(results)), squeeze=False)
    for row, (source, (reasons, rows)) in enumerate(results.items()):
        names = list(rows)
        recall = [0.0 if math.isnan(rows[n].recall) else rows[n].recall for n in names]
        false = [rows[n].false_tracks_clutter + rows[n].false_tracks_encounter for n in names]
        ax = axes[row][0]
        y = np.arange(len(names))
        ax.barh(y, recall, color="tab:blue")
        for k, f in enumerate(false):
            ax.text(min(recall[k], 0.9) + 0.02, k, f"{f} false", va="center", fontsize=7)
        ax.set_yticks(y, names, fontsize=7)
        ax.invert_yaxis()
        ax.set_xlim(0, 1.1)
        ax.set_xlabel("frame recall where >= 4 px (train)")
        ax.set_title(f"{source}: cues switched off one at a time", fontsize=9)
        ax = axes[row][1]
        items = reasons.most_common()
        ax.barh(np.arange(len(items)), [n for _, n in items], color="tab:red")
        ax.set_yticks(np.arange(len(items)), [r for r, _ in items], fontsize=7)
        ax.invert_yaxis()
        ax.set_xlabel("frames >= 4 px unreported")
        ax.set_title("first stage that stopped the drone (as shipped)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    sys.exit(main())
