"""The detector's pipeline on one camera, without ROS: frame + its pan -> sightings of a small drone.

Per frame (grey levels): the ego-motion homography of the pan since the previous frame (refined by
registration where there is texture, ego_motion.py), the panning background model and its proposals
(background.py), each proposal's ray in the map frame (intrinsics.py), and multi-frame tracks
(tracks.py). A frame whose pan is unknown (the caller could not place it in time) resets the model
instead of being judged: nothing is reported from a frame the pipeline cannot register.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from .background import BackgroundConfig, PanningBackground, Proposal, Work
from .clutter_model import ClutterModel
from .ego_motion import RefineConfig, Warp, YawRefiner
from .intrinsics import CameraGeometry
from .tracks import BLOB_RIM, Measurement, Tracker, TrackerConfig, TrackWork

CENTROID_SIGMA = 0.7  # [px] 1-sigma of a blob centroid on a small target


@dataclass(frozen=True)
class DetectorConfig:
    background: BackgroundConfig = field(default_factory=BackgroundConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    refine: RefineConfig = field(default_factory=RefineConfig)
    use_registration: bool = False  # refine the pan increment by registration (ego_motion.py: off, see there)
    max_gap: float = 0.5  # [s] a longer gap between frames restarts the background
    min_range: float = 1.5  # [m] nearest the target is looked for: blobs larger than its image there are not it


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
        self.config = config
        self._nominal = geometry
        self._geometry = geometry
        self.background = PanningBackground(self._background_config(geometry))
        self.tracker = Tracker(config.tracker, clutter_model)
        self._refiner = YawRefiner(geometry, config.refine)
        self._last: tuple[float, float] | None = None  # (time, yaw) of the previous frame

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
            self.background = PanningBackground(self._background_config(self._geometry))
            self.reset()
        if yaw is None:
            self.reset()
            return [], False
        warp, registered = None, False
        if self._last is not None and 0.0 < t - self._last[0] <= self.config.max_gap:
            judged_yaw = yaw
            if self.config.use_registration:
                judged_yaw, registered = self._refiner.refine(gray, self._last[1], yaw)
            warp = Warp.between(self._geometry, self._last[1], judged_yaw)
        else:
            self.reset()
            if self.config.use_registration:
                self._refiner.refine(gray, yaw, yaw)  # its first image
        self._last = (t, yaw)
        return self.background.apply(gray, warp), registered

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
        out = []
        for track, m in self.tracker.step(t, measurements):
            p = m.proposal
            out.append(DroneSighting(t, m.bearing, m.elevation, math.hypot(sigma, pan_sigma), sigma,
                                     p.u, p.v, (p.x, p.y, p.width, p.height), track.score, track.track_id))
        return out
