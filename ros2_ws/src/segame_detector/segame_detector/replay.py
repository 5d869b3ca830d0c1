"""The tracking stage replayed on proposal logs (proposal_log.py), scored as `segame detect --truth` scores.

`replay` runs one log through a fresh tracker (hand-set cues, or a clutter model) and returns its sightings
and, when asked, every scored track's features with its label: whether the blob that extended the track at
that frame is the drone's (in view, centroid within max(3 px, span) of the truth, as scoring.py matches).
`evaluate` sums the floors' figures over logs; `stage_losses` names, for each frame where the drone is >= 4 px,
the first stage of the chain that lost it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .clutter_model import ClutterModel
from .detector import Detector, DetectorConfig
from .proposal_log import ProposalLog
from .scoring import MATCH_PX, MIN_SPAN, Score, score
from .tracks import TrackerConfig


@dataclass
class Replay:
    sightings: list[tuple[float, int, float, float, float]]  # (time, track id, bearing, u, v)
    rows: list[np.ndarray] = field(default_factory=list)  # features per scored track and frame
    labels: list[bool] = field(default_factory=list)
    track_ids: list[int] = field(default_factory=list)
    # per row: (time, confirmed by its hits, bearing, u, v) of the track's measurement at that frame
    where: list[tuple[float, bool, float, float, float]] = field(default_factory=list)


def truth_index(log: ProposalLog, t: float) -> int:
    truth = log.truth
    k = int(np.clip(np.searchsorted(truth.time, t), 0, len(truth.time) - 1))
    if k > 0 and abs(truth.time[k - 1] - t) < abs(truth.time[k] - t):
        k -= 1
    return k


def on_drone(log: ProposalLog, k: int, t: float, u: float, v: float) -> bool:
    truth = log.truth
    period = 1.0 / log.fps
    if abs(truth.time[k] - t) > 0.5 * period or not truth.in_view[k]:
        return False
    return math.hypot(u - truth.u[k], v - truth.v[k]) <= max(MATCH_PX, truth.span[k])


def tracked_frames(log: ProposalLog, config: TrackerConfig | None, model: ClutterModel | None, collect: bool):
    """(detector, time, proposals, sightings) of each frame of `log` through one fresh detector's tracking stage;
    sightings None for a frame without a pan reading (not tracked)."""
    detector = Detector(log.geometry, DetectorConfig(tracker=config or TrackerConfig()), model)
    detector.tracker.collect = collect
    for t, yaw, proposals in log.frames():
        if not math.isfinite(yaw):
            detector.tracker.features = []
            yield detector, t, proposals, None
            continue
        yield detector, t, proposals, detector.track(t, yaw, proposals)


def replay(log: ProposalLog, config: TrackerConfig | None = None, model: ClutterModel | None = None,
           collect: bool = False) -> Replay:
    out = Replay([])
    for detector, t, _, sightings in tracked_frames(log, config, model, collect):
        if sightings is None:
            continue
        out.sightings += [(t, s.track_id, s.bearing, s.u, s.v) for s in sightings]
        if collect:
            k = truth_index(log, t)
            rule = detector.tracker.confirmation
            for track, m, row in detector.tracker.features:
                confirmed = track.confirmed or rule.met(track)
                out.where.append((t, confirmed, m.bearing, m.proposal.u, m.proposal.v))
                out.rows.append(row)
                out.labels.append(on_drone(log, k, t, m.proposal.u, m.proposal.v))
                out.track_ids.append(track.track_id)
    return out


def rule_sightings(r: Replay, probability: np.ndarray, config: TrackerConfig) -> list:
    """The sightings the classifier's reporting rule (Tracker._classified) gives on a collected replay, for
    probabilities of its rows: the tracks and their measurements do not depend on the scores, so one replay
    serves every model and rule."""
    state: dict[int, list] = {}  # track id -> [confirmed, good frames, acquired]
    out = []
    for (t, confirmed, bearing, u, v), track_id, p in zip(r.where, r.track_ids, probability, strict=True):
        s = state.setdefault(track_id, [False, 0, False])
        s[0] = s[0] or confirmed
        s[1] = s[1] + 1 if p >= config.acquire_probability else 0
        s[2] = s[2] or (s[0] and s[1] >= config.acquire_frames)
        if s[2] and p >= config.keep_probability:
            out.append((t, track_id, bearing, u, v))
    return out


@dataclass
class Totals:
    """The floors' figures summed over logs (scoring.py's definitions)."""

    encounters: int = 0
    first_sighted: int = 0
    eligible: int = 0
    recalled: int = 0
    false_tracks_clutter: int = 0
    clutter_seconds: float = 0.0
    false_tracks_encounter: int = 0
    squared_error: float = 0.0
    matched: int = 0
    clips: int = 0

    def add(self, s: Score, clutter: bool) -> None:
        self.clips += 1
        self.encounters += s.encounters
        self.first_sighted += s.first_sighted
        self.eligible += s.eligible_frames
        self.recalled += s.recalled_frames
        if clutter:
            self.false_tracks_clutter += s.false_tracks
            self.clutter_seconds += s.duration
        else:
            self.false_tracks_encounter += s.false_tracks
        if s.matched:
            self.squared_error += s.bearing_rms ** 2 * s.matched
            self.matched += s.matched

    @property
    def encounter_share(self) -> float:
        return self.first_sighted / self.encounters if self.encounters else math.nan

    @property
    def recall(self) -> float:
        return self.recalled / self.eligible if self.eligible else math.nan

    @property
    def false_per_hour(self) -> float:
        return 3600.0 * self.false_tracks_clutter / self.clutter_seconds if self.clutter_seconds else math.nan

    @property
    def bearing_rms_deg(self) -> float:
        return math.degrees(math.sqrt(self.squared_error / self.matched)) if self.matched else math.nan

    def line(self) -> str:
        return (f"encounters first sighted within 3 s {self.first_sighted}/{self.encounters}"
                f" = {self.encounter_share:.3f}; frame recall where >= 4 px {self.recalled}/{self.eligible}"
                f" = {self.recall:.3f}; false tracks over clutter {self.false_tracks_clutter} in "
                f"{self.clutter_seconds / 60:.1f} min = {self.false_per_hour:.1f} per hour (and "
                f"{self.false_tracks_encounter} in the encounter clips); bearing error RMS "
                f"{self.bearing_rms_deg:.3f} deg over {self.matched} sightings; {self.clips} clips")

    def as_dict(self) -> dict:
        return {"encounters": self.encounters, "first_sighted_within_3s": self.first_sighted,
                "eligible_frames": self.eligible, "recalled_frames": self.recalled,
                "false_tracks_clutter": self.false_tracks_clutter, "clutter_minutes": self.clutter_seconds / 60,
                "false_tracks_encounter_clips": self.false_tracks_encounter,
                "bearing_rms_deg": None if not self.matched else self.bearing_rms_deg, "clips": self.clips}


def evaluate(logs: list[ProposalLog], config: TrackerConfig | None = None,
             model: ClutterModel | None = None) -> Totals:
    totals = Totals()
    for log in logs:
        totals.add(score(log.truth, replay(log, config, model).sightings), log.about.get("kind") == "clutter")
    return totals


# the stages a frame's drone can be lost at, in the chain's order (stage_losses)
STAGES = ("reported", "no proposal, in view since the view began", "no proposal", "proposal in no track",
          "track not confirmed (M of N)", "confirmed, score under the acquire rule",
          "acquired, score under keep", "a shape gate (hand-set cues)")


def in_view_since_start(log: ProposalLog) -> np.ndarray:
    """(frames,) bool: the drone has been in view in every frame since the log's first (the background's first
    frame, which holds it): it is in the model from the start, and only what it does after can differ."""
    in_view = np.asarray(log.truth.in_view, bool)
    return np.cumprod(in_view).astype(bool) if len(in_view) else in_view


def stage_losses(log: ProposalLog, config: TrackerConfig | None = None,
                 model: ClutterModel | None = None) -> dict[str, int]:
    """Every frame of `log` where the drone spans >= MIN_SPAN px in view, by the first stage of the chain that lost
    it (STAGES): no proposal on it (apart: those where it has been in view since the log's first frame), a
    proposal that extended no track (a birth, the gate, the size test, another track took it), the track it
    extended not confirmed, confirmed and not reported by the score's rule (the clutter model's probability, or
    the hand-set cues), or reported; a frame's track on the drone is the first scored track whose measurement lies
    on it."""
    since_start = in_view_since_start(log)
    out = dict.fromkeys(STAGES, 0)
    for detector, t, proposals, sightings in tracked_frames(log, config, model, collect=True):
        k = truth_index(log, t)
        if not (bool(log.truth.in_view[k]) and log.truth.span[k] >= MIN_SPAN):
            continue
        if sightings is None:
            out["no proposal"] += 1
            continue
        out[_lost_at(detector, log, k, t, proposals, sightings, bool(since_start[k]))] += 1
    return out


def _lost_at(detector: Detector, log: ProposalLog, k: int, t: float, proposals: list, sightings: list,
             since_start: bool) -> str:
    if any(on_drone(log, k, t, s.u, s.v) for s in sightings):
        return "reported"
    if not any(on_drone(log, k, t, p.u, p.v) for p in proposals):
        return "no proposal, in view since the view began" if since_start else "no proposal"
    mine = [tr for tr, m, _ in detector.tracker.features if on_drone(log, k, t, m.proposal.u, m.proposal.v)]
    if not mine:
        return "proposal in no track"
    reason = detector.tracker.unreported_reason(mine[0])
    return {"confirm": "track not confirmed (M of N)", "hold": "confirmed, score under the acquire rule",
            "score": "acquired, score under keep", "shape": "a shape gate (hand-set cues)"}[reason]
