#!/usr/bin/env python3
"""Where the drone's track breaks: the tracking stage replayed on proposal logs (record_proposals.py), frame by
frame, following the drone's proposal (the one within max(3 px, span) of its truth, as scoring.py matches).

  python scripts/bench/diagnose_association.py --logs DIR [DIR ...] | --quick [--split train] [--tracker key=value,...]
         [--model none|FILE] [--frames OUT.csv]

In each frame where the drone has a proposal, what became of it: it extended the track that held the drone's
proposal last (kept), it extended another track (taken: by a young one, or by an established one), or it started
a track while the drone's last track was still alive (broken). A break is put to the first reason the last track
did not take it: outside the motion gate (how far off its prediction, px and px per frame), outside the size gate
(the ratio of their spans), or taken by another track. Prints the counts per source and split; --frames writes one
row per frame. Refuses the held-out split (docs/data-splits.md).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import tempfile
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_clutter_model import quick_logs, tracker_config  # noqa: E402
from segame_detector.clutter_model import chosen_clutter_model  # noqa: E402
from segame_detector.detector import Detector, DetectorConfig  # noqa: E402
from segame_detector.proposal_log import read_log  # noqa: E402
from segame_detector.replay import on_drone, truth_index  # noqa: E402
from segame_detector.tracks import CHI2_GATE_2DOF, _log_span  # noqa: E402
from segame_testing.splits import held_out_refusal  # noqa: E402

try:  # the measurement's variance for a track, where the tracker has one (the tree before it took m.sigma alone)
    from segame_detector.tracks import measurement_variance as spread  # noqa: E402
except ImportError:
    spread = None


def follow(log, config, model) -> list[dict]:
    """One row per frame where the drone has a proposal: its fate and, for a break, why."""
    detector = Detector(log.geometry, DetectorConfig(tracker=config), model)
    tracker = detector.tracker
    seen: dict = {}
    original = tracker._assign

    def spy(measurements, *rest):
        seen["tracks"] = [(tr, tr.x.copy(), tr.p.copy(), sum(tr.hits), tr.median_log_size) for tr in tracker.tracks]
        seen["measurements"] = measurements
        seen["pairs"] = original(measurements, *rest)
        return seen["pairs"]

    tracker._assign = spy
    rows, last_id, last_time = [], None, None
    for t, yaw, proposals in log.frames():
        if not math.isfinite(yaw):
            continue
        seen.clear()
        reported = detector.track(t, yaw, proposals)
        k = truth_index(log, t)
        ms = seen.get("measurements", [])
        drone = [m for m in ms if on_drone(log, k, t, m.proposal.u, m.proposal.v)]
        if not drone:
            continue
        span = float(log.truth.span[k])
        m = min(drone, key=lambda m: math.hypot(m.proposal.u - log.truth.u[k], m.proposal.v - log.truth.v[k]))
        owner = next((tr for tr, mm in seen.get("pairs", []) if mm is m), None)
        row = {"clip": f"{log.about['source']}:{log.about['kind']}{log.about['seed']}", "time": round(t, 3),
               "span": span, "area": m.proposal.area, "within": m.proposal.within_change,
               "reported": any(s.u == m.proposal.u and s.v == m.proposal.v for s in reported)}
        was = next((s for s in seen.get("tracks", []) if s[0].track_id == last_id), None)
        if owner is not None and owner.track_id == last_id:
            row["fate"] = "kept"
        elif owner is not None:
            hits = next(s[3] for s in seen["tracks"] if s[0] is owner)
            row["fate"] = "taken_by_young" if hits < 6 else "taken_by_established"
            row["owner_hits"] = hits
        else:
            row["fate"] = "broken" if was is not None else "born"
        if was is not None and row["fate"] != "kept":
            tr, x, p, hits, size = was
            r = np.array([(m.bearing - x[0] + math.pi) % (2 * math.pi) - math.pi, m.elevation - x[1]])
            s = p[:2, :2] + np.eye(2) * (m.sigma ** 2 if spread is None else float(
                spread(m.sigma, max(m.proposal.width, m.proposal.height) / m.focal, tr.median_extent,
                       config.centroid_spread)))
            d2 = float(r @ np.linalg.solve(s, r))
            ratio = math.exp(abs(_log_span(m) - size))
            frames = max((t - last_time) * log.fps, 1.0)
            row.update(last_hits=hits, d2=round(d2, 1), off_px=round(float(np.hypot(*r)) * m.focal, 1),
                       off_px_per_frame=round(float(np.hypot(*r)) * m.focal / frames, 1),
                       sigma_px=round(math.sqrt(max(np.linalg.eigvalsh(s)[-1], 0.0)) * m.focal, 2),
                       size_ratio=round(ratio, 2))
            row["why"] = ("motion_gate" if d2 >= CHI2_GATE_2DOF else "size_gate" if ratio > config.max_size_ratio
                          else "taken" if owner is not None else "other")
        rows.append(row)
        if owner is not None:
            last_id, last_time = owner.track_id, t
        elif row["fate"] in ("born", "broken"):
            born = [tr for tr in tracker.tracks if tr.shape_count == 1 and tr.time == t]
            near = min(born, key=lambda tr: abs(tr.x[0] - m.bearing) + abs(tr.x[1] - m.elevation), default=None)
            last_id, last_time = (near.track_id, t) if near is not None else (last_id, last_time)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--logs", nargs="+", default=[])
    ap.add_argument("--quick", action="store_true", help="one 4 s sim pass recorded into a temporary folder (as "
                    "bench_clutter_model --quick)")
    ap.add_argument("--split", choices=("train", "validation", "held_out"), default="train")
    ap.add_argument("--tracker", default="")
    ap.add_argument("--model", default="", help="clutter model file ('' the shipped one, the node's default; none: "
                    "the hand-set cues)")
    ap.add_argument("--frames", default="")
    ap.add_argument("--held-out-ok", action="store_true")
    args = ap.parse_args()
    refusal = held_out_refusal("diagnose_association", args.split, args.held_out_ok)
    if refusal:
        print(refusal, file=sys.stderr)
        return 2
    if not args.logs and not args.quick:
        ap.error("give --logs DIR [DIR ...] (record_proposals.py output) or --quick")
    tmp = tempfile.TemporaryDirectory() if args.quick else None
    paths = quick_logs(Path(tmp.name)) if tmp else sorted(
        p for d in args.logs for p in (Path(d).glob("*.npz") if Path(d).is_dir() else [Path(d)]))
    logs = [log for log in map(read_log, paths) if log.about.get("split") == args.split
            and log.about.get("kind") == "encounter"]
    model = chosen_clutter_model(args.model)
    config = tracker_config(args.tracker, model.card if model else None)
    rows = [row for log in logs for row in follow(log, config, model)]
    groups = defaultdict(list)
    for row in rows:
        groups[row["clip"].split(":")[0]].append(row)
    for source, group in sorted(groups.items()):
        big = [r for r in group if r["span"] >= 4.0]
        fates = Counter(r["fate"] for r in big)
        whys = Counter(r.get("why") for r in big if r["fate"] != "kept" and "why" in r)
        print(f"{source} ({args.split}), frames where the drone >= 4 px has a proposal: {len(big)}; "
              + ", ".join(f"{k} {v}" for k, v in fates.most_common()))
        print("  the drone's last track did not take it: " + ", ".join(f"{k} {v}" for k, v in whys.most_common()))
        gated = [r for r in big if r.get("why") == "motion_gate"]
        if gated:
            print("  motion gate: off the prediction "
                  f"{np.percentile([r['off_px_per_frame'] for r in gated], [10, 50, 90]).round(1).tolist()} px a frame "
                  f"(10/50/90th), gate sigma {np.median([r['sigma_px'] for r in gated]):.2f} px (median)")
        sized = [r for r in big if r.get("why") == "size_gate"]
        if sized:
            ratios = np.percentile([r["size_ratio"] for r in sized], [10, 50, 90]).round(2).tolist()
            print(f"  size gate: span ratio {ratios} (10/50/90th)")
    if args.frames:
        keys = sorted({k for r in rows for k in r})
        with open(args.frames, "w", newline="") as f:
            w = csv.DictWriter(f, keys)
            w.writeheader()
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
