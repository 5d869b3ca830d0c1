"""Sightings scored against truth: association by a gate in bearing and time, per-flight and per-scenario figures.

A sighting (one camera, one capture stamp, a bearing in the map frame) matches truth when, at some time within
`time_gate` of its stamp, the bearing from the camera's mount to the drone's true position lies within
`bearing_gate` of the sighting's bearing. The time gate absorbs a stamp that is off by a few frames; the
bearing error reported for a matched sighting is the one at its own stamp, so a late stamp shows as error.
The detector publishes a track's sightings only once the track is confirmed (docs/detector.md), so every
sighting received is a confirmed one; a track none of whose sightings match is a false track.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

WILSON_Z95 = 1.959963984540054  # the 0.975 quantile of the standard normal
# [s] issue 31's floor counts the flights where truth had the drone in view at >= 4 px in one stretch
# (frames.longest_in_view) for at least this long
IN_VIEW_SECONDS = 2.0


@dataclass(frozen=True)
class Sighting:
    camera_id: str
    stamp: float  # capture time [s]
    bearing: float  # [rad], map frame, CCW from +x
    elevation: float  # [rad] above the horizontal
    bearing_sigma: float  # [rad]
    elevation_sigma: float  # [rad]
    track_id: int


@dataclass(frozen=True)
class Truth:
    """The drone's map-frame position over one flight and each camera's mount."""

    times: np.ndarray  # (N,) increasing [s]
    positions: np.ndarray  # (N, 3) [m]
    mounts: dict[str, tuple[float, float, float]]  # camera_id -> mount position [m]
    start: float  # launch time [s]
    end: float  # end of the flight [s]

    def position_at(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.stack([np.interp(t, self.times, self.positions[:, i]) for i in range(3)], axis=-1)


@dataclass(frozen=True)
class Gates:
    bearing: float = math.radians(3.0)  # [rad]
    time: float = 0.5  # [s]
    time_samples: int = 21  # truth times tried inside the time gate


DEFAULT_GATES = Gates()


@dataclass(frozen=True)
class FlightScore:
    detected: bool
    time_to_detection: float | None  # first matched stamp after launch [s]
    sightings: int
    matched: int
    bearing_rms: float | None  # matched sightings, truth at their own stamp [rad]
    tracks: int
    false_tracks: int
    duration: float  # [s]


def wrap_angle(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def true_bearing(truth: Truth, camera_id: str, t: np.ndarray) -> np.ndarray:
    mount = np.asarray(truth.mounts[camera_id], dtype=float)
    p = truth.position_at(t)
    return np.arctan2(p[..., 1] - mount[1], p[..., 0] - mount[0])


def bearing_errors(sighting: Sighting, truth: Truth, gates: Gates) -> tuple[float, float]:
    """(error at the stamp, least error within the time gate) [rad], both as absolute wrapped angles."""
    at_stamp = abs(float(wrap_angle(sighting.bearing - true_bearing(truth, sighting.camera_id, sighting.stamp))))
    window = sighting.stamp + np.linspace(-gates.time, gates.time, gates.time_samples)
    window = window[(window >= truth.times[0]) & (window <= truth.times[-1])]
    if window.size == 0:
        return at_stamp, math.inf
    least = float(np.min(np.abs(wrap_angle(sighting.bearing - true_bearing(truth, sighting.camera_id, window)))))
    return at_stamp, least


@dataclass(frozen=True)
class Association:
    """One sighting as the scorer judged it: matched to truth or not, and its bearing error at its own stamp."""

    sighting: Sighting
    matched: bool
    error: float  # [rad] absolute, truth at the sighting's stamp


def associate(sightings: Sequence[Sighting], truth: Truth, gates: Gates = DEFAULT_GATES) -> list[Association]:
    """Each sighting matched or not by the gates (what score_flight counts; the trial report draws it)."""
    out = []
    for s in sightings:
        if s.camera_id not in truth.mounts:
            raise ValueError(f"sighting.camera_id: {s.camera_id!r} is not a camera of this flight")
        at_stamp, least = bearing_errors(s, truth, gates)
        out.append(Association(s, least <= gates.bearing, at_stamp))
    return out


def score_flight(sightings: Sequence[Sighting], truth: Truth, gates: Gates = DEFAULT_GATES) -> FlightScore:
    matched_stamps: list[float] = []
    errors: list[float] = []
    tracks: dict[tuple[str, int], bool] = {}
    for a in associate(sightings, truth, gates):
        key = (a.sighting.camera_id, a.sighting.track_id)
        tracks[key] = tracks.get(key, False) or a.matched
        if a.matched:
            matched_stamps.append(a.sighting.stamp)
            errors.append(a.error)
    first = min(matched_stamps) if matched_stamps else None
    return FlightScore(
        detected=first is not None,
        time_to_detection=None if first is None else max(0.0, first - truth.start),
        sightings=len(sightings),
        matched=len(errors),
        bearing_rms=float(np.sqrt(np.mean(np.square(errors)))) if errors else None,
        tracks=len(tracks),
        false_tracks=sum(1 for hit in tracks.values() if not hit),
        duration=truth.end - truth.start,
    )


def wilson_interval(successes: int, trials: int, z: float = WILSON_Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (Wilson 1927): the p whose z-test accepts successes/trials."""
    if trials <= 0 or not 0 <= successes <= trials:
        raise ValueError(f"wilson_interval: need 0 <= successes <= trials, trials > 0 (got {successes}/{trials})")
    n = float(trials)
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # the interval holds p exactly (its z-statistic is 0); rounding alone puts 10/10's upper end at 1 - 1e-16
    return max(0.0, min(p, centre - half)), min(1.0, max(p, centre + half))


@dataclass(frozen=True)
class InViewDetection:
    """The floor's ratio: of the flights in which truth had the drone in view long enough (`in_view`), how many
    were detected. A flight whose time in view is not known (None: a record written before it was measured)
    is in neither count."""

    in_view: int
    detected: int

    @property
    def fraction(self) -> float | None:
        return self.detected / self.in_view if self.in_view else None


def in_view_detection(flights: Iterable[tuple[float | None, bool]],
                      min_seconds: float = IN_VIEW_SECONDS) -> InViewDetection:
    """InViewDetection of (seconds in view [s], detected) per flight: in view when seconds >= min_seconds."""
    shown = [detected for seconds, detected in flights if seconds is not None and seconds >= min_seconds]
    return InViewDetection(len(shown), sum(bool(d) for d in shown))


@dataclass(frozen=True)
class ScenarioSummary:
    flights: int
    detected: int
    detection_probability: float
    interval: tuple[float, float]
    median_time_to_detection: float | None  # [s], over detected flights
    false_tracks_per_hour: float
    bearing_rms: float | None  # pooled over every matched sighting [rad]
    in_view: InViewDetection | None = None  # when the flights' seconds in view are given


def summarize(scores: Sequence[FlightScore],
              seconds_in_view: Sequence[float | None] | None = None) -> ScenarioSummary:
    """The scenario's figures over its flights; with `seconds_in_view` (one per flight, its longest stretch in
    view: frames.longest_in_view) also the floor's in-view flights and how many of them were detected."""
    if not scores:
        raise ValueError("summarize: no flights")
    if seconds_in_view is not None and len(seconds_in_view) != len(scores):
        raise ValueError(f"summarize: {len(seconds_in_view)} seconds in view for {len(scores)} flights")
    n = len(scores)
    k = sum(s.detected for s in scores)
    times = [s.time_to_detection for s in scores if s.time_to_detection is not None]
    hours = sum(s.duration for s in scores) / 3600.0
    sq = sum((s.bearing_rms or 0.0) ** 2 * s.matched for s in scores)
    matched = sum(s.matched for s in scores)
    return ScenarioSummary(
        flights=n,
        detected=k,
        detection_probability=k / n,
        interval=wilson_interval(k, n),
        median_time_to_detection=float(np.median(times)) if times else None,
        false_tracks_per_hour=sum(s.false_tracks for s in scores) / hours if hours > 0 else 0.0,
        bearing_rms=math.sqrt(sq / matched) if matched else None,
        in_view=None if seconds_in_view is None else in_view_detection(
            zip(seconds_in_view, (s.detected for s in scores), strict=True)),
    )


@dataclass(frozen=True)
class TrackState:
    """One fused track as the tracker published it (segame_msgs/FusedTrack)."""

    stamp: float  # the instant the state is predicted to [s]
    track_id: int
    fused: bool  # KIND_FUSED (else a one-camera ray)
    confirmed: bool
    position: tuple[float, float, float]  # [m], map frame (FUSED only)


@dataclass(frozen=True)
class TrackerScore:
    tracks: int  # distinct track ids
    fused: int  # of them ever 3-D
    confirmed: int  # of them ever confirmed
    fused_position_rms: float | None  # [m] 3-D states against truth at their stamps, inside the flight


def score_tracker(states: Sequence[TrackState], truth: Truth) -> TrackerScore:
    fused = [s for s in states if s.fused and truth.times[0] <= s.stamp <= truth.times[-1]]
    errors = [float(np.linalg.norm(np.asarray(s.position) - truth.position_at(s.stamp))) for s in fused]
    return TrackerScore(
        tracks=len({s.track_id for s in states}),
        fused=len({s.track_id for s in states if s.fused}),
        confirmed=len({s.track_id for s in states if s.confirmed}),
        fused_position_rms=float(np.sqrt(np.mean(np.square(errors)))) if errors else None,
    )
