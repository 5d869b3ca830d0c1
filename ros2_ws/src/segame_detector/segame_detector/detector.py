"""The detector's pipeline on one camera, without ROS: frame + its pan -> sightings of a small drone.

Per frame (grey levels): the ego-motion homography of the pan since the previous frame (refined by
registration where there is texture, ego_motion.py), the panning background model and its proposals
(background.py), each proposal's ray in the map frame (intrinsics.py), and multi-frame tracks
(tracks.py). A frame whose pan is unknown (the caller could not place it in time) is skipped: nothing is
reported from a frame the pipeline cannot register, and the model is kept as it was, so the next frame whose pan is
known is registered against the last one judged (a pan is known at both ends) like a frame a slow reader skipped.

Every window is stream time (the frames' capture stamps, stream_time.py): the background's learning rates
and warm-up, set per frame at 15 fps, are paced by the stream time since the frame before, so a reader that
judges a third of the frames learns the same scene in the same seconds, and only a gap longer than the
background's memory (`max_gap`) starts it over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from .background import BackgroundConfig, PanningBackground, Proposal, Work
from .clutter_model import ClutterModel
from .ego_motion import RefineConfig, Warp, YawRefiner
from .frame_memory import freeze_startup_objects, keep_frame_memory
from .intrinsics import CameraGeometry
from .stream_time import StreamClock, learning_rate
from .tracks import BLOB_RIM, Measurement, Tracker, TrackerConfig, TrackWork

CENTROID_SIGMA = 0.7  # [px] 1-sigma of a blob centroid in the image tracker's filter (its gates, its noise)


@dataclass(frozen=True)
class DetectorConfig:
    background: BackgroundConfig = field(default_factory=BackgroundConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    refine: RefineConfig = field(default_factory=RefineConfig)
    use_registration: bool = False  # refine the pan increment by registration (ego_motion.py: off, see there)
    # [s] of stream time between two frames judged: a longer gap restarts the background. Past it the paced mean
    # keeps under 1 % of what it knew ((1 - alpha)^(gap * 15 fps), BackgroundConfig.alpha) and the variance
    # under a third: what is left is no model to judge against. A slow reader (a loaded machine, 1-3 frames/s) keeps it
    max_gap: float = 4.0
    # Tracks whose gates come first in a frame over its budget: those with at least `gate_min_hits` hits, the most
    # hits first, at most `max_gates` of them; a gate is the track's predicted pixel with a radius of `gate_sigmas`
    # of its predicted bearing and elevation spread, plus `gate_margin`, at most `gate_max_radius`
    max_gates: int = 40
    gate_min_hits: int = 3
    gate_sigmas: float = 4.0
    gate_margin: float = 6.0  # [px]
    gate_max_radius: float = 60.0  # [px]
    # Selective update (background._held): the model keeps what it knew behind each reported track's target, over its
    # foreground inside the box of the track's blobs (their median size) where the track predicts it, widened by
    # `hold_margin` and `hold_sigmas` of the predicted pixel's spread, that spread at most `hold_max_spread`: the
    # target's own pixels, not the changes beside it (what is held stays foreground: a scene edge the pan brings past
    # the drone, held in a wider box, grew into its blob). False: the model learns a reported target as any
    hold_reported: bool = True
    hold_margin: float = 1.0  # [px]
    hold_sigmas: float = 3.0
    hold_max_spread: float = 2.0  # [px]
    min_range: float = 1.5  # [m] nearest the target is looked for: blobs larger than its image there are not it
    # 1-sigma of a reported centroid against the target's true image, each axis: the image's share of each
    # sighting's stated angle sigmas, sqrt(ray_centroid_sigma^2 + (ray_centroid_sigma_per_span * extent)^2) [px], the
    # extent the blob box's width (u: bearing) or height (v: elevation) [px]: a larger image's centroid strays more
    # along it (blur, the rotors, the background's edge). Fitted on the sim's rendered frames through H.264
    # (bench_centroid_sigma.py, docs/detector.md); the image tracker's CENTROID_SIGMA is a gate's, not this. A real
    # camera's is to be measured the same way
    ray_centroid_sigma: float = 0.09  # [px]
    ray_centroid_sigma_per_span: float = 0.012  # [px per px of extent]


@dataclass(frozen=True)
class DroneSighting:
    time: float  # frame capture time [s]
    bearing: float  # [rad] map frame, CCW from +x
    elevation: float  # [rad]
    bearing_sigma: float  # [rad] 1-sigma (track filter, plus the pan's own uncertainty)
    elevation_sigma: float  # [rad]
    u: float  # [px] centroid
    v: float  # [px]
    box: tuple[int, int, int, int]  # x, y, width, height [px]
    score: float  # [0, 1]
    track_id: int


@dataclass(frozen=True)
class FrameResult:
    sightings: list[DroneSighting]
    proposals: list[Proposal]
    yaw: float  # [rad] the pan the frame was judged at (the caller's)
    registered: bool  # the image refined the pan increment
    work: Work = field(default_factory=Work)  # what the proposal stage did
    track_work: TrackWork = field(default_factory=TrackWork)  # what the tracking stage did


class Detector:
    def __init__(self, geometry: CameraGeometry, config: DetectorConfig = DetectorConfig(),
                 clutter_model: ClutterModel | None = None) -> None:
        """clutter_model: the classifier that scores tracks (clutter_model.py); None: the hand-set cues."""
        keep_frame_memory()  # the frame's arrays reuse the last frame's pages (frame_memory.py)
        freeze_startup_objects()  # a full collection walks only what the detector made since (frame_memory.py)
        self.config = config
        self._nominal = geometry
        self._geometry = geometry
        self._base_background = self._background_config(geometry)
        self.background = PanningBackground(self._base_background)
        self.tracker = Tracker(config.tracker, clutter_model, geometry.view)
        self._refiner = YawRefiner(geometry, config.refine)
        self._last: tuple[float, float] | None = None  # (time, yaw) of the previous frame
        self._clock = StreamClock()  # the stream time of the frames given
        self._learning_since: float | None = None  # [s] stream time of the background's first frame since a restart

    def _background_config(self, geometry: CameraGeometry) -> BackgroundConfig:
        span = geometry.focal * self.config.tracker.target_span / self.config.min_range + 2 * BLOB_RIM  # [px]
        return replace(self.config.background, max_area=int(min(self.config.background.max_area, span * span)))

    @property
    def geometry(self) -> CameraGeometry:
        return self._geometry

    def reset(self) -> None:
        """Forget the background and the frame history (tracks coast on their own clock)."""
        self.background.reset()
        self._refiner.reset()
        self._last = None
        self._learning_since = None

    @property
    def learnt(self) -> float:
        """[s] of stream time the background has learnt since it last started over (0: not learning)."""
        return self._last[0] - self._learning_since if self._last and self._learning_since is not None else 0.0

    def _paced(self, gap: float) -> BackgroundConfig:
        """The background's settings for a frame `gap` [s] of stream time after the one before: its per-frame
        learning rates for that gap, its warm-up in the frames of the same stream time at the stream's rate."""
        base = self._base_background
        return replace(base, alpha=learning_rate(base.alpha, gap),
                       alpha_foreground=learning_rate(base.alpha_foreground, gap),
                       alpha_variance=learning_rate(base.alpha_variance, gap), warmup=self._clock.frames(base.warmup))

    def process(self, image: np.ndarray, t: float, yaw: float | None, pan_sigma: float = 0.0) -> FrameResult:
        """One frame captured at t [s] with map-frame pan `yaw` [rad] (None: unknown, the frame is skipped)
        known to `pan_sigma` [rad]."""
        proposals, registered = self.propose(image, t, yaw)
        if yaw is None:
            return FrameResult([], [], math.nan, False)
        sightings = self.track(t, yaw, proposals, pan_sigma)
        return FrameResult(sightings, proposals, yaw, registered, self.background.work, self.tracker.work)

    def propose(self, image: np.ndarray, t: float, yaw: float | None) -> tuple[list[Proposal], bool]:
        """The stages before tracking: this frame's proposals, and whether registration refined the pan."""
        gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        h, w = gray.shape
        if (w, h) != (self._geometry.width, self._geometry.height):
            self._geometry = self._nominal.scaled_to(w, h)
            self._refiner = YawRefiner(self._geometry, self.config.refine)
            self._base_background = self._background_config(self._geometry)
            self.background = PanningBackground(self._base_background)
            self.reset()
        if yaw is None:  # skipped, as a frame the reader never took: the stream time runs on to the next one judged
            return [], False
        gap = self._clock.tick(t)
        warp, registered = None, False
        if self._last is not None and gap is not None and gap <= self.config.max_gap:
            self.background.config = self._paced(gap)
            judged_yaw = yaw
            if self.config.use_registration:
                judged_yaw, registered = self._refiner.refine(gray, self._last[1], yaw)
            warp = Warp.between(self._geometry, self._last[1], judged_yaw)
        else:
            self.reset()
            if self.config.use_registration:
                self._refiner.refine(gray, yaw, yaw)  # its first image
            self._learning_since = t
        self._last = (t, yaw)
        return self.background.apply(gray, warp, self.gates(t, yaw), self.held(t, yaw)), registered

    def held(self, t: float, yaw: float) -> np.ndarray:
        """(n, 4) boxes (x0, y0, x1, y1) [px] where the targets of the tracks reported the last frame they were seen in
        are expected in the frame at time t and pan yaw (DetectorConfig.hold_reported): the background holds their
        foreground there."""
        c = self.config
        tracks = [tr for tr in self.tracker.tracks if tr.reported] if c.hold_reported else []
        if not tracks:
            return np.zeros((0, 4))
        g = self._geometry
        state = np.array([tr.x for tr in tracks])
        dt = np.array([max(t - tr.time, 0.0) for tr in tracks])
        spread = np.array([math.sqrt(max(tr.p[0, 0] + 2 * d * tr.p[0, 2] + d * d * tr.p[2, 2],
                                         tr.p[1, 1] + 2 * d * tr.p[1, 3] + d * d * tr.p[3, 3], 0.0))
                           for tr, d in zip(tracks, dt, strict=True)])
        uv, ahead = g.pixels(state[:, 0] + state[:, 2] * dt, state[:, 1] + state[:, 3] * dt, yaw)
        half = 0.5 * g.focal * np.array([tr.box_size for tr in tracks]) + (
            c.hold_margin + np.minimum(c.hold_sigmas * g.focal * spread, c.hold_max_spread))[:, None]
        return np.column_stack([uv - half, uv + half + 1.0])[ahead]

    def gates(self, t: float, yaw: float) -> np.ndarray:
        """(n, 4) (u, v, radius [px], takes within): where the steadiest tracks are expected in the frame at time t
        and pan yaw, the proposal stage's first call on its budget (and the tracking stage's); the last column is 1
        where the track has the hits to take a proposal found inside a change (the only changes searched)."""
        c = self.config
        tracks = [tr for tr in self.tracker.tracks if tr.hit_count >= c.gate_min_hits]
        tracks = sorted(tracks, key=lambda tr: -tr.hit_count)[:c.max_gates]
        if not tracks:
            return np.zeros((0, 4))
        state = np.array([tr.x for tr in tracks])
        dt = np.array([max(t - tr.time, 0.0) for tr in tracks])
        sigma = np.array([math.sqrt(max(tr.p[0, 0], tr.p[1, 1], 0.0)) for tr in tracks])
        rate_sigma = np.array([math.sqrt(max(tr.p[2, 2], tr.p[3, 3], 0.0)) for tr in tracks])
        uv, ahead = self._geometry.pixels(state[:, 0] + state[:, 2] * dt, state[:, 1] + state[:, 3] * dt, yaw)
        radius = np.minimum(self._geometry.focal * c.gate_sigmas * (sigma + rate_sigma * dt) + c.gate_margin,
                            c.gate_max_radius)
        takes = np.array([tr.hit_count >= c.tracker.within_change_min_hits for tr in tracks], float)
        return np.column_stack([uv, radius, takes])[ahead]

    def track(self, t: float, yaw: float, proposals: list[Proposal], pan_sigma: float = 0.0) -> list[DroneSighting]:
        """The tracking stage alone: this frame's sightings from its proposals (what process() does after the
        background model; a recording of proposals can be replayed through it with other tracker settings)."""
        g = self._geometry
        if proposals:
            uv = np.array([[p.u, p.v] for p in proposals])
            bearings, elevations = g.bearing_elevation(uv, yaw)
        else:
            bearings = elevations = np.zeros(0)
        sigma = CENTROID_SIGMA / g.focal
        measurements = [Measurement(float(b), float(e), sigma, g.focal, p)
                        for b, e, p in zip(bearings, elevations, proposals, strict=True)]
        measurements, dropped = self._gated_first(measurements, t, yaw)
        out = []
        reported = self.tracker.step(t, measurements, self._unseen(t, yaw))
        self.tracker.work.measurements_dropped += dropped
        self.tracker.work.measurements += dropped
        for track, m in reported:
            p = m.proposal
            ray_u, ray_v = (math.hypot(self.config.ray_centroid_sigma, self.config.ray_centroid_sigma_per_span * extent)
                            / g.focal for extent in (p.width, p.height))
            out.append(DroneSighting(t, m.bearing, m.elevation, math.hypot(ray_u, pan_sigma), ray_v,
                                     p.u, p.v, (p.x, p.y, p.width, p.height), track.score, track.track_id))
        return out

    def _unseen(self, t: float, yaw: float) -> set[int]:
        """The ids of the confirmed tracks whose target could not have been proposed in this frame where it is
        expected: its image (the track's larger extent, square) about its predicted pixel reaches past the frame or
        touches pixels the background does not judge yet (the strip the pan has just revealed)."""
        tracks = [tr for tr in self.tracker.tracks if tr.confirmed]
        if not tracks:
            return set()
        state = np.array([tr.x for tr in tracks])
        dt = np.array([max(t - tr.time, 0.0) for tr in tracks])
        uv, ahead = self._geometry.pixels(state[:, 0] + state[:, 2] * dt, state[:, 1] + state[:, 3] * dt, yaw)
        size = np.array([tr.median_extent for tr in tracks]) * self._geometry.focal
        hidden = self.background.unproposable(np.column_stack([uv, size, size])) | ~ahead
        return {tr.track_id for tr, h in zip(tracks, hidden, strict=True) if h}

    def _gated_first(self, measurements: list[Measurement], t: float, yaw: float) -> tuple[list[Measurement], int]:
        """At most the tracker's max_measurements, those inside the gates of the steadiest tracks first, then the
        tracker's own order (the frame's own proposals before those inside a change, then the most contrasting):
        the drone's track keeps its proposal in a frame that floods (the drops are counted in the tracker's work)."""
        cap = self.config.tracker.max_measurements
        if len(measurements) <= cap:
            return measurements, 0
        gates = self.gates(t, yaw)
        uv = np.array([[m.proposal.u, m.proposal.v] for m in measurements])
        inside = np.zeros(len(measurements), bool)
        if len(gates):
            d2 = (uv[:, None, 0] - gates[None, :, 0]) ** 2 + (uv[:, None, 1] - gates[None, :, 1]) ** 2
            inside = np.any(d2 <= gates[None, :, 2] ** 2, axis=1)
        order = sorted(range(len(measurements)), key=lambda k: (not inside[k], measurements[k].proposal.within_change,
                                                                -measurements[k].proposal.contrast))
        return [measurements[k] for k in order[:cap]], len(measurements) - cap
