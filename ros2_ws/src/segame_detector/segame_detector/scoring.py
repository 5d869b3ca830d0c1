"""A recording's sightings scored against its truth (truth.csv), as the detector's floors count them.

Truth (CSV, header `time_s,bearing_rad,elevation_rad,u_px,v_px,span_px,in_view`), one row per frame: the
frame's time on the pan log's clock [s], the drone's bearing (CCW from +x) and elevation (up) in the map
frame [rad], its pixel centroid in the delivered image [px], its largest apparent extent [px], and whether it
is in view (0/1). A sighting is the drone's when it is at a frame whose truth is in view (nearest truth row
within half a frame) and its centroid is within max(3 px, span) of the truth's. Figures:
- encounters: runs of >= 1 s of frames with the drone in view at >= 4 px; first sighted within 3 s of the
  run's start;
- frame recall: frames with the drone in view at >= 4 px that have a sighting of it;
- false tracks: tracks none of whose sightings is the drone's;
- bearing error: RMS over the drone's sightings.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

import numpy as np
from segame_common.bounded_load import read_bounded

TRUTH_COLUMNS = ("time_s", "bearing_rad", "elevation_rad", "u_px", "v_px", "span_px", "in_view")
MAX_TRUTH_BYTES = 256 * 1024 * 1024
MIN_SPAN = 4.0  # [px]
ENCOUNTER = 1.0  # [s] shortest run that counts as an encounter
FIRST_WITHIN = 3.0  # [s]
MATCH_PX = 3.0  # [px] least match radius


@dataclass(frozen=True)
class Truth:
    time: np.ndarray  # [s], increasing
    bearing: np.ndarray  # [rad]
    u: np.ndarray  # [px]
    v: np.ndarray
    span: np.ndarray  # [px]
    in_view: np.ndarray  # bool


def read_truth(path: str) -> Truth:
    """The truth file; ValueError (one line naming the file, row and column) otherwise."""
    text = read_bounded(path, f"--truth {path}", MAX_TRUTH_BYTES).decode("utf-8", errors="replace")
    reader = csv.reader(io.StringIO(text, newline=""))
    header = next(reader, None)
    if header is None or tuple(h.strip() for h in header) != TRUTH_COLUMNS:
        raise ValueError(f"{path}: header must be {','.join(TRUTH_COLUMNS)}, got {header}")
    rows = []
    for i, row in enumerate(reader, start=2):
        if len(row) != len(TRUTH_COLUMNS):
            raise ValueError(f"{path}:{i}: {len(row)} columns, expected {len(TRUTH_COLUMNS)}")
        try:
            values = [float(x) for x in row]
        except ValueError:
            raise ValueError(f"{path}:{i}: every column must be a number") from None
        if values[6] not in (0.0, 1.0):
            raise ValueError(f"{path}:{i}: in_view must be 0 or 1")
        # out of view the drone has no pixel (nan); in view every column must be a finite number
        bad = [name for name, x in zip(TRUTH_COLUMNS, values, strict=True) if not math.isfinite(x)
               and (values[6] == 1.0 or name in ("time_s", "in_view"))]
        if bad:
            raise ValueError(f"{path}:{i}: {bad[0]} must be finite")
        if rows and values[0] <= rows[-1][0]:
            raise ValueError(f"{path}:{i}: time_s must increase")
        rows.append(values)
    if not rows:
        raise ValueError(f"{path}: no rows")
    a = np.array(rows)
    return Truth(a[:, 0], a[:, 1], a[:, 3], a[:, 4], a[:, 5], a[:, 6] == 1.0)


@dataclass(frozen=True)
class Score:
    encounters: int
    first_sighted: int  # within FIRST_WITHIN of the encounter's start
    eligible_frames: int  # in view at >= MIN_SPAN
    recalled_frames: int
    tracks: int
    false_tracks: int
    bearing_rms: float  # [rad] over the drone's sightings (nan: none)
    matched: int  # the drone's sightings
    duration: float  # [s] the truth's span

    def __str__(self) -> str:
        recall = self.recalled_frames / max(self.eligible_frames, 1)
        rms = math.degrees(self.bearing_rms) if self.matched else math.nan
        return (f"encounters first sighted within {FIRST_WITHIN:.0f} s: {self.first_sighted}/{self.encounters}; frame "
                f"recall where >= {MIN_SPAN:.0f} px: {self.recalled_frames}/{self.eligible_frames} = {recall:.3f}; "
                f"false tracks: {self.false_tracks} of {self.tracks} in {self.duration / 60:.1f} min; bearing error "
                f"RMS {rms:.3f} deg ({self.matched} sightings)")


def score(truth: Truth, sightings: list[tuple[float, int, float, float, float]]) -> Score:
    """sightings: (time [s], track id, bearing [rad], u [px], v [px]) on the truth's clock."""
    period = float(np.median(np.diff(truth.time))) if len(truth.time) > 1 else 1.0
    hit = np.zeros(len(truth.time), bool)
    true_tracks, tracks, errors = set(), set(), []
    for t, track, bearing, u, v in sightings:
        tracks.add(track)
        k = int(np.clip(np.searchsorted(truth.time, t), 0, len(truth.time) - 1))
        if k > 0 and abs(truth.time[k - 1] - t) < abs(truth.time[k] - t):
            k -= 1
        if abs(truth.time[k] - t) > 0.5 * period or not truth.in_view[k]:
            continue
        if math.hypot(u - truth.u[k], v - truth.v[k]) <= max(MATCH_PX, truth.span[k]):
            hit[k] = True
            true_tracks.add(track)
            errors.append((bearing - truth.bearing[k] + math.pi) % (2 * math.pi) - math.pi)
    eligible = truth.in_view & (truth.span >= MIN_SPAN)
    encounters = first = 0
    start = None
    for k in range(len(eligible) + 1):
        if k < len(eligible) and eligible[k]:
            start = k if start is None else start
            continue
        if start is not None:
            end = k - 1
            if truth.time[end] - truth.time[start] + period >= ENCOUNTER:
                encounters += 1
                sighted = np.nonzero(hit[start:k])[0]
                first += bool(len(sighted)) and truth.time[start + sighted[0]] - truth.time[start] <= FIRST_WITHIN
            start = None
    rms = float(np.sqrt(np.mean(np.square(errors)))) if errors else math.nan
    return Score(encounters, int(first), int(eligible.sum()), int((hit & eligible).sum()), len(tracks),
                 len(tracks - true_tracks), rms, len(errors), float(truth.time[-1] - truth.time[0] + period))
