#!/usr/bin/env python3
"""The detector's floors on proposal logs (record_proposals.py) of one split, per scene source: the tracker
replayed with the clutter classifier (the shipped model, or --model FILE) or with the hand-set cues
(--model none), scored as `segame detect --truth` scores (segame_detector.scoring).

  python scripts/bench/bench_clutter_model.py --logs DIR [DIR ...] --split validation [--model FILE|none]
         [--tracker key=value,...] [--quick] [--held-out-ok] [--stages]

Prints, per source and over both: encounters (>= 1 s at >= 4 px in view) first sighted within 3 s, frame
recall where the drone spans >= 4 px, false tracks per hour over the clutter clips (and those in the encounter
clips), bearing error RMS; and each clip's own line (an encounter's first sighting, its frame recall). The
held-out split runs only with --held-out-ok (the lead's decision, written down in docs/data-splits.md). --quick
records one 4 s sim pass at 320x180 into a temporary folder and scores it (the smoke test). --stages also takes
the chain apart: for each encounter clip and each frame where the drone spans >= 4 px, the first stage that lost it
(replay.STAGES: no proposal on it, apart those where it has been in view since the view's first frame; a proposal
that extended no track; a track not confirmed; confirmed and not reported by the score's rule), a table by source.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from segame_detector.clutter_model import DEFAULT_MODEL, chosen_clutter_model  # noqa: E402
from segame_detector.proposal_log import read_log  # noqa: E402
from segame_detector.replay import STAGES, Totals, replay, stage_losses  # noqa: E402
from segame_detector.scoring import score  # noqa: E402
from segame_detector.tracks import TrackerConfig  # noqa: E402
from segame_testing.splits import held_out_refusal  # noqa: E402


def quick_logs(folder: Path) -> list[Path]:
    import record_proposals as rp

    rp.bd.QUICK["on"] = True
    buildings, area = rp.bd.site()
    return [rp.record_sim(rp.bd.Bench(buildings, area), "encounter", 0, folder)]


def tracker_config(text: str, model_card: dict | None) -> TrackerConfig:
    """The model's chosen reporting rule (its card), then key=value,... over it."""
    config = TrackerConfig()
    if model_card and "choice" in model_card:
        ch = model_card["choice"]
        config = dataclasses.replace(config, acquire_probability=ch["acquire_probability"],
                                     acquire_frames=ch["acquire_frames"], keep_probability=ch["keep_probability"])
    fields = {f.name: f.type for f in dataclasses.fields(TrackerConfig)}
    for item in filter(None, text.split(",")):
        key, _, value = item.partition("=")
        if key not in fields:
            raise SystemExit(f"--tracker: {key!r} is not a field of TrackerConfig")
        config = dataclasses.replace(config, **{key: int(value) if fields[key] in ("int", int) else float(value)})
    return config


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--logs", nargs="*", default=[])
    ap.add_argument("--split", choices=("train", "validation", "held_out"), default="validation")
    ap.add_argument("--model", default="", help="model file (default the shipped one; none: the hand-set cues)")
    ap.add_argument("--tracker", default="", help="TrackerConfig key=value,... over the model's reporting rule")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--held-out-ok", action="store_true", help="the lead's decision to look at the held-out split")
    ap.add_argument("--stages", action="store_true", help="the stage that lost the drone, frame by frame (a table)")
    args = ap.parse_args()
    refusal = held_out_refusal("bench_clutter_model", args.split, args.held_out_ok)
    if refusal:
        print(refusal, file=sys.stderr)
        return 2
    tmp = tempfile.TemporaryDirectory() if args.quick else None
    paths = quick_logs(Path(tmp.name)) if tmp else sorted(
        p for d in args.logs for p in (Path(d).glob("*.npz") if Path(d).is_dir() else [Path(d)])
        if not p.name.endswith(".tmp.npz"))  # a log record_proposals is still writing
    logs = [read_log(p) for p in paths]
    if not args.quick:
        logs = [log for log in logs if log.about.get("split") == args.split]
    model = chosen_clutter_model(args.model)
    config = tracker_config(args.tracker, model.card if model else None)
    what = "hand-set cues" if model is None else f"clutter model {args.model or DEFAULT_MODEL.name}"
    print(f"split {args.split if not args.quick else 'quick'}; {what}; {len(logs)} logs")
    groups, total = defaultdict(list), Totals()
    for log in logs:  # each log replayed once
        s = score(log.truth, replay(log, config, model).sightings)
        groups[log.about["source"]].append((log.about, s))
        total.add(s, log.about.get("kind") == "clutter")
    for source, group in sorted(groups.items()):
        totals = Totals()
        for about, s in group:
            totals.add(s, about.get("kind") == "clutter")
            print(f"    {source} {about['kind']} {about['seed']}: {s}")
        seeds = ", ".join(f"{about['kind'][0]}{about['seed']}" for about, _ in group)
        print(f"  {source} ({seeds}): {totals.line()}")
    print(f"both sources: {total.line()}")
    if args.stages:
        print_stages([log for log in logs if log.about.get("kind") != "clutter"], config, model)
    return 0


def print_stages(logs: list, config: TrackerConfig, model) -> None:
    """The table of replay.stage_losses: one row per encounter clip and one per source, frames >= 4 px."""
    short = ["reported", "no prop. (since start)", "no proposal", "in no track", "not confirmed",
             "under acquire", "under keep", "shape gate"]
    print("frames >= 4 px by the first stage that lost the drone:")
    print("| clip | " + " | ".join(short) + " |")
    print("|---" * (len(short) + 1) + "|")
    sums: dict[str, dict[str, int]] = defaultdict(lambda: dict.fromkeys(STAGES, 0))
    for log in logs:
        counts = stage_losses(log, config, model)
        about = log.about
        name = f"{about['source']} {about.get('motion', '')} {about.get('view', '')} {about['seed']}".replace("  ", " ")
        print(f"| {name} | " + " | ".join(str(counts[k]) for k in STAGES) + " |")
        for k in STAGES:
            sums[about["source"]][k] += counts[k]
    for source, counts in sorted(sums.items()):
        print(f"| **{source}** | " + " | ".join(f"**{counts[k]}**" for k in STAGES) + " |")


if __name__ == "__main__":
    sys.exit(main())
