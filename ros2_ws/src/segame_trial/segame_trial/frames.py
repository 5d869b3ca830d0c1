"""From the sim's per-camera truth log (docs/sim.md: `truth_log_dir/<camera>.csv`) to what the trial scores.

Each row is one frame the camera drew: its time, the camera's map-frame yaw, the drone's status (in_view,
occluded, out_of_frame, no_drone) and pixel span. A frame where the drone is in line of sight (in_view or
out_of_frame) is one hit/miss record of `segame calibrate-model`: a hit when a sighting of that camera
stamped within half a frame period matched truth (scoring.py's gates). The floors' "in view at >= 4 px for
>= 2 s" is the longest stretch of stream time in one camera with every frame in view at that span
(`longest_in_view`: a drone that weaves along a view's edge is in view in pieces, and a detector confirms and
holds a track on a stretch, not on the pieces' sum); `seconds_in_view` is the sum of the pieces.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .calibration import FrameRecord
from .scoring import DEFAULT_GATES, Gates, Sighting, Truth, bearing_errors, wrap_angle

LINE_OF_SIGHT = ("in_view", "out_of_frame")
MAX_FRAME_GAP = 1.0  # [s] longest interval between frames counted as in view


@dataclass(frozen=True)
class TruthFrame:
    time: float  # [s]
    yaw: float  # camera heading [rad], map frame
    status: str
    size_px: float  # the drone's span in the image [px]


def frames_from_rows(rows: Iterable[dict]) -> list[TruthFrame]:
    """One frame per instant of the sim's truth CSV, in time order: each stream client of a camera logs the
    frames it was sent (column `stream` is the client), the same instants with the same truth (in main-stream
    pixels whatever the stream, docs/sim.md)."""
    seen: dict[float, TruthFrame] = {}
    for r in rows:
        t = float(r["time_s"])
        if t not in seen:
            seen[t] = TruthFrame(t, float(r["yaw_rad"]), r["status"], float(r["size_px"] or 0.0))
    return [seen[t] for t in sorted(seen)]


def seconds_in_view(frames: Sequence[TruthFrame], min_px: float = 4.0, max_gap: float = MAX_FRAME_GAP) -> float:
    """Stream time [s] the drone is in view at min_px or more: each such frame counts until the next frame
    (at most `max_gap`: a stream that stopped), so a sim that draws fewer frames on a loaded machine gives the
    same figure (the count of such frames times the median period fell with the frame rate)."""
    if len(frames) < 2:
        return 0.0
    times = np.array([f.time for f in frames])
    shown = np.array([f.status == "in_view" and f.size_px >= min_px for f in frames[:-1]])
    return float(np.sum(np.minimum(np.diff(times), max_gap)[shown]))


def longest_in_view(frames: Sequence[TruthFrame], min_px: float = 4.0, max_gap: float = MAX_FRAME_GAP) -> float:
    """The longest run of stream time [s] with the drone in view at min_px or more in successive frames, each
    counting until the next frame, at most `max_gap` (as in seconds_in_view): the floor's measure. A run ends at
    a frame that does not show it; a sim that draws a frame every 2 s on a loaded machine shows a drone in view
    for 10 s as five successive frames, a run of 5 s (the count is short by what the frames did not show, not
    cut to a frame's worth)."""
    longest = run = 0.0
    for a, b in zip(frames, frames[1:], strict=False):
        if a.status == "in_view" and a.size_px >= min_px:
            run += min(b.time - a.time, max_gap)
            longest = max(longest, run)
        else:
            run = 0.0
    return longest


def hit_miss_records(camera_id: str, frames: Sequence[TruthFrame], truth: Truth, sightings: Sequence[Sighting],
                     gates: Gates = DEFAULT_GATES) -> list[FrameRecord]:
    if len(frames) < 2:
        return []
    half = 0.5 * float(np.median(np.diff([f.time for f in frames])))
    stamps = np.array(sorted(s.stamp for s in sightings if s.camera_id == camera_id
                             and bearing_errors(s, truth, gates)[1] <= gates.bearing))
    mount = np.asarray(truth.mounts[camera_id], dtype=float)
    out = []
    for f in frames:
        if f.status not in LINE_OF_SIGHT:
            continue
        p = truth.position_at(f.time)
        distance = math.hypot(p[0] - mount[0], p[1] - mount[1])  # the model's plane distance
        off_axis = abs(float(wrap_angle(math.atan2(p[1] - mount[1], p[0] - mount[0]) - f.yaw)))
        i = int(np.searchsorted(stamps, f.time - half))
        hit = i < stamps.size and stamps[i] <= f.time + half
        out.append(FrameRecord(camera_id, f.time, distance, off_axis, bool(hit)))
    return out
