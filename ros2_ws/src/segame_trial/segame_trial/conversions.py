"""ROS messages to the scorer's types: /segame/sightings (SightingArray) and /segame/sim/truth (Odometry)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from .scoring import Sighting, TrackState, Truth


def stamp_seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def sightings_from_arrays(arrays: Iterable) -> list[Sighting]:
    """Every segame_msgs/Sighting of the SightingArray messages, stamped with its frame's capture time."""
    return [Sighting(s.camera_id, stamp_seconds(s.header.stamp), s.bearing, s.elevation, s.bearing_stddev,
                     s.elevation_stddev, s.track_id) for a in arrays for s in a.sightings]


def truth_from_odometry(odometry: Iterable, mounts: dict[str, tuple[float, float, float]], start: float,
                        end: float) -> Truth:
    """The drone's map-frame positions from nav_msgs/Odometry, sorted by stamp (the first kept of messages with
    one stamp: positions do not compare)."""
    rows = sorted(((stamp_seconds(m.header.stamp), m.pose.pose.position) for m in odometry), key=lambda r: r[0])
    times, positions, last = [], [], None
    for t, p in rows:
        if last is not None and t <= last:
            continue
        times.append(t)
        positions.append((p.x, p.y, p.z))
        last = t
    if len(times) < 2:
        raise ValueError("odometry: fewer than two distinct truth stamps")
    return Truth(np.array(times), np.array(positions), dict(mounts), start, end)


def track_states(arrays: Iterable, plan_id: str) -> list[TrackState]:
    """Every FusedTrack of the FusedTrackArray messages that names `plan_id`."""
    return [TrackState(stamp_seconds(t.header.stamp), t.track_id, t.kind == 1, t.confirmed,
                       (t.position.x, t.position.y, t.position.z))
            for a in arrays for t in a.tracks if t.plan_id == plan_id]
