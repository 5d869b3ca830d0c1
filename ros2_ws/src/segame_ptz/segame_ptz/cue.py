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
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from segame_common.settings import check_settings, setting

OFF = "off"
ON_CONFIRM = "on_confirm"
MODES = (OFF, ON_CONFIRM)


@dataclass(frozen=True)
class CueConfig:
    """The node declares `cue_<field>` parameters from these fields (their defaults, descriptions, ranges)."""

    mode: str = setting(OFF, "cue-to-track: off | on_confirm (docs/tracker.md)")
    max_time: float = setting(15.0, "longest cue [s]", 0.5, 3600.0)
    track_timeout: float = setting(1.0, "a cue ends when its track goes unheard this long [s]", 0.1, 60.0)
    rest_time: float = setting(0.0, "least time between two cues [s]; 0 = one sweep period", 0.0, 3600.0)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"cue_mode: {self.mode!r} is not one of {', '.join(MODES)}")
        try:
            check_settings(self)
        except ValueError as exc:
            raise ValueError(f"cue_{exc}") from None


@dataclass(frozen=True)
class CueTrack:
    """What a cue needs of one fused track (segame_msgs/FusedTrack of kind FUSED)."""

    track_id: int
    stamp: float  # [s] the instant position and velocity hold at
    position: np.ndarray  # [m] map frame
    velocity: np.ndarray  # [m/s]
    confirmed: bool
    cue_camera: str


class Cue:
    def __init__(self, camera_id: str, config: CueConfig, log: Callable[[str], None] = lambda _: None) -> None:
        self.camera_id = camera_id
        self.cfg = config
        self.mount: np.ndarray | None = None
        self.active: CueTrack | None = None
        self.started = self.last_heard = -math.inf
        self.rest_until = -math.inf
        self.cued: set[int] = set()  # track ids already cued: each once
        self.count = 0
        self.refused = 0
        self.last_end = ""
        self._log = log
        self._lock = threading.Lock()  # tracks arrive on the node's subscription, the driver ticks on a timer

    def set_mount(self, position) -> None:
        self.mount = np.asarray(position, dtype=float).reshape(3)

    def offer(self, track: CueTrack, now: float) -> None:
        """A track from /segame/tracks: refreshes the cue's track, or starts a cue on it."""
        with self._lock:
            self._offer(track, now)

    def _offer(self, track: CueTrack, now: float) -> None:
        if not (math.isfinite(track.stamp) and np.all(np.isfinite(track.position))
                and np.all(np.isfinite(track.velocity))):
            self.refused += 1  # a track that cannot be pointed at: the camera keeps what it does
            return
        if self.active is not None and track.track_id == self.active.track_id:
            self.active, self.last_heard = track, now
            return
        if (self.cfg.mode == ON_CONFIRM and self.active is None and self.mount is not None and track.confirmed
                and track.cue_camera == self.camera_id and track.track_id not in self.cued
                and now >= self.rest_until):
            self.active, self.started, self.last_heard = track, now, now
            self.cued.add(track.track_id)
            self.count += 1
            self._log(f"cue on track {track.track_id} for at most {self.cfg.max_time:.1f} s")

    def track_ended(self, track_id: int, now: float, period: float) -> None:
        with self._lock:
            if self.active is not None and self.active.track_id == track_id:
                self._end(now, period, "the track ended")

    def reference(self, now: float, period: float) -> Callable[[np.ndarray], np.ndarray] | None:
        """The map-frame angle the camera should hold over time while a cue lasts, else None (the schedule)."""
        with self._lock:
            if self.active is None:
                return None
            if now - self.started >= self.cfg.max_time:
                self._end(now, period, f"its {self.cfg.max_time:.1f} s are up")
            elif now - self.last_heard > self.cfg.track_timeout:
                self._end(now, period, f"the track went unheard for {self.cfg.track_timeout:.1f} s")
            elif self.active.cue_camera not in ("", self.camera_id):  # the tracker holds cue_cameras at once
                self._end(now, period, f"the tracker gave the cue to {self.active.cue_camera}")
            if self.active is None:
                return None
            track, mount = self.active, self.mount
        return lambda t: bearing(track, mount, t)

    def _end(self, now: float, period: float, why: str) -> None:
        self._log(f"cue on track {self.active.track_id} ends after {now - self.started:.1f} s ({why}); back to "
                  f"the schedule")
        self.last_end = why
        self.active = None
        self.rest_until = now + (self.cfg.rest_time or period)


def bearing(track: CueTrack, mount: np.ndarray, t) -> np.ndarray:
    """Bearing [rad] from `mount` of the track's constant-velocity prediction at times `t`."""
    dt = np.asarray(t, dtype=float) - track.stamp
    p = track.position[None, :] + np.atleast_1d(dt)[:, None] * track.velocity[None, :]
    return np.arctan2(p[:, 1] - mount[1], p[:, 0] - mount[0]).reshape(np.shape(dt))


def cue_track_from_msg(msg) -> CueTrack:
    """A segame_msgs/FusedTrack of kind FUSED as a CueTrack (duck-typed: this module imports no ROS)."""
    return CueTrack(int(msg.track_id), msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                    np.array([msg.position.x, msg.position.y, msg.position.z]),
                    np.array([msg.velocity.x, msg.velocity.y, msg.velocity.z]), bool(msg.confirmed), msg.cue_camera)
