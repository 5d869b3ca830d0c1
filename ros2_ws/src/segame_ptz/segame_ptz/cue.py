"""Cue-to-track (docs/tracker.md): the driver leaves its sweep to hold a confirmed drone in the middle
of its frame, for at most `max_time` or until the track is lost, then rejoins the schedule (no ROS).

The driver's tracker (tracking.py) already picks, from the calibrated motion model (speed per level,
latency, coast), the command whose predicted pan stays closest to a reference over the next
seconds. A cue changes only the reference: the bearing, from this camera's mount, of the track's
constant-velocity prediction, instead of psi(t). When the cue ends the reference is psi(t) again
and the same planner drives the camera onto the schedule's current phase (where the sweep is now,
not where it was when the cue began), so the plan's timing is kept. A camera cues the track the
tracker names it for (FusedTrack.cue_camera), each track once, and not again within `rest_time`
of its last cue (0 = one sweep period), so it sweeps at least a full period between two cues. A cue ends
when its track names another camera: the tracker gives the cue to another camera once the cued one no longer
sees the drone, and only the tracker's count of cueing cameras (`cue_cameras`) may leave their sweeps.

A cued track that one camera alone sees is published as a ray (range unknown); the cue follows it all the same
(`along_ray`): the drone is on that ray, at the range from this camera of the last 3-D state if the ray is this
camera's own, else where the ray passes nearest the last 3-D state's prediction, and is held there until the next
ray: a ray says nothing of the drone's motion, and the last 3-D state's velocity, carried over the planner's
horizon, goes stale on a turn (docs/tracker.md, cue-to-track live). Only a 3-D track starts a cue.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from segame_common.pan_schedule import wrap_angle
from segame_common.settings import check_settings, setting

OFF = "off"
ON_CONFIRM = "on_confirm"
MODES = (OFF, ON_CONFIRM)
KIND_RAY = 0  # segame_msgs/FusedTrack.KIND_RAY
OWN_RAY = 0.5  # [m] a ray starting this close to this camera's mount is its own


@dataclass(frozen=True)
class CueConfig:
    """The node declares `cue_<field>` parameters from these fields (their defaults, descriptions, ranges)."""

    mode: str = setting(OFF, "cue-to-track: off | on_confirm (docs/tracker.md)")
    max_time: float = setting(15.0, "longest cue [s]", 0.5, 3600.0)
    track_timeout: float = setting(1.0, "a cue ends when its track goes unheard this long [s]", 0.1, 60.0)
    rest_time: float = setting(0.0, "least time between two cues [s]; 0 = one sweep period", 0.0, 3600.0)
    velocity_time: float = setting(1.0, "the track's velocity is followed as decaying with this time constant [s] "
                                   "(docs/tracker.md, Cue-to-track)", 0.05, 3600.0)
    start_wait: float = setting(3.0, "longest wait for the axis to pan the drone's way before a cue starts [s]; "
                                "0 = at once (docs/tracker.md, Cue-to-track)", 0.0, 3600.0)
    start_within: float = setting(0.0, "a cue starts at once with the drone this close to the pan [deg]; 0 = only "
                                  "the axis's motion and cue_start_wait decide", 0.0, 180.0)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"cue_mode: {self.mode!r} is not one of {', '.join(MODES)}")
        try:
            check_settings(self)
        except ValueError as exc:
            raise ValueError(f"cue_{exc}") from None


@dataclass(frozen=True)
class CueRay:
    """A track one camera alone sees (segame_msgs/FusedTrack of kind RAY): its last ray."""

    origin: np.ndarray  # [m] that camera's mount, map frame
    bearing: float  # [rad] map frame, CCW from +x
    elevation: float  # [rad]


@dataclass(frozen=True)
class CueTrack:
    """What a cue needs of one fused track (segame_msgs/FusedTrack): of kind FUSED its state, of kind RAY its ray
    (`ray`, `stamp` its capture time; position and velocity then unused)."""

    track_id: int
    stamp: float  # [s] the instant position and velocity hold at
    position: np.ndarray  # [m] map frame
    velocity: np.ndarray  # [m/s]
    confirmed: bool
    cue_camera: str
    ray: CueRay | None = None


class Cue:
    def __init__(self, camera_id: str, config: CueConfig, log: Callable[[str], None] = lambda _: None) -> None:
        self.camera_id = camera_id
        self.cfg = config
        self.mount: np.ndarray | None = None
        self.active: CueTrack | None = None
        # a track this camera may cue, waiting for the axis to pan its way (`start_wait`), since `pending_since`
        self.pending: CueTrack | None = None
        self.pending_since = self.pending_heard = -math.inf
        self.last_fused: CueTrack | None = None  # the cued track's newest 3-D state: a ray's range and motion
        self.started = self.last_heard = -math.inf
        self.rest_until = -math.inf
        self.cued: set[int] = set()  # track ids already cued: each once
        self.count = 0
        self.refused = 0
        self.last_end = ""
        # the camera the tracker named for the cued track, if another: a later message may name none again (the
        # tracker clears a camera that stops seeing the track), so the cue ends on this, not on the newest message
        self.given_to = ""
        self._log = log
        self._lock = threading.Lock()  # tracks arrive on the node's subscription, the driver ticks on a timer

    def set_mount(self, position) -> None:
        self.mount = np.asarray(position, dtype=float).reshape(3)

    def offer(self, track: CueTrack, now: float) -> None:
        """A track from /segame/tracks: refreshes the cue's track, or starts a cue on it."""
        with self._lock:
            self._offer(track, now)

    def _offer(self, track: CueTrack, now: float) -> None:
        ray = track.ray
        values = (track.position, track.velocity) if ray is None else (ray.origin, ray.bearing, ray.elevation)
        if not (math.isfinite(track.stamp) and all(np.all(np.isfinite(v)) for v in values)):
            self.refused += 1  # a track that cannot be pointed at: the camera keeps what it does
            return
        if self.active is not None and track.track_id == self.active.track_id:
            if track.cue_camera not in ("", self.camera_id):
                self.given_to = track.cue_camera  # kept until the next tick ends the cue (see reference)
            if ray is None:
                self.active = self.last_fused = track
            elif self.last_fused is not None and self.mount is not None:
                self.active = along_ray(track, self.last_fused, self.mount)
            self.last_heard = now
            return
        if ray is not None:
            return  # a ray (range unknown) only carries on a cue
        if self.pending is not None and track.track_id == self.pending.track_id:
            if track.cue_camera not in ("", self.camera_id):
                self.pending = None  # the tracker named another camera while this one waited
            else:
                self.pending, self.pending_heard = track, now
        if (self.cfg.mode == ON_CONFIRM and self.active is None and self.mount is not None and track.confirmed
                and track.cue_camera == self.camera_id and track.track_id not in self.cued
                and now >= self.rest_until):
            if self.pending is None or self.pending.track_id != track.track_id:
                self.pending_since = now
            self.pending, self.pending_heard = track, now

    def _start(self, now: float, axis: tuple[float, float] | None) -> None:
        """Start the pending cue if the axis's own motion does not carry it away from the drone (`axis`: its map
        angle [rad] and rate [rad/s]; None: unknown, start at once), the drone is within `start_within` of the pan,
        or it has waited `start_wait`. Reversing a sweep costs the latency and the coast at the sweep's speed (1.09 s
        on the RLC-823A) before the axis turns at all: live, most of a cue's frames off the drone were those."""
        track = self.pending
        if now - self.pending_heard > self.cfg.track_timeout:
            self.pending = None
            return
        if axis is not None and now - self.pending_since < self.cfg.start_wait:
            offset = wrap_angle(float(bearing(track, self.mount, now, self.cfg.velocity_time)) - axis[0])
            if abs(offset) > math.radians(self.cfg.start_within) and axis[1] * offset < 0.0:
                return
        self.pending = None
        self.active, self.started, self.last_heard = track, now, self.pending_heard
        self.last_fused = track
        self.cued.add(track.track_id)
        self.count += 1
        self._log(f"cue on track {track.track_id} for at most {self.cfg.max_time:.1f} s (waited "
                  f"{max(now - self.pending_since, 0.0):.1f} s for the axis)")  # offers and ticks: two threads' clocks

    def track_ended(self, track_id: int, now: float, period: float) -> None:
        with self._lock:
            if self.active is not None and self.active.track_id == track_id:
                self._end(now, period, "the track ended")
            if self.pending is not None and self.pending.track_id == track_id:
                self.pending = None

    def reference(self, now: float, period: float,
                  axis: tuple[float, float] | None = None) -> Callable[[np.ndarray], np.ndarray] | None:
        """The map-frame angle the camera should hold over time while a cue lasts, else None (the schedule).
        `axis`: the axis's map angle [rad] and rate [rad/s] now, for when a pending cue starts (`_start`)."""
        with self._lock:
            if self.active is None and self.pending is not None:
                self._start(now, axis)
            if self.active is None:
                return None
            if now - self.started >= self.cfg.max_time:
                self._end(now, period, f"its {self.cfg.max_time:.1f} s are up")
            elif now - self.last_heard > self.cfg.track_timeout:
                self._end(now, period, f"the track went unheard for {self.cfg.track_timeout:.1f} s")
            elif self.given_to:  # the tracker holds cue_cameras at once
                self._end(now, period, f"the tracker gave the cue to {self.given_to}")
            if self.active is None:
                return None
            track, mount = self.active, self.mount
        velocity_time = self.cfg.velocity_time
        return lambda t: bearing(track, mount, t, velocity_time)

    def _end(self, now: float, period: float, why: str) -> None:
        self._log(f"cue on track {self.active.track_id} ends after {now - self.started:.1f} s ({why}); back to "
                  f"the schedule")
        self.last_end = why
        self.active = self.last_fused = None
        self.given_to = ""
        self.rest_until = now + (self.cfg.rest_time or period)


def bearing(track: CueTrack, mount: np.ndarray, t, velocity_time: float = math.inf) -> np.ndarray:
    """Bearing [rad] from `mount` of the track's prediction at times `t`: its velocity decaying with the time
    constant `velocity_time` T after the stamp (a first-order Gauss-Markov velocity, Singer's manoeuvre model:
    the drone at p + v T (1 - exp(-dt / T)); T infinite is the constant-velocity prediction). The driver's planner
    scores its commands over 3 s ahead; a constant velocity carried that far on the live bench's circle (its bearing
    turning at 1.4 deg/s^2) led the drone by up to 6 deg at a turn, and the planner led it with the axis."""
    dt = np.asarray(t, dtype=float) - track.stamp
    if math.isfinite(velocity_time):
        dt = np.where(dt > 0.0, velocity_time * -np.expm1(-np.maximum(dt, 0.0) / velocity_time), dt)
    p = track.position[None, :] + np.atleast_1d(dt)[:, None] * track.velocity[None, :]
    return np.arctan2(p[:, 1] - mount[1], p[:, 0] - mount[0]).reshape(np.shape(dt))


def along_ray(track: CueTrack, fused: CueTrack, mount: np.ndarray) -> CueTrack:
    """A ray track as a state to point at: the point of its ray at the last 3-D state's range from `mount` (the
    ray is this camera's) or nearest that state's prediction to the ray's instant (another camera's), standing
    still from the ray's instant on (the next ray moves it)."""
    ray = track.ray
    ce = math.cos(ray.elevation)
    u = np.array([ce * math.cos(ray.bearing), ce * math.sin(ray.bearing), math.sin(ray.elevation)])
    predicted = fused.position + (track.stamp - fused.stamp) * fused.velocity
    if float(np.linalg.norm(ray.origin - mount)) < OWN_RAY:
        along = float(np.linalg.norm(predicted - ray.origin))
    else:
        along = max(float(np.dot(predicted - ray.origin, u)), 0.0)
    return CueTrack(track.track_id, track.stamp, ray.origin + along * u, np.zeros(3), track.confirmed,
                    track.cue_camera, ray)


def cue_track_from_msg(msg) -> CueTrack:
    """A segame_msgs/FusedTrack as a CueTrack (duck-typed: this module imports no ROS); of kind RAY its ray,
    stamped at the ray's capture (last_update)."""
    if msg.kind == KIND_RAY:
        return CueTrack(int(msg.track_id), msg.last_update.sec + msg.last_update.nanosec * 1e-9, np.zeros(3),
                        np.zeros(3), bool(msg.confirmed), msg.cue_camera,
                        CueRay(np.array([msg.ray_origin.x, msg.ray_origin.y, msg.ray_origin.z]), float(msg.bearing),
                               float(msg.elevation)))
    return CueTrack(int(msg.track_id), msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                    np.array([msg.position.x, msg.position.y, msg.position.z]),
                    np.array([msg.velocity.x, msg.velocity.y, msg.velocity.z]), bool(msg.confirmed), msg.cue_camera)
