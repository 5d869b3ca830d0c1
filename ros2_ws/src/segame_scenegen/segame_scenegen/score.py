"""Scoring a sightings CSV (docs/detector.md) against a truth CSV (docs/scenegen.md), frame by frame.

A sighting is the drone's when it is at the same frame time (within half a frame) and within `gate` of the
truth in bearing and in elevation. Eligible frames: the drone in view and spanning >= MIN_SPAN px. An
encounter (a clip with an eligible frame) is first sighted in time when a matching sighting comes no later
than `within` after its first eligible frame. A track none of whose sightings matches is a false track.
"""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

MIN_SPAN = 4.0  # [px]
WITHIN = 3.0  # [s]
GATE = math.radians(1.0)


@dataclass
class ClipScore:
    frames: int = 0
    eligible: int = 0
    eligible_found: int = 0
    encounter: bool = False
    first_eligible: float | None = None
    first_sighting_delay: float | None = None  # [s] from the first eligible frame (negative: seen earlier)
    tracks: int = 0
    false_tracks: int = 0
    bearing_errors: list[float] = field(default_factory=list)  # [rad] matched sightings
    elevation_errors: list[float] = field(default_factory=list)
    by_span: dict[str, list[int]] = field(default_factory=dict)  # bin -> [eligible, found]

    @property
    def sighted_in_time(self) -> bool:
        return self.encounter and self.first_sighting_delay is not None and self.first_sighting_delay <= WITHIN


SPAN_BINS = ((4, 6), (6, 10), (10, 20), (20, 40), (40, 1e9))


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def read_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def score_clip(truth_csv: Path, sightings_csv: Path, fps: float, gate: float = GATE) -> ClipScore:
    truth = [{k: float(v) for k, v in r.items()} for r in read_rows(truth_csv)]
    sightings = [{k: float(v) for k, v in r.items() if k in ("time_s", "track_id", "bearing_rad", "elevation_rad")}
                 for r in read_rows(sightings_csv)]
    s = ClipScore(frames=len(truth))
    half = 0.5 / fps
    by_time: dict[int, list[dict]] = defaultdict(list)
    t0 = truth[0]["time_s"] if truth else 0.0
    for sg in sightings:
        by_time[round((sg["time_s"] - t0) * fps)].append(sg)
    matched_tracks: set[int] = set()
    all_tracks = {int(sg["track_id"]) for sg in sightings}
    first_match: float | None = None
    for k, tr in enumerate(truth):
        eligible = tr["in_view"] == 1 and tr["span_px"] >= MIN_SPAN
        if eligible:
            s.eligible += 1
            if s.first_eligible is None:
                s.first_eligible = tr["time_s"]
        found = False
        if not math.isnan(tr["bearing_rad"]):
            for sg in by_time.get(k, []):
                if abs(sg["time_s"] - tr["time_s"]) > half:
                    continue
                db = wrap(sg["bearing_rad"] - tr["bearing_rad"])
                de = sg["elevation_rad"] - tr["elevation_rad"]
                if abs(db) <= gate and abs(de) <= gate:
                    found = True
                    matched_tracks.add(int(sg["track_id"]))
                    s.bearing_errors.append(db)
                    s.elevation_errors.append(de)
        if found and first_match is None:
            first_match = tr["time_s"]
        if eligible:
            s.eligible_found += found
            for lo, hi in SPAN_BINS:
                if lo <= tr["span_px"] < hi:
                    b = s.by_span.setdefault(f"{lo}-{hi:g}" if hi < 1e9 else f">={lo}", [0, 0])
                    b[0] += 1
                    b[1] += found
    s.encounter = s.eligible > 0
    if s.encounter and first_match is not None:
        s.first_sighting_delay = first_match - s.first_eligible
    s.tracks = len(all_tracks)
    s.false_tracks = len(all_tracks - matched_tracks)
    return s


def rms(values: list[float]) -> float:
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else float("nan")
