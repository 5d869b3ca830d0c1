#!/usr/bin/env python3
"""The detector on segame_scenegen's clips of one split, run as a black box (`segame detect`), scored by
segame_scenegen.score against each clip's truth.csv.

  python scripts/bench/bench_heldout.py --split validation --encounters 6 --clutter-minutes 5 --cache DIR
                                  [--offset 0] [--clutter-offset 0] [--gate-deg 1.0] [--cpu 1]

Clips are generated into --cache (kept; a complete clip is reused). Prints: encounters first sighted within
3 s of first spanning >= 4 px in view, frame recall where >= 4 px (and by size), false tracks per hour on the
clutter clips (and tracks that never matched in the encounter clips), bearing and elevation error RMS of the
matched sightings, and the detector's frames per CPU second (its own process, user + system).
The held-out split is the lead's: it runs only with --held-out-ok, and each run belongs in docs/data-splits.md.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

from segame_scenegen.cli import generate
from segame_scenegen.score import ClipScore, rms, score_clip
from segame_scenegen.splits import SPLITS
from segame_testing.splits import one_core, refused


def run_detect(clip: Path, reuse: bool) -> tuple[float, float, int]:
    """Runs `segame detect` on a clip (sightings.csv beside it, kept); returns (cpu s, wall s, frames).

    With reuse, a sightings.csv newer than the video is kept and (0, 0, frames) returned.
    """
    meta = json.loads((clip / "meta.json").read_text())
    out = clip / "sightings.csv"
    if reuse and out.exists() and out.stat().st_size > 0 and out.stat().st_mtime > (clip / "video.mp4").stat().st_mtime:
        return 0.0, 0.0, 0
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    cmd = ["segame", "detect", str(clip / "video.mp4"), "--pan-log", str(clip / "pan.csv"),
           "--intrinsics", str(clip / "intrinsics.yaml"), "--out", str(out),
           "--video-start", repr(meta["video_start_s"])]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"bench_heldout: segame detect failed on {clip}: {proc.stderr.strip()[-400:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall, int(meta["frames"])


def describe(meta: dict) -> str:
    p = meta["params"]
    d = p["drone"]
    speed = math.sqrt(sum(v * v for v in d["velocity"])) if d else 0.0
    o = p["optics"]
    return (f"hfov {math.degrees(o['hfov']):.0f} deg, pan {math.degrees(p['pan']['rate']):.1f} deg/s, "
            + (f"drone {speed:.1f} m/s, " if d else "") + f"{len(p['birds'])} birds"
            + (f" ({p['birds_near_drone']} by the drone)" if p["birds_near_drone"] else "")
            + (", distortion" if any(o["distortion"]) else "") + (", rolling shutter" if o["readout"] else ""))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--split", choices=SPLITS, default="validation")
    ap.add_argument("--encounters", type=int, default=6)
    ap.add_argument("--clutter-minutes", type=float, default=5.0)
    ap.add_argument("--offset", type=int, default=0, help="first encounter clip within the split")
    ap.add_argument("--clutter-offset", type=int, default=0, help="first clutter clip within the split")
    ap.add_argument("--cache", required=True, help="folder for the generated clips and their sightings")
    ap.add_argument("--gate-deg", type=float, default=1.0)
    ap.add_argument("--clutter-duration", type=float, default=None, help="[s] clutter clips (default the split's 60)")
    ap.add_argument("--reuse-sightings", action="store_true", help="keep a clip's sightings.csv from an earlier run")
    ap.add_argument("--cpu", type=int, default=-1, help="pin this process and its children to a core (-1: no)")
    ap.add_argument("--held-out-ok", action="store_true", help="the lead's decision to look at the held-out split")
    args = ap.parse_args()
    if refused("bench_heldout", [args.split], args.held_out_ok):
        return 2
    one_core(args.cpu)
    cache = Path(args.cache)
    t0 = time.process_time()
    enc = generate(cache, args.split, "encounter", args.encounters, args.offset)
    per_clip = (args.clutter_duration or 60.0) / 60.0
    clutter = generate(cache, args.split, "clutter", int(math.ceil(args.clutter_minutes / per_clip - 1e-9)),
                       args.clutter_offset, args.clutter_duration)
    gen_cpu = time.process_time() - t0
    gate = math.radians(args.gate_deg)
    cpu_total, frames_total = 0.0, 0
    scores: list[tuple[Path, ClipScore, dict]] = []
    for clip in enc + clutter:
        cpu, _wall, frames = run_detect(clip, args.reuse_sightings)
        cpu_total += cpu
        frames_total += frames
        meta = json.loads((clip / "meta.json").read_text())
        scores.append((clip, score_clip(clip / "truth.csv", clip / "sightings.csv", meta["params"]["fps"], gate),
                       meta))
    report(args, scores, cpu_total, frames_total, gen_cpu)
    return 0


def report(args, scores, cpu_total: float, frames_total: int, gen_cpu: float) -> None:
    print(f"split {args.split}; gate {args.gate_deg} deg; load {open('/proc/loadavg').read().split()[:3]}")
    enc = [(c, s, m) for c, s, m in scores if m["params"]["kind"] == "encounter"]
    clu = [(c, s, m) for c, s, m in scores if m["params"]["kind"] == "clutter"]
    for clip, s, meta in enc:
        delay = "never" if s.first_sighting_delay is None else f"{s.first_sighting_delay:+.2f} s"
        print(f"  {clip.name}: {s.eligible_found}/{s.eligible} frames >= 4 px found, first sighting {delay}, "
              f"{s.false_tracks} of {s.tracks} tracks unmatched; {describe(meta)}")
    encounters = [s for _, s, _ in enc if s.encounter]
    in_time = sum(s.sighted_in_time for s in encounters)
    el, found = sum(s.eligible for _, s, _ in enc), sum(s.eligible_found for _, s, _ in enc)
    print(f"encounters first sighted within 3 s: {in_time}/{len(encounters)}"
          + (f" = {in_time / len(encounters):.3f}" if encounters else ""))
    delays = [s.first_sighting_delay for s in encounters if s.first_sighting_delay is not None]
    if delays:
        print(f"first sighting after first >= 4 px in view: median {statistics.median(delays):.2f} s, "
              f"max {max(delays):.2f} s (of the {len(delays)} sighted)")
    print(f"frame recall where >= 4 px: {found}/{el}" + (f" = {found / el:.3f}" if el else ""))
    bins: dict[str, list[int]] = {}
    for _, s, _ in enc:
        for k, (n, f) in s.by_span.items():
            b = bins.setdefault(k, [0, 0])
            b[0] += n
            b[1] += f
    print("  by span: " + ", ".join(f"{k} px {f}/{n}" for k, (n, f) in bins.items()))
    minutes = sum(s.frames / m["params"]["fps"] for _, s, m in clu) / 60.0
    false_clutter = sum(s.tracks for _, s, _ in clu)
    if minutes:
        print(f"false tracks in clutter: {false_clutter} in {minutes:.1f} min = {60 * false_clutter / minutes:.1f}"
              f" per hour")
    print(f"tracks never matching the drone in the encounter clips: {sum(s.false_tracks for _, s, _ in enc)}")
    be = [e for _, s, _ in enc for e in s.bearing_errors]
    ee = [e for _, s, _ in enc for e in s.elevation_errors]
    print(f"matched sightings: {len(be)}; bearing error RMS {math.degrees(rms(be)):.3f} deg, "
          f"elevation {math.degrees(rms(ee)):.3f} deg")
    if cpu_total > 0:
        print(f"detector: {frames_total} frames in {cpu_total:.1f} CPU s = {frames_total / cpu_total:.1f} fps "
              f"(1280x720, loaded machine)")
    print(f"generation (clips not already in the cache): {gen_cpu:.1f} CPU s")


if __name__ == "__main__":
    sys.exit(main())
