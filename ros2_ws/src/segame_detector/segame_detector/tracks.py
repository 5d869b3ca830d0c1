"""Multi-frame confirmation of proposals: Kalman tracks in map-frame bearing and elevation.

Tracking in the map frame, not the image, takes the pan out: a drone's bearing changes at its own angular rate
whatever the camera does. Each track is a constant-velocity Kalman filter on (bearing, elevation, their rates)
[rad, rad/s] with white-acceleration process noise as large as the target may bend its bearing at the range
its image gives (a near drone at its top speed turns fast: `target_max_speed`, `target_max_accel`); proposals are
assigned to tracks all at once, the least summed negative log-likelihood over the pairs inside a chi-square gate,
and only to a track of about their size. A proposal found inside a larger change
(background.py: the drone across a crown's sway) extends a track that has `within_change_min_hits` hits (frames at
15 fps: as many as the same stream time holds at the rate the stream is judged, stream_time.py), and never starts
one: there are many of them. A track is confirmed once it has been seen in `confirm_fraction` of
its frames over the last `confirm_window` seconds of stream time (Tracker.confirmation: 12 of 15 frames at 15 fps,
3 of 4 at 3 fps), and is dropped after `coast` seconds without a hit; it is first reported once it is confirmed
and its clutter cues have held `acquire_score` for `acquire_time`, missing no more than `acquire_misses` of its
last frames (the hold counts from its first frames: the M of N runs inside it), or for the shorter
`steady_acquire_time` when it has been seen in every frame, barely flaps and moves on the sky (the clutter that
holds a score that steadily stands still), then while it scores `min_score`, and only while its blob is resolved
(wider than `min_span`), not tall (`max_aspect`) and compact (`min_fill`).
Its score weighs how steadily it is seen against what tells clutter from a small drone:
- angular speed in body lengths per second: a target of span s [m] flying at most v [m/s] crosses at
  most v / s of its own sizes per second whatever its range (s its image's equivalent span at its
  thinnest, side on); birds (5-15 m/s, ~0.15 m body) cross several times more;
- steadiness of its image: flapping wings make a bird's silhouette and box shape swing from frame to
  frame, a drone's stay put (once past its first `settle_hits` blobs, which grow to the target's size
  while the background model learns the pixels around it: revealed by the pan, or learnt with the
  target in them). The silhouette is the blob's contrast mass over its peak contrast, not its foreground
  area: a drone crossing from sky to a darker background fades, and the threshold cuts its blurred image
  narrower (bench_detector's pass 120: 34 to 10 px of foreground as its contrast falls from 108 to 43 grey
  levels, 22 to 9 px of silhouette). A track that stands still on the sky keeps its background, and is
  judged by its foreground area too (`silhouette_min_rate`);
- company: birds fly in flocks, tracks that keep within a few degrees of each other at one angular
  velocity; the attacker flies alone (a swarm would need this cue off: `flock_radius` 0). Two tracks nearer
  than their spans are pieces of one object, not mates.
The blob's span is its size less the rim that the codec and the threshold add (`BLOB_RIM`).
"""

from __future__ import annotations

import math
import statistics
from collections import deque
from dataclasses import dataclass, field
from itertools import chain

import numpy as np
from segame_common.pan_schedule import wrap_angle

from .assignment import assign
from .background import Proposal
from .clutter_model import FEATURES, ClutterModel, capped
from .stream_time import StreamClock

CHI2_GATE_2DOF = 13.8  # 99.9 % of a true 2-D measurement falls inside
GATE_SIGMAS = math.sqrt(CHI2_GATE_2DOF)  # [-] the gate's radius along one axis, in sigmas
# [-] the largest angular acceleration of a straight flight at speed v past the camera at nearest range r, over
# (v / r)^2: theta = atan(v t / r) bends fastest 30 deg either side of the nearest point, by 3 sqrt(3) / 8 (v / r)^2
STRAIGHT_PASS_BEND = 3.0 * math.sqrt(3.0) / 8.0
# std of ln(box height / width) counts this many times the std of ln(area): a flapping bird changes its shape more
# than its size (docs/detector-tuning.md has the replays behind this and every TrackerConfig value)
ASPECT_WEIGHT = 2.0
# [frames at stream_time.REFERENCE_INTERVAL] the stream time of blob shapes the flapping cue reads (its window in
# stream time, as every window of the detector), and the fewest shapes it judges
FLAP_MEMORY = 20
FLAP_MIN_SHAPES = 5
BLOB_RIM = 1.5  # [px] sqrt(blob area) - target span, measured on rendered H.264 clips at 2-5 px spans
# [rad^2] horizontal times vertical field of view of the RLC-823A at its widest (87 deg across a 16:9 frame), the
# view a Tracker is given when its camera's is not
# [-] the false proposals a frame with a single proposal is taken to hold besides it (the likelihood ratio's floor)
LONE_CLUTTER = 0.1
WIDE_VIEW = math.radians(87.0) * 2.0 * math.atan(9.0 / 16.0 * math.tan(math.radians(43.5)))


@dataclass(frozen=True)
class TrackerConfig:
    """The tracker's settings; docs/detector-tuning.md gives the replays each value was chosen on."""

    accel_sigma: float = 0.3  # [rad/s^2] white-acceleration process noise
    initial_rate_sigma: float = 0.3  # [rad/s] of a new track's unknown angular rate
    # Confirmation, M of N frames with N the frames the stream gives in `confirm_window` seconds (capture stamps: a
    # loaded machine that judges fewer frames confirms in the same stream time, on fewer frames) and M
    # `confirm_fraction` of them; N is at least `confirm_min_frames` and M at least `confirm_min_hits`, so a slow
    # stream (a few fps) still confirms, on a few frames more than the window holds
    confirm_window: float = 1.0  # [s]
    confirm_fraction: float = 0.8  # [-] (12 of 15 frames at 15 fps)
    confirm_min_frames: int = 4
    confirm_min_hits: int = 3
    coast: float = 1.5  # [s] a track lives this long without a hit
    target_span: float = 0.092  # [m] rotor to rotor (Crazyflie 2.1)
    # [m/s] fastest the target flies: the planner's attacker flies 2.5 m/s on the bundled airfield site, a real
    # intruder 5-15 m/s (a Crazyflie under its position controller 1 m/s)
    target_max_speed: float = 15.0
    # [m/s^2] hardest the target accelerates or turns: a quadrotor tilted 45 deg pulls about g
    target_max_accel: float = 10.0
    # [-] the drone's thinnest image over its rotor-to-rotor span: a blob's span (sqrt(area) - BLOB_RIM) is an
    # equivalent diameter, short of the span when the X frame is seen side on; the speed cue counts in spans of the
    # thinnest image, or a drone seen side on at full speed scores as a bird
    thinnest_span_ratio: float = 0.69
    # [-] the flapping cue above which an image is called flapping: the std of ln(silhouette) (for a track slower
    # than `silhouette_min_rate`, also of ln(span^2), span = sqrt(area) - BLOB_RIM), or ASPECT_WEIGHT times that of
    # ln(box height / width)
    flap_limit: float = 0.35
    # a flock spreads a few metres, so mates that look like a small drone (2-3 px, 20-40 m away) sit a few degrees
    # apart and fly at nearly the same angular velocity; a drone seldom has such a mate
    flock_radius: float = math.radians(6.0)  # [rad] tracks this close ...
    flock_rate: float = math.radians(1.2)  # [rad/s] ... with angular velocities this close fly together
    min_score: float = 0.5  # [-] a confirmed track with a lower score is not reported
    acquire_score: float = 0.95  # [-] a track is first reported once its score has held this ...
    # [s] ... this long (and it is confirmed), counted from the track's first frames; from then on down to
    # min_score (hysteresis)
    acquire_time: float = 1.4
    # [frames] misses in the confirmation's last N frames that the hold rides out: it holds while the clutter cues
    # (the score without its steadiness) keep acquire_score and the track misses no more than this many frames.
    # Held on the score itself, one miss (14 of 15 frames, 0.933) restarted the 1.4 s hold
    acquire_misses: int = 1
    # [s] the shorter hold of a steady track: seen in every frame since birth, flapping no more than `steady_flap`
    # and moving on the sky at `steady_min_rate` or faster (clutter that holds a high score that steadily stands
    # still)
    steady_acquire_time: float = 0.9
    steady_flap: float = 0.25  # [-] (flap_limit's cue)
    steady_min_rate: float = math.radians(0.5)  # [rad/s]
    # [-] a measurement this much larger than the track is not its; a smaller one may be: the threshold cuts a drone
    # into pieces (segame_scenegen's 14-22 px drones gave blobs of 2-35 px), it never makes it larger than it is
    max_size_ratio: float = 3.0
    # [px per px] 1-sigma of a measurement's centroid beside its own, for the track, grows with the larger of the
    # blob's extent and the track's (the median of its blobs' larger extents): a near drone's pieces differ from frame
    # to frame and their centroids land anywhere within its image (segame_scenegen train encounter 0, a drone of
    # 20-45 px at 3 m: pieces of 9-163 px, 30-110 px off a track that took their centroids as points)
    centroid_spread: float = 0.1
    max_aspect: float = 1.5  # [-] a track whose median box height / width is more is not reported
    min_span: float = 1.0  # [px] a track whose median blob span (sqrt(area) - BLOB_RIM) is no more is not reported
    # [-] a track whose median blob area / box area is less is not reported: above a flapping bird's fill, below
    # that of a drone close enough for its X to show
    min_fill: float = 0.55
    # [-] a track's first blobs left out of the flapping cue: a drone brought into view by the pan grows through
    # its first blobs, which would hold the cue low
    settle_hits: int = 2
    # [frames at stream_time.REFERENCE_INTERVAL] hits a track needs before a proposal found inside a larger change
    # (background.py) may extend it (at another rate: those of the same stream time, at least confirm_min_hits);
    # such proposals never start a track
    within_change_min_hits: int = 6
    # [rad/s] a track slower than this on the sky is judged by its foreground area as well as its silhouette. A target
    # that crosses its background fades and brightens with what is behind it, which the silhouette takes out; one
    # that stands still keeps its background, and its foreground swings only with the target
    silhouette_min_rate: float = math.radians(1.0)
    # Caps that bound a frame's tracking work whatever the frame shows (gating is T x M vectorised; scoring and
    # birth are per track). Past `max_measurements` a frame's proposals are dropped, those found inside a change
    # first, then the least contrasting; past `max_tracks` no track is born (the strongest proposals are born
    # first). Both are counted (`Tracker.work`). Clutter clips give a few proposals a frame and tens of tracks
    max_measurements: int = 100
    max_tracks: int = 300
    # With a clutter classifier (clutter_model.py) the score is its calibrated probability that the track is the
    # drone, and it replaces the cues and gates above (flapping, flock, holds, span, aspect, fill): a confirmed
    # track is first reported once its probability has reached `acquire_probability` in `acquire_frames`
    # successive scored frames (frames at stream_time.REFERENCE_INTERVAL: at another rate those of the same stream
    # time, at least one), then while it keeps `keep_probability`: the rule `segame detect-train` chose on the
    # validation split for the shipped model (its card, models/clutter_model.md)
    acquire_probability: float = 0.7
    acquire_frames: int = 10
    keep_probability: float = 0.3


MAX_HISTORY = 64  # [frames] a track's hit/miss record (Track.hits): the longest confirmation window N


@dataclass
class TrackWork:
    """What the tracking stage did in one frame, in units that do not depend on the machine's load."""

    measurements: int = 0  # proposals offered
    measurements_dropped: int = 0  # over max_measurements
    pairs_gated: int = 0  # track x measurement pairs tested (vectorised)
    births_refused: int = 0  # unassigned proposals not started as tracks: the table was full (max_tracks)
    # the assignment's steps (assignment.assign: one column settled off its heap each, at most n (n + 1) / 2 for n the
    # fewer of the frame's tracks and proposals), which max_tracks and max_measurements bound
    assignment_steps: int = 0
    tracks: int = 0  # alive after the frame
    # tracks scored (their clutter test's features and score): those a proposal extended this frame, at most
    # max_measurements whatever the table holds; a clutter model scores them all in one pass (track_features)
    tracks_scored: int = 0


@dataclass(frozen=True)
class Measurement:
    bearing: float  # [rad], map frame, CCW
    elevation: float  # [rad]
    sigma: float  # [rad] 1-sigma of each
    focal: float  # [px] of the frame: pixel sizes to angles
    proposal: Proposal


@dataclass
class Track:
    track_id: int
    x: np.ndarray  # bearing, elevation [rad], their rates [rad/s]
    p: np.ndarray
    time: float  # [s] of the state
    last_hit: float  # [s]
    hits: deque = field(default_factory=lambda: deque(maxlen=MAX_HISTORY))  # True/False per frame since birth
    hit_count: int = 0  # sum(hits), kept by record(): every frame's gating, flock and budget read it for every track
    log_sizes: deque = field(default_factory=lambda: deque(maxlen=20))  # ln(angular size [rad]) per hit
    log_aspects: deque = field(default_factory=lambda: deque(maxlen=20))  # ln(box height / width) per hit
    log_silhouettes: deque = field(default_factory=lambda: deque(maxlen=20))  # ln(mass / contrast [px]) per hit (>= 0)
    spans: deque = field(default_factory=lambda: deque(maxlen=20))  # blob span [px] per hit
    fills: deque = field(default_factory=lambda: deque(maxlen=20))  # blob area / box area per hit
    log_contrasts: deque = field(default_factory=lambda: deque(maxlen=20))  # ln(peak contrast) per hit
    innovations: deque = field(default_factory=lambda: deque(maxlen=10))  # Mahalanobis distance of each hit
    within: deque = field(default_factory=lambda: deque(maxlen=20))  # the hit was found inside a change
    good_frames: int = 0  # successive scored frames at acquire_probability (the classifier's hold)
    shape_count: int = 0  # blobs remembered since birth
    confirmed: bool = False
    score: float = 0.0
    acquired: bool = False  # its score has held acquire_score for acquire_time: reported from now on
    reported: bool = False  # reported the last frame it was seen in (the background holds its pixels: detector.held)
    good_since: float | None = None  # [s] since when the score has held acquire_score
    flap: float = 0.0  # [-] the flapping cue at the last score
    cues: float = 0.0  # [-] the score's clutter cues (speed, flapping, flock) at the last score, steadiness apart
    median_log_size: float = 0.0  # [-] median of log_sizes, kept with it (gating reads it for every track)
    extents: deque = field(default_factory=lambda: deque(maxlen=20))  # the blob's larger extent [rad] per hit
    median_extent: float = 0.0  # [rad] median of extents, kept with it
    boxes: deque = field(default_factory=lambda: deque(maxlen=20))  # (width, height) [rad] of the blob per hit

    def record(self, hit: bool) -> None:
        """One frame's hit or miss into `hits` (its oldest forgotten past MAX_HISTORY), `hit_count` with it."""
        if len(self.hits) == self.hits.maxlen:
            self.hit_count -= self.hits[0]
        self.hits.append(hit)
        self.hit_count += hit

    def remember_shape(self, m: Measurement) -> None:
        self.within.append(m.proposal.within_change)
        if m.proposal.within_change:
            # the hat filter cut it out of a larger change (an edge the warp misplaced during a fast pan, a crown): its
            # pixels are the filter's piece, not the target's image, and in the shape cues one such piece read as a
            # wing beat for the 20 hits they remember
            return
        self.shape_count += 1
        self.spans.append(math.sqrt(m.proposal.area) - BLOB_RIM)
        self.log_sizes.append(_log_span(m))
        self.median_log_size = statistics.median(self.log_sizes)
        self.log_aspects.append(math.log(m.proposal.height / m.proposal.width))
        self.log_silhouettes.append(math.log(m.proposal.mass / m.proposal.contrast))
        self.fills.append(m.proposal.area / (m.proposal.width * m.proposal.height))
        self.log_contrasts.append(math.log(max(m.proposal.contrast, 1e-3)))
        self.extents.append(_extent(m))
        self.median_extent = statistics.median(self.extents)
        self.boxes.append((m.proposal.width / m.focal, m.proposal.height / m.focal))

    @property
    def box_size(self) -> tuple[float, float]:
        """[rad] the median width and height of its remembered blobs (0, 0: none)."""
        if not self.boxes:
            return 0.0, 0.0
        sizes = np.array(self.boxes)
        return float(np.median(sizes[:, 0])), float(np.median(sizes[:, 1]))

    @property
    def sky_rate(self) -> float:
        """[rad/s] the track's angular speed on the sky."""
        return math.hypot(self.x[2] * math.cos(self.x[1]), self.x[3])

    @property
    def angular_span(self) -> float:
        """[rad] the target's angular span: the median over its remembered blobs."""
        return math.exp(self.median_log_size)

    @property
    def bearing_sigma(self) -> float:
        return math.sqrt(max(self.p[0, 0], 0.0))

    @property
    def elevation_sigma(self) -> float:
        return math.sqrt(max(self.p[1, 1], 0.0))


def predict_all(tracks: list[Track], t: float, c: TrackerConfig) -> None:
    """Moves every track's state on to t [s] (one batched product for the frame's tracks): the constant-velocity
    model, its spread grown by white acceleration as hard as the target may bend at the track's image's range
    (hardest_bend), at least `accel_sigma`: a near drone at its top speed turns its bearing fast."""
    if not tracks:
        return
    dt = np.maximum(t - np.array([tr.time for tr in tracks]), 0.0)
    x = np.array([tr.x for tr in tracks])  # (T, 4)
    p = np.array([tr.p for tr in tracks])  # (T, 4, 4)
    span = np.exp(np.array([tr.median_log_size for tr in tracks]))
    accel = np.maximum(c.accel_sigma, hardest_bend(span, c) / GATE_SIGMAS)
    f = np.broadcast_to(np.eye(4), p.shape).copy()
    f[:, 0, 2] = f[:, 1, 3] = dt
    q = np.zeros_like(p)
    for a, b in ((0, 2), (1, 3)):  # each axis's white-acceleration noise for 1 rad/s^2, times accel^2
        q[:, a, a], q[:, a, b], q[:, b, b] = dt ** 4 / 4, dt ** 3 / 2, dt ** 2
        q[:, b, a] = q[:, a, b]
    x = np.einsum("tij,tj->ti", f, x)
    p = f @ p @ f.transpose(0, 2, 1) + q * (accel * accel)[:, None, None]
    for k, tr in enumerate(tracks):
        tr.x, tr.p, tr.time = x[k], p[k], t


def update_all(pairs: list[tuple[Track, Measurement]], spread: float) -> None:
    """The Kalman update of each track by its measurement, all pairs at once (one batched product for the frame):
    the measurement's variance for the track its centroid's plus `spread` of the larger of the blob's and the
    track's extent (measurement_variance); each innovation's Mahalanobis distance is remembered."""
    if not pairs:
        return
    x = np.array([tr.x for tr, _ in pairs])  # (n, 4)
    p = np.array([tr.p for tr, _ in pairs])  # (n, 4, 4)
    obs = np.array([[m.bearing, m.elevation, m.sigma, _extent(m), tr.median_extent] for tr, m in pairs])
    r = np.column_stack([wrap_angle(obs[:, 0] - x[:, 0]), obs[:, 1] - x[:, 1]])
    var = measurement_variance(obs[:, 2], obs[:, 3], obs[:, 4], spread)
    a, b, d = p[:, 0, 0] + var, p[:, 0, 1], p[:, 1, 1] + var
    s_inv = np.stack([np.column_stack([d, -b]), np.column_stack([-b, a])], axis=1) / (a * d - b * b)[:, None, None]
    distance = np.sqrt(np.maximum(np.einsum("ni,nij,nj->n", r, s_inv, r), 0.0))
    k = p[:, :, :2] @ s_inv  # (n, 4, 2)
    x = x + np.einsum("nij,nj->ni", k, r)
    x[:, 0] = wrap_angle(x[:, 0])
    p = p - k @ p[:, :2, :]
    for n, (tr, m) in enumerate(pairs):
        tr.x, tr.p, tr.last_hit = x[n], p[n], tr.time
        tr.innovations.append(float(distance[n]))
        tr.remember_shape(m)


def fastest_rate(angular_span: float, c: TrackerConfig) -> float:
    """[rad/s] the fastest a target whose image spans `angular_span` [rad] crosses the sky: at its top speed, at
    the nearest range that image allows (the image at its thinnest, seen side on); the speed cue's limit in rad/s."""
    return c.target_max_speed * angular_span / (c.target_span * c.thinnest_span_ratio)


def hardest_bend(angular_span: float, c: TrackerConfig) -> float:
    """[rad/s^2] the largest angular acceleration of such a target at that range: its own acceleration across the
    line of sight, plus the bend of a straight flight past the camera at its top speed (STRAIGHT_PASS_BEND)."""
    nearest = c.target_span * c.thinnest_span_ratio / np.maximum(angular_span, 1e-9)  # [m] (numbers or arrays)
    return c.target_max_accel / nearest + STRAIGHT_PASS_BEND * (c.target_max_speed / nearest) ** 2


def measurement_variance(sigma, blob_extent, track_extent, spread: float):
    """[rad^2] a measurement's variance for a track: its centroid's own sigma, and `centroid_spread` of the larger of
    the blob's and the track's extent (numbers or arrays)."""
    return sigma * sigma + (spread * np.maximum(blob_extent, track_extent)) ** 2


def _extent(m: Measurement) -> float:
    """[rad] the blob's larger extent."""
    return max(m.proposal.width, m.proposal.height) / m.focal


def _log_span(m: Measurement) -> float:
    """ln of the target's angular span [rad] from its blob."""
    return math.log(max(math.sqrt(m.proposal.area) - BLOB_RIM, 1.0) / m.focal)


@dataclass(frozen=True)
class Confirmation:
    """The M of N rule of one frame: `hits` of the last `window` frames."""

    hits: int
    window: int

    def recent(self, track: Track) -> list[bool]:
        """The track's hit/miss record over the window (over its life while it is younger)."""
        return list(track.hits)[-self.window:]

    def met(self, track: Track) -> bool:
        return self._seen(track)[1] >= self.hits

    def lost(self, track: Track) -> bool:
        """The window's misses already rule the M out."""
        frames, hits = self._seen(track)
        return frames - hits > self.window - self.hits

    def _seen(self, track: Track) -> tuple[int, int]:
        """(frames, hits) over the window: the track's own count while it is younger (every frame, every track)."""
        if len(track.hits) <= self.window:
            return len(track.hits), track.hit_count
        recent = self.recent(track)
        return len(recent), sum(recent)


def confirmation_for(config: TrackerConfig, frame_interval: float | None) -> Confirmation:
    """The M of N of a stream judged every `frame_interval` seconds of stream time (None: not known yet): N the
    frames of `confirm_window` seconds, at least `confirm_min_frames` (and at most the track's record), M
    `confirm_fraction` of them, at least `confirm_min_hits`."""
    c = config
    frames = c.confirm_window / frame_interval if frame_interval and frame_interval > 0.0 else 0.0
    window = min(max(c.confirm_min_frames, round(frames)), MAX_HISTORY)
    hits = min(max(c.confirm_min_hits, round(c.confirm_fraction * window)), window)
    return Confirmation(hits, window)


class Tracker:
    def __init__(self, config: TrackerConfig = TrackerConfig(), model: ClutterModel | None = None,
                 view: float = WIDE_VIEW) -> None:
        """view: the camera's view, horizontal times vertical field of view [rad^2] (the density of false proposals
        is the frame's proposals over it)."""
        self.config = config
        self.model = model
        self.view = view
        self.collect = False  # keep each scored track's features of the last step in `features` (training)
        self.features: list[tuple[Track, Measurement, np.ndarray]] = []
        self.tracks: list[Track] = []
        self._next_id = 1
        self.confirmed_ever = 0
        self.work = TrackWork()  # of the last step
        self.clock = StreamClock()  # the stream time of the steps
        self.confirmation = confirmation_for(config, None)  # of the last step

    @property
    def frame_interval(self) -> float | None:
        """[s] the median interval between the frames judged lately, in stream time (capture stamps)."""
        return self.clock.interval

    def _clock(self, t: float) -> None:
        self.clock.tick(t)
        self.confirmation = confirmation_for(self.config, self.frame_interval)

    def reset(self) -> None:
        self.tracks.clear()

    def step(self, t: float, measurements: list[Measurement], unseen: set[int] = frozenset()) -> list[
            tuple[Track, Measurement]]:
        """Advance every track to frame time t [s] and assign this frame's measurements; returns the
        reported tracks (confirmed, scored at least min_score) that were seen in this frame. The tracks whose ids
        are in `unseen` take no measurement: their target could not be seen where they expect it (past the frame's
        edge, or where the proposal stage does not judge yet), so what they would take is something else."""
        c = self.config
        self._clock(t)
        measurements = self._capped(measurements)
        predict_all(self.tracks, t, c)
        pairs = self._assign(measurements, unseen)
        seen = {id(track) for track, _ in pairs}
        update_all(pairs, c.centroid_spread)
        for track in self.tracks:
            track.record(id(track) in seen)
        used = {id(m) for _, m in pairs}
        for m in measurements:
            if id(m) not in used and not m.proposal.within_change:  # those extend a track, never start one
                if len(self.tracks) < c.max_tracks:
                    self.tracks.append(self._birth(t, m))
                else:
                    self.work.births_refused += 1
        self.tracks = [tr for tr in self.tracks if self._alive(tr, t)]
        self.work.tracks = len(self.tracks)
        self.work.tracks_scored = len(pairs)
        flock = _Flock(self.tracks, c, self.confirmation)
        if self.model is not None or self.collect:
            rows = track_features([track for track, _ in pairs], flock, c, self.confirmation)
            self.features = [(track, m, row) for (track, m), row in zip(pairs, rows, strict=True)]
        if self.model is not None:
            return self._classified(t)
        reported = []
        for (track, m), in_flock in zip(pairs, flock.holds([track for track, _ in pairs]), strict=True):
            self._score(track, bool(in_flock))
            self._acquire(track, t)
            track.reported = self.unreported_reason(track) is None
            if track.reported:
                reported.append((track, m))
        return reported

    def unreported_reason(self, track: Track) -> str | None:
        """Why a scored track seen this frame is not reported (None: it is): "confirm" (not M of N yet), "hold"
        (not acquired yet), "score" (below min_score; with a clutter model, its probability below keep_probability)
        or "shape" (the cues' only: unresolved, tall or not compact)."""
        if not track.confirmed:
            return "confirm"
        if not track.acquired:
            return "hold"
        if self.model is not None:
            return "score" if track.score < self.config.keep_probability else None
        if track.score < self.config.min_score:
            return "score"
        if not (self._resolved(track) and self._not_tall(track) and self._compact(track)):
            return "shape"
        return None

    def _classified(self, t: float) -> list[tuple[Track, Measurement]]:
        """The classifier's score and reporting rule (TrackerConfig: acquire_probability, acquire_frames,
        keep_probability); confirmation (M of N) stays."""
        c = self.config
        if not self.features:
            return []
        probability = self.model.probability(np.array([row for _, _, row in self.features]))
        acquire_frames = self.clock.frames(c.acquire_frames)
        reported = []
        for (track, m, _), p in zip(self.features, probability, strict=True):
            self._confirm(track)
            track.score = track.cues = float(p)
            track.good_frames = track.good_frames + 1 if p >= c.acquire_probability else 0
            track.acquired = track.acquired or (track.confirmed and track.good_frames >= acquire_frames)
            track.reported = track.acquired and p >= c.keep_probability
            if track.reported:
                reported.append((track, m))
        return reported

    def _capped(self, measurements: list[Measurement]) -> list[Measurement]:
        """At most max_measurements, the frame's own proposals before those found inside a change, then the most
        contrasting; strongest first, so that births (which the track cap may refuse) go to them first."""
        self.work = TrackWork(measurements=len(measurements))
        ranked = sorted(measurements, key=lambda m: (m.proposal.within_change, -m.proposal.contrast))
        kept = ranked[:self.config.max_measurements]
        self.work.measurements_dropped = len(ranked) - len(kept)
        return kept

    def _assign(self, measurements: list[Measurement], unseen: set[int]) -> list[tuple[Track, Measurement]]:
        """Assignment over the gated pairs (every pair tested at once) at the least summed cost, confirmed tracks
        first, then the tentative ones on what is left; a pair is made only where the measurement is likelier the
        track's than a false proposal's. A pair's cost is -2 ln of that likelihood ratio: the track's predicted
        density at the measurement, N(z; z_hat, S) P_D, over that of false proposals, lambda (1 - P_D), lambda the
        frame's proposals over the view [1/rad^2], P_D the share of frames a target is seen in (confirm_fraction).
        So a track whose gate has grown over much of the view (coasting, or a near target judged a few times a
        second) takes nothing the clutter is as likely to have made, and pairs are never made for their number: a
        wide-gated track taking the drone's proposal so that the drone's own track could take a blob in its gate
        far off the drone, or a young track on a piece beside the drone doing so, had the drone's acquired track
        report clutter (bench_bearing_load.py)."""
        if not self.tracks or not measurements:
            return []
        c = self.config
        state = np.array([tr.x[:2] for tr in self.tracks])  # (T, 2)
        cov = np.array([tr.p[:2, :2] for tr in self.tracks])  # (T, 2, 2)
        size = np.array([tr.median_log_size for tr in self.tracks])
        extent = np.array([tr.median_extent for tr in self.tracks])
        least = self.clock.frames(c.within_change_min_hits, c.confirm_min_hits)
        takes_within = np.array([tr.hit_count >= least for tr in self.tracks])
        obs = np.array([[m.bearing, m.elevation, m.sigma ** 2, _log_span(m), m.proposal.within_change, _extent(m)]
                        for m in measurements])  # (M, 6)
        rb = wrap_angle(obs[None, :, 0] - state[:, 0, None])
        re = obs[None, :, 1] - state[:, 1, None]
        var = measurement_variance(np.sqrt(obs[None, :, 2]), obs[None, :, 5], extent[:, None], c.centroid_spread)
        a, b, d = cov[:, 0, 0, None] + var, cov[:, 0, 1, None], cov[:, 1, 1, None] + var
        det = a * d - b * b
        d2 = (d * rb * rb - 2.0 * b * rb * re + a * re * re) / det
        gated = ((d2 < CHI2_GATE_2DOF) & (obs[None, :, 3] - size[:, None] <= math.log(c.max_size_ratio))
                 & (takes_within[:, None] | (obs[None, :, 4] == 0.0)))
        self.work.pairs_gated = d2.size
        p_d = c.confirm_fraction
        # the frame's other proposals over the view (one of them may be the target's own: a lone proposal, a drone
        # on open sky judged a few times a second through a wide gate, is not outweighed by itself), at least
        # LONE_CLUTTER of one, so the ratio stays finite
        clutter = max(len(measurements) - 1, LONE_CLUTTER) / self.view * (1.0 - p_d) / p_d
        cost = d2 + np.log(det) + 2.0 * math.log(2.0 * math.pi * clutter)
        worth = gated & (cost < 0.0) & np.array([tr.track_id not in unseen for tr in self.tracks])[:, None]
        confirmed = np.array([tr.confirmed for tr in self.tracks])
        first, then = np.flatnonzero(confirmed), np.flatnonzero(~confirmed)
        pairs, steps = assign(cost[first], worth[first])
        left = np.ones(len(measurements), bool)
        left[[j for _, j in pairs]] = False
        young, more = assign(cost[then], worth[then] & left[None, :])
        self.work.assignment_steps = steps + more
        return [(self.tracks[first[i]], measurements[j]) for i, j in pairs] + [
            (self.tracks[then[i]], measurements[j]) for i, j in young]

    def _birth(self, t: float, m: Measurement) -> Track:
        """A track on an unassigned proposal; its rate unknown up to the fastest the target crosses at that image's
        range (fastest_rate, at the gate's edge), at least `initial_rate_sigma`."""
        rate = max(self.config.initial_rate_sigma, fastest_rate(math.exp(_log_span(m)), self.config) / GATE_SIGMAS)
        p = np.diag([m.sigma ** 2, m.sigma ** 2, rate ** 2, rate ** 2])
        track = Track(self._next_id, np.array([m.bearing, m.elevation, 0.0, 0.0]), p, t, t)
        track.record(True)
        track.remember_shape(m)
        self._next_id += 1
        return track

    def _alive(self, track: Track, t: float) -> bool:
        c = self.config
        if not track.confirmed and self.confirmation.lost(track):
            return False  # a tentative track that can no longer be confirmed
        return t - track.last_hit <= (c.coast if track.confirmed else c.coast / 3.0)

    def _not_tall(self, track: Track) -> bool:
        """A quadrotor is never taller than wide: side on it is arms and rotors, from below an X; trees, poles
        and people are."""
        return statistics.median(track.log_aspects) <= math.log(self.config.max_aspect)

    def _compact(self, track: Track) -> bool:
        """A quadrotor's blob fills most of its box (body, arms and rotors in one bar: 0.76-0.93 of it, the
        median over each drone track of bench_detector's passes; close enough for its X to show from below,
        0.55-0.72); a bird's spread wings make a thin slanted V or streak that fills under half of its box
        (0.28-0.48 over the clutter tracks seen there)."""
        return statistics.median(track.fills) >= self.config.min_fill

    def _resolved(self, track: Track) -> bool:
        """A blob of a few pixels (span <= min_span) is what the codec and the threshold leave of any edge that
        moves a little against the background, a crown's rim against a wall or the horizon; a drone that the
        detector must see (>= 4 px) makes blobs several pixels across."""
        return statistics.median(track.spans) > self.config.min_span

    def _acquire(self, track: Track, t: float) -> None:
        """Clutter is seen in fits (a bird between wing beats, a crown against a wall) and scores high only
        now and then; a drone in view holds a high score. Reporting starts after a hold that runs from the
        track's first frames (the confirmation's M of N inside it), then keeps on. The hold is shorter for a
        track seen in every frame that barely flaps and moves on the sky: what clutter holds a score that
        steadily is a fixed thing the pan keeps revealing."""
        c = self.config
        if track.acquired:
            return
        recent = self.confirmation.recent(track)
        if track.cues < c.acquire_score or len(recent) - sum(recent) > c.acquire_misses:
            track.good_since = None
            return
        track.good_since = t if track.good_since is None else track.good_since
        steady = all(track.hits) and track.flap <= c.steady_flap and track.sky_rate >= c.steady_min_rate
        hold = c.steady_acquire_time if steady else c.acquire_time
        track.acquired = track.confirmed and t - track.good_since >= hold

    def _confirm(self, track: Track) -> None:
        if not track.confirmed and self.confirmation.met(track):
            track.confirmed = True
            self.confirmed_ever += 1

    def _score(self, track: Track, in_flock: bool) -> None:
        c = self.config
        self._confirm(track)
        recent = self.confirmation.recent(track)
        steadiness = sum(recent) / len(recent)  # over the frames since birth while younger than the window
        crossing = track.sky_rate / max(track.angular_span, 1e-6)  # [spans per second]
        limit = c.target_max_speed / (c.target_span * c.thinnest_span_ratio)
        speed_term = 1.0 if crossing <= limit else math.exp(-(crossing - limit) / (0.5 * limit))
        flap = 0.0
        early = max(0, c.settle_hits - (track.shape_count - len(track.log_sizes)))
        # the shapes of the last FLAP_MEMORY reference frames of stream time: at a third of the frames a step in the
        # drone's contrast (a dark crown passing behind it) would hold the cue three times as long
        kept = self.clock.frames(FLAP_MEMORY, FLAP_MIN_SHAPES)
        silhouettes, aspects = list(track.log_silhouettes)[early:][-kept:], list(track.log_aspects)[early:][-kept:]
        if len(silhouettes) >= FLAP_MIN_SHAPES:
            swing = _std(silhouettes)
            if track.sky_rate < c.silhouette_min_rate:  # still: its background stays, its foreground counts too
                swing = max(swing, 2.0 * _std(list(track.log_sizes)[early:][-kept:]))  # ln(span^2)
            flap = max(swing, _std(aspects) * ASPECT_WEIGHT)  # wings
        track.flap = flap
        flap_term = 1.0 if flap <= c.flap_limit else math.exp(-(flap - c.flap_limit) / 0.15)
        track.cues = speed_term * flap_term * (0.2 if in_flock else 1.0)
        track.score = steadiness * track.cues


def track_features(tracks: list[Track], flock: _Flock, c: TrackerConfig, confirmation: Confirmation) -> np.ndarray:
    """(n, len(FEATURES)): the clutter classifier's features of each track as it stands (clutter_model.FEATURES).
    The frame's tracks go through each array step together (their blobs' logs, their nearest mates), so the cost
    is a few array calls a frame and a short loop of sums and medians per track."""
    if not tracks:
        return np.zeros((0, len(FEATURES)))
    # every track's blobs end to end (spans and silhouettes are remembered together, one of each per shape)
    count = [len(tr.spans) for tr in tracks]
    spans = np.maximum(np.fromiter(chain.from_iterable(tr.spans for tr in tracks), float, sum(count)), 1.0)
    silhouettes = np.fromiter(chain.from_iterable(tr.log_silhouettes for tr in tracks), float, sum(count))
    log_spans = np.log(spans).tolist()
    ratios = (silhouettes - np.log(np.maximum((spans + BLOB_RIM) ** 2, 1.0))).tolist()
    mates = flock.nearest(tracks)
    rows, first = [], 0
    for track, n, (mate_distance, mate_rate) in zip(tracks, count, mates, strict=True):
        blobs = slice(first, first + n)
        first += n
        rows.append(_feature_values(track, log_spans[blobs], ratios[blobs], c, confirmation)
                    + [mate_distance, mate_rate])
    return capped(np.array(rows, float))


def _feature_values(track: Track, log_spans: list[float], ratios: list[float], c: TrackerConfig,
                    confirmation: Confirmation) -> list[float]:
    """FEATURES of one track but its mates': log_spans ln(max(span, 1 px)) and ratios its silhouette_ratio terms,
    one per blob remembered."""
    hits = list(track.hits)
    recent = hits[-confirmation.window:]  # Confirmation.recent
    limit = c.target_max_speed / (c.target_span * c.thinnest_span_ratio)  # [spans per second]
    early = max(0, c.settle_hits - (track.shape_count - len(track.log_sizes)))  # the first blobs, still settling
    log_aspects, log_contrasts, innovations = list(track.log_aspects), list(track.log_contrasts), track.innovations
    return [
        track.hit_count, sum(recent) / len(recent),  # hits, steadiness
        track.sky_rate / max(track.angular_span, 1e-6) / limit,  # speed_fraction
        _std(list(track.log_silhouettes)[early:]), _std(log_aspects[early:]), _std(log_spans[early:]),  # flap_*
        _std(log_contrasts),  # contrast_swing
        _median(track.fills), _median(log_aspects), _median(track.spans),  # fill, aspect, span
        _median(ratios), math.exp(_median(log_contrasts)),  # silhouette_ratio, contrast
        math.sqrt(math.fsum([x * x for x in innovations]) / len(innovations)) if innovations else 0.0,  # jitter
        sum(track.within) / len(track.within),  # within_change
    ]


def _std(values: list[float]) -> float:
    """The population standard deviation (np.std's) of a short list, 0 under two values (np.std's generic overhead
    was most of a scored track's cost)."""
    n = len(values)
    if n < 2:
        return 0.0
    mean = math.fsum(values) / n
    return math.sqrt(max(math.fsum([(v - mean) ** 2 for v in values]) / n, 0.0))


def _median(values) -> float:
    """statistics.median of a short non-empty sequence, without its call overhead: the middle value, or the mean of
    the middle two."""
    ordered = sorted(values)
    half = len(ordered) // 2
    return ordered[half] if len(ordered) % 2 else (ordered[half - 1] + ordered[half]) / 2


class _Flock:
    """The flock cue over one frame's tracks, their states gathered once: a track flies in a flock when another
    track (with half the confirmation's hits) keeps within `flock_radius` of it at an angular velocity within
    `flock_rate`, and is no nearer than their spans (nearer, they are pieces of one object, not mates)."""

    def __init__(self, tracks: list[Track], c: TrackerConfig, confirmation: Confirmation) -> None:
        self.c = c
        least = confirmation.hits // 2
        mates = [tr for tr in tracks if tr.hit_count >= least] if c.flock_radius > 0.0 else []
        self.mates = mates
        self.x = np.array([tr.x for tr in mates]).reshape(-1, 4)
        self.spans = np.array([tr.angular_span for tr in mates])
        self.index = {id(tr): k for k, tr in enumerate(mates)}

    def holds(self, tracks: list[Track]) -> np.ndarray:
        """(n,) bool: which of the tracks fly in a flock (every track against every mate at once)."""
        if not self.mates or not tracks:
            return np.zeros(len(tracks), bool)
        x = np.array([tr.x for tr in tracks])[:, :, None]  # (n, 4, 1) against the mates' (m,)
        mates = self.x.T[None]  # (1, 4, m)
        apart = np.hypot(wrap_angle(mates[:, 0] - x[:, 0]) * np.cos(x[:, 1]),
                         mates[:, 1] - x[:, 1])
        rate_off = np.hypot(mates[:, 2] - x[:, 2], mates[:, 3] - x[:, 3])
        spans = np.array([tr.angular_span for tr in tracks])[:, None]
        mate = (apart < self.c.flock_radius) & (apart >= spans + self.spans[None]) & (rate_off < self.c.flock_rate)
        for k, tr in enumerate(tracks):
            if id(tr) in self.index:
                mate[k, self.index[id(tr)]] = False
        return mate.any(axis=1)

    def nearest(self, tracks: list[Track]) -> list[tuple[float, float]]:
        """Each track's nearest other track (with half the confirmation's hits): its distance in the two tracks'
        spans summed, and its angular velocity off this track's over this track's speed plus 1 deg/s (clutter_model's
        mate_distance, mate_rate; (200, 10) when there is none). Every track against every mate at once."""
        if not self.mates:
            return [(200.0, 10.0)] * len(tracks)
        x = np.array([tr.x for tr in tracks])  # (n, 4) against the mates' (m,)
        span = np.array([tr.angular_span for tr in tracks])
        cos = np.array([math.cos(tr.x[1]) for tr in tracks])
        apart = np.hypot(wrap_angle(self.x[None, :, 0] - x[:, 0, None]) * cos[:, None],
                         self.x[None, :, 1] - x[:, 1, None]) / (span[:, None] + self.spans[None])
        for k, tr in enumerate(tracks):
            if id(tr) in self.index:
                apart[k, self.index[id(tr)]] = math.inf  # not its own mate
        nearest = np.argmin(apart, axis=1).tolist()
        out = []
        for k, (tr, j) in enumerate(zip(tracks, nearest, strict=True)):
            if len(self.mates) == 1 and id(tr) in self.index:
                out.append((200.0, 10.0))  # its only mate is itself
                continue
            mate = self.x[j]
            rate_off = math.hypot(mate[2] - tr.x[2], mate[3] - tr.x[3]) / (tr.sky_rate + math.radians(1.0))
            out.append((float(apart[k, j]), float(min(rate_off, 10.0))))
        return out
