"""Sightings from every camera of one plan -> tracks of drones in 3-D (no ROS).

A sighting is a ray from the camera's mount (the plan's position for its camera_id). Each detector
track (camera, track_id) is linked to at most one fused track, so later sightings of it go straight
to that track's filter; a sighting without a link is associated afresh:
1. against every 3-D track at once (kalman.gate_angles): the best whose angle innovation passes the
   chi-square gate (2 dof) takes it; a camera joining a track so is a hand-over when it is new to it;
2. else against the single-camera (ray) tracks of the other cameras seen within `pair_window`: the
   two rays are triangulated (geometry.triangulate, the earlier ray's sigmas widened by the motion
   `max_speed` allows in between); a fit that passes the gate (1 dof), lies in front of both cameras
   within `max_range` and is no looser than `max_initial_sigma` promotes the ray track to 3-D;
3. else it starts (or, linked, updates) a ray track: a bearing and an elevation, range unknown.
A linked sighting that fails its track's gate `max_misses` times in a row is unlinked and associated
afresh. Sightings are filtered in capture-time order (`advance`), once no camera can still send an earlier
one (`cutoff`: each camera's sightings come in capture order, within its recent latency), waiting at least
`reorder_delay` and at most `max_reorder_delay`. A sighting that comes after its 3-D track has filtered later
ones (a camera later than that) is not lost: the track goes back to its state at the newest update before the
sighting's capture time and filters it and every later one again in capture order (`_refilter`: exactly what
filtering them in order would have given), as far back as `retrodiction_window`. A track that
no sighting updates for `lost_timeout` ends, as does a 3-D track whose position sigma exceeds
`max_position_sigma`; one that only one camera has updated for `single_camera_hold` becomes a ray
track again (that camera's last ray), to be promoted anew when another camera sees it. A cued track is coasted on
its prediction past `lost_timeout` while its gap is at most `coast_frames` of its cue camera's frame intervals (a
detector judging one frame a second misses two in a row often) and, if 3-D, while the gate of its predicted bearing
from that camera still fits in the camera's view (`_coasting`).
"""

from __future__ import annotations

import bisect
import heapq
import itertools
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from . import kalman
from .config import TrackerConfig
from .geometry import Ray, angle_jacobian, chi2_quantile, direction, triangulate
from .imm import ImmModel, ImmState
from .imm import update_angles as imm_update

RAY = 0
FUSED = 1
MAX_STEPS = 2000  # most updates a 3-D track keeps to filter again, whatever retrodiction_window holds
PREGATE = 4.0  # a track whose NIS linearised at its prediction exceeds the gate this many times is not tried
# [s] a camera's latency (its sightings' arrival less capture) is its detector's and link's, not the drone's:
# it is remembered this long across the gaps between its detections
LATENCY_MEMORY = 10.0
FRAME_MEMORY = 20  # a camera's frame interval is the median over its newest this many distinct capture times
FULL_VIEW = 2.0 * math.pi  # [rad] a camera whose view the plan does not give: no frame bounds its cued track
COUNTERS = ("received", "filtered", "other_plan", "unknown_camera", "invalid", "wrong_frame", "late", "future",
            "pending_full", "gate_miss", "unlinked", "track_cap", "started", "promoted", "joined", "handovers",
            "demoted", "ended", "refiltered")


@dataclass(frozen=True)
class Sighting:
    """One camera's ray to a drone at the frame's capture time `t` [s]."""

    t: float
    camera_id: str
    plan_id: str
    bearing: float  # [rad] map frame, CCW from +x
    elevation: float  # [rad]
    bearing_sigma: float  # [rad] 1-sigma
    elevation_sigma: float  # [rad] 1-sigma
    detector_track: int = 0  # the detector's track id (0 = untracked: never linked)

    def problem(self) -> str:
        """'' if the sighting can be used, else the field that is wrong."""
        for name in ("t", "bearing", "elevation", "bearing_sigma", "elevation_sigma"):
            if not math.isfinite(getattr(self, name)):
                return f"{name}: not finite"
        if abs(self.elevation) >= math.pi / 2:
            return f"elevation: {self.elevation!r} is not inside (-pi/2, pi/2)"
        for name in ("bearing_sigma", "elevation_sigma"):
            if not 0.0 < getattr(self, name) < 1.0:
                return f"{name}: {getattr(self, name)!r} is not inside (0, 1) rad"
        return ""


@dataclass(frozen=True)
class Step:
    """A 3-D track's state just after one update, and the sighting of that update (None: the triangulation that
    started the track, which cannot be filtered again)."""

    t: float  # [s]
    x: np.ndarray
    p: np.ndarray
    sighting: Sighting | None
    nis: float = math.nan
    modes: ImmState | None = None  # the IMM's two modes, (x, p) being their combined moments


@dataclass
class Track:
    track_id: int
    kind: int
    t: float  # [s] time of the state (its last update)
    created: float  # [s]
    x: np.ndarray | None = None  # FUSED: state (6,)
    p: np.ndarray | None = None  # FUSED: covariance (6, 6)
    ray: Ray | None = None  # RAY: the last ray
    ray_camera: str = ""  # RAY: its camera
    updates: int = 0
    seen: dict[str, float] = field(default_factory=dict)  # camera -> time of its last update [s]
    rays: dict[str, Ray] = field(default_factory=dict)  # camera -> its last ray
    confirmed: bool = False
    cue_camera: str = ""
    steps: list[Step] = field(default_factory=list)  # FUSED: its updates, oldest first, over retrodiction_window


@dataclass(frozen=True)
class TrackState:
    """A track as published, predicted to `t`."""

    track_id: int
    kind: int
    t: float
    confirmed: bool
    position: np.ndarray | None  # [m] FUSED
    velocity: np.ndarray | None  # [m/s] FUSED
    covariance: np.ndarray | None  # 6x6 FUSED
    ray: Ray | None  # RAY
    cameras: tuple[str, ...]
    cue_camera: str
    created: float
    last_update: float
    updates: int


@dataclass
class _Link:
    track_id: int
    misses: int = 0


class FusedTracker:
    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.cfg = config or TrackerConfig()
        self.plan_id: str | None = None
        self.mounts: dict[str, np.ndarray] = {}
        self.views: dict[str, float] = {}  # camera -> its full horizontal field of view [rad]
        self.tracks: dict[int, Track] = {}
        self.counts = dict.fromkeys(COUNTERS, 0)
        self.last_problem = ""
        self._links: dict[tuple[str, int], _Link] = {}
        # (capture time, camera, detector track, arrival): one order whatever the arrival order
        self._pending: list[tuple[float, str, int, int, Sighting]] = []
        self._order = itertools.count()
        self._ids = itertools.count(1)
        self._ended: list[int] = []
        self._horizon = -math.inf  # [s] sightings up to here are filtered
        self._newest: dict[str, float] = {}  # camera -> newest stamp queued [s]
        self._latency: dict[str, deque[tuple[float, float]]] = {}  # camera -> (when, came less stamp) [s] lately
        self._frames: dict[str, deque[float]] = {}  # camera -> its newest distinct capture times [s]
        self.nis_sum, self.nis_count = 0.0, 0  # over every update of a 3-D track (chi-square, 2 dof, if honest)
        self._gate2 = chi2_quantile(self.cfg.gate_probability, 2)
        self._gate1 = chi2_quantile(self.cfg.gate_probability, 1)
        self.imm = ImmModel((self.cfg.process_noise, self.cfg.manoeuvre_noise), self.cfg.quiet_time,
                            self.cfg.manoeuvre_time)

    # ---- input -------------------------------------------------------------------------------------
    def set_plan(self, plan_id: str, mounts: dict[str, np.ndarray], views: dict[str, float] | None = None) -> None:
        """The plan sightings must name, its camera mounts [m] and their full horizontal views [rad] (a cued track
        is coasted while its predicted bearing fits in its camera's view; none given: FULL_VIEW). A new plan ends
        every track."""
        if plan_id != self.plan_id:
            for tid in list(self.tracks):
                self._end(tid)
            self._links.clear()
            self._pending.clear()
        self.plan_id = plan_id
        self.mounts = {k: np.asarray(v, dtype=float).reshape(3) for k, v in mounts.items()}
        self.views = {k: float((views or {}).get(k, FULL_VIEW)) for k in self.mounts}

    def add(self, s: Sighting, now: float, frame_problem: str = "") -> str:
        """Queue one sighting: '' when queued, else the counter it was refused under (`last_problem` names
        the field). `frame_problem`: the caller found its frame is not the plan's (the core has no frames)."""
        self.counts["received"] += 1
        if frame_problem:
            return self._refuse("wrong_frame", frame_problem)
        problem = s.problem()
        if problem:
            return self._refuse("invalid", problem)
        if self.plan_id is None or s.plan_id != self.plan_id:
            return self._refuse("other_plan", f"plan_id: {s.plan_id!r} is not the current plan {self.plan_id!r}")
        if s.camera_id not in self.mounts:
            return self._refuse("unknown_camera", f"camera_id: {s.camera_id!r} has no mount in plan {self.plan_id}")
        if s.t > now + self.cfg.max_future:
            return self._refuse("future", f"header.stamp: {s.t - now:.3f} s ahead of this tracker's clock")
        if s.t <= self._horizon - self.cfg.lost_timeout:
            return self._refuse("late", f"header.stamp: {self._horizon - s.t:.3f} s older than the newest filtered")
        if len(self._pending) >= self.cfg.max_pending:
            return self._refuse("pending_full", "too many sightings waiting")
        heapq.heappush(self._pending, (s.t, s.camera_id, s.detector_track, next(self._order), s))
        self._newest[s.camera_id] = max(s.t, self._newest.get(s.camera_id, s.t))
        latency = self._latency.setdefault(s.camera_id, deque())
        latency.append((now, now - s.t))
        while latency[0][0] < now - LATENCY_MEMORY:
            latency.popleft()
        frames = self._frames.setdefault(s.camera_id, deque(maxlen=FRAME_MEMORY))
        if s.t not in frames:
            frames.append(s.t)
        return ""

    def frame_interval(self, camera: str) -> float:
        """[s] the median interval between `camera`'s newest distinct capture times (the frames its detector judged
        and found something in), 0 while fewer than two are known."""
        frames = self._frames.get(camera)
        if not frames or len(frames) < 2:
            return 0.0
        gaps = np.diff(np.sort(np.fromiter(frames, dtype=float)))
        return float(np.median(gaps))

    @property
    def pending(self) -> int:
        return len(self._pending)

    def _refuse(self, counter: str, problem: str) -> str:
        self.counts[counter] += 1
        self.last_problem = problem
        return counter

    @property
    def horizon(self) -> float:
        """[s] the newest capture time filtered (the tracks' states are as of here, published predicted to now)."""
        return self._horizon

    def cutoff(self, now: float) -> float:
        """[s] queued sightings stamped up to here can be filtered at `now`: none still to come from any camera
        is stamped earlier. A camera's sightings come in capture order, and lately came at most L after their
        capture (its latency, over LATENCY_MEMORY), so nothing earlier than the later of its newest stamp and
        now - L is to come from it. A camera 0.8 s behind another would otherwise find the track already past
        its rays, and lose every one as late. At least `reorder_delay` ago, never more than
        `max_reorder_delay` ago."""
        cfg = self.cfg
        cutoff = now - cfg.reorder_delay
        for camera, latency in self._latency.items():
            if latency and latency[-1][0] >= now - LATENCY_MEMORY:
                cutoff = min(cutoff, max(self._newest[camera], now - max(lag for _, lag in latency)))
        return max(cutoff, now - cfg.max_reorder_delay)

    def advance(self, now: float) -> None:
        """Filter every queued sighting up to `cutoff(now)`, in time order, then end lost tracks."""
        cutoff = self.cutoff(now)
        while self._pending and self._pending[0][0] <= cutoff:
            s = heapq.heappop(self._pending)[-1]
            self._horizon = max(self._horizon, s.t)
            self._filter(s)
        self._horizon = max(self._horizon, cutoff)
        self._end_lost()
        self._assign_cues()

    # ---- one sighting --------------------------------------------------------------------------------
    def _filter(self, s: Sighting) -> None:
        origin = self.mounts[s.camera_id]
        z = np.array([s.bearing, s.elevation])
        r = np.diag([s.bearing_sigma ** 2, s.elevation_sigma ** 2])
        key = (s.camera_id, s.detector_track)
        link = self._links.get(key) if s.detector_track else None
        track = self.tracks.get(link.track_id) if link else None
        if link and track is None:
            del self._links[key]
            link = None
        if track is not None and track.kind == FUSED:
            update = self._update(track, s, origin, z, r)
            if update is None:  # captured before the track's first state: nothing to filter it against
                self.counts["late"] += 1
                return
            self.counts["filtered"] += 1
            if update[1] <= self._gate2:
                self._commit(track, s, *update)
                link.misses = 0
                return
            self.counts["gate_miss"] += 1
            link.misses += 1
            if link.misses < self.cfg.max_misses:
                return
            self.counts["unlinked"] += 1
            del self._links[key]
            track = None
        elif track is not None and s.t < track.t:  # a ray track holds its camera's newest ray only
            self.counts["late"] += 1
            return
        else:
            self.counts["filtered"] += 1
        ray = Ray(origin, s.bearing, s.elevation, s.bearing_sigma, s.elevation_sigma)
        joined = self._gate_fused(s, origin, z, r)
        if joined is not None:
            target, steps, nis = joined
            if track is not None:  # this camera's ray track turns out to be a 3-D track's drone
                self._end(track.track_id)
            self.counts["joined"] += 1
            if s.camera_id not in self._contributing(target, s.t):
                self.counts["handovers"] += 1
            self._commit(target, s, steps, nis)
            self._link(key, target.track_id)
            return
        if self._promote(s, ray, track, key):
            return
        if track is None:
            if len(self.tracks) >= self.cfg.max_tracks:
                self.counts["track_cap"] += 1
                return
            track = Track(next(self._ids), RAY, s.t, s.t)
            self.tracks[track.track_id] = track
            self.counts["started"] += 1
            self._link(key, track.track_id)
        track.ray, track.ray_camera, track.t = ray, s.camera_id, s.t
        track.updates += 1
        track.seen[s.camera_id] = s.t
        track.rays[s.camera_id] = ray

    def _link(self, key: tuple[str, int], track_id: int) -> None:
        if key[1]:
            self._links[key] = _Link(track_id)

    def _update(self, track: Track, s: Sighting, origin: np.ndarray, z: np.ndarray,
                r: np.ndarray) -> tuple[list[Step], float] | None:
        """The track's updates with `s` filtered at its capture time, and its NIS there (chi-square, 2 dof, for the
        track's drone); None when `s` was captured before the track's first state. A sighting older than the
        track's newest update is filtered from the state just before it, and the later updates after it again
        (`_refilter`), so that the order sightings come in does not change the track."""
        k = bisect.bisect_right([step.t for step in track.steps], s.t) - 1
        if k < 0:
            return None
        step = self._step(track.steps[k], s, origin, z, r)
        return self._refilter(track.steps[:k + 1] + [step], track.steps[k + 1:]), step.nis

    def _step(self, last: Step, s: Sighting, origin: np.ndarray, z: np.ndarray, r: np.ndarray) -> Step:
        """The IMM's update after `last` with `s`; its NIS is that of the combined (published) estimate's
        prediction, updated the same way as each mode (iterated where it moves far)."""
        dt = s.t - last.t
        modes = imm_update(self.imm, last.modes, dt, origin, z, r)
        x_pred, p_pred = kalman.predict(last.x, last.p, dt, float(self.imm.effective_noise(last.modes.mu, dt)))
        nis = kalman.update_angles(x_pred, p_pred, origin, z, r)[2]
        x, p = modes.combined()
        return Step(s.t, x, p, s, nis, modes)

    def _noise(self, track: Track, dt: float | np.ndarray) -> np.ndarray:
        """q of `track`'s combined estimate predicted by dt from its newest update (imm.effective_noise)."""
        return self.imm.effective_noise(track.steps[-1].modes.mu, dt)

    def _refilter(self, steps: list[Step], later: list[Step]) -> list[Step]:
        """`steps` continued with the sightings of `later` filtered again, in their capture order."""
        if later:
            self.counts["refiltered"] += 1
        for step in later:
            m = step.sighting
            steps.append(self._step(steps[-1], m, self.mounts[m.camera_id], np.array([m.bearing, m.elevation]),
                                    np.diag([m.bearing_sigma ** 2, m.elevation_sigma ** 2])))
        return steps

    def _commit(self, track: Track, s: Sighting, steps: list[Step], nis: float) -> None:
        """`s` taken into `track`: its updates are now `steps` (kept over `retrodiction_window`)."""
        newest = steps[-1]
        keep = bisect.bisect_left([step.t for step in steps], newest.t - self.cfg.retrodiction_window)
        track.steps = steps[max(keep - 1, 0, len(steps) - MAX_STEPS):]
        track.x, track.p, track.t = newest.x, newest.p, newest.t
        self.nis_sum += nis
        self.nis_count += 1
        self._count_update(track, s)

    def _start_fused(self, track: Track, s: Sighting, x: np.ndarray, p: np.ndarray) -> None:
        """`track` made 3-D by the triangulation (x, p) of `s` with another camera's ray."""
        track.kind, track.ray, track.ray_camera = FUSED, None, ""
        track.steps = [Step(s.t, x, p, None, modes=ImmState.start(x, p, self.imm.stationary()))]
        track.x, track.p, track.t = x, p, s.t
        self._count_update(track, s)

    def _count_update(self, track: Track, s: Sighting) -> None:
        track.updates += 1
        if s.t >= track.seen.get(s.camera_id, -math.inf):
            track.seen[s.camera_id] = s.t
            track.rays[s.camera_id] = Ray(self.mounts[s.camera_id], s.bearing, s.elevation, s.bearing_sigma,
                                          s.elevation_sigma)
        if not track.confirmed and track.updates >= self.cfg.confirm_updates and len(track.seen) >= 2:
            track.confirmed = True

    def _gate_fused(self, s: Sighting, origin: np.ndarray, z: np.ndarray,
                    r: np.ndarray) -> tuple[Track, list[Step], float] | None:
        """The 3-D track this sighting fits best, with its updates and the sighting's NIS, or None. All tracks
        are tested at once, linearised at their states just before the sighting's capture; those within PREGATE
        times the gate are then updated one by one (iterated), nearest first, and the first whose final NIS passes
        the gate takes it."""
        fused, bases = [], []
        for track in self.tracks.values():
            k = bisect.bisect_right([step.t for step in track.steps], s.t) - 1 if track.kind == FUSED else -1
            if k >= 0:
                fused.append(track)
                bases.append(track.steps[k])
        if not fused:
            return None
        dts = np.array([s.t - b.t for b in bases])
        q = self.imm.effective_noise(np.array([b.modes.mu for b in bases]), dts)
        nis = kalman.gate_angles(np.array([b.x for b in bases]), np.array([b.p for b in bases]), dts, q, origin, z, r)
        tried = False
        for j in np.argsort(nis):
            if nis[j] > PREGATE * self._gate2:
                break
            tried = True
            track = fused[int(j)]
            steps, final = self._update(track, s, origin, z, r)
            if final <= self._gate2:
                return track, steps, final
        if tried:  # near a 3-D track but outside its gate: a false blob beside the drone, or another drone
            self.counts["gate_miss"] += 1
        return None

    def _promote(self, s: Sighting, ray: Ray, own: Track | None, key: tuple[str, int]) -> bool:
        """Triangulate with another camera's ray track; on success that track becomes 3-D."""
        cfg = self.cfg
        partners = [t for t in self.tracks.values() if t.kind == RAY and t.ray_camera != s.camera_id
                    and abs(s.t - t.t) <= cfg.pair_window]
        if not partners:
            return False
        ranges, miss = _ray_ranges(ray, [t.ray for t in partners])
        # a pair whose lines pass further apart than the gate's sigmas at those ranges (and the motion in
        # between) allow is not triangulated: the cheap test, for every candidate at once
        spread = np.hypot(max(ray.bearing_sigma, ray.elevation_sigma) * ranges[:, 0],
                          np.array([max(t.ray.bearing_sigma, t.ray.elevation_sigma) for t in partners]) * ranges[:, 1])
        allowed = math.sqrt(self._gate1) * spread + cfg.max_speed * np.abs(s.t - np.array([t.t for t in partners]))
        best: tuple[float, Track, object] | None = None
        for j, track in enumerate(partners):
            r_own, r_other = ranges[j]
            if not (0.0 < r_own <= cfg.max_range and 0.0 < r_other <= cfg.max_range) or miss[j] > allowed[j]:
                continue
            fit = triangulate([ray, _widened(track.ray, r_other, cfg.max_speed * abs(s.t - track.t))])
            if fit is None or fit.chi2 > self._gate1 or np.any(fit.ranges <= 0.0) \
                    or np.any(fit.ranges > cfg.max_range) \
                    or math.sqrt(float(np.max(np.linalg.eigvalsh(fit.covariance)))) > cfg.max_initial_sigma:
                continue
            if best is None or fit.chi2 < best[0]:
                best = (fit.chi2, track, fit)
        if best is None:
            return False
        _, partner, fit = best
        if own is not None and own.track_id != partner.track_id:  # one drone, one id: the one it was first seen
            partner = self._merge(own, partner)                   # under (a camera's rays can come in late)
        x = np.concatenate((fit.position, np.zeros(3)))
        p = np.zeros((6, 6))
        p[0:3, 0:3] = fit.covariance
        p[3:6, 3:6] = cfg.initial_speed_sigma ** 2 * np.eye(3)
        self._start_fused(partner, s, x, p)
        self._link(key, partner.track_id)
        self.counts["promoted"] += 1
        return True

    def _merge(self, a: Track, b: Track) -> Track:
        """The older of two ray tracks of one drone, holding both's cameras and links; the other ends."""
        keep, gone = (a, b) if (a.created, a.track_id) <= (b.created, b.track_id) else (b, a)
        for camera, seen in gone.seen.items():
            if seen >= keep.seen.get(camera, -math.inf):
                keep.seen[camera], keep.rays[camera] = seen, gone.rays[camera]
        keep.updates += gone.updates
        for link in self._links.values():
            if link.track_id == gone.track_id:
                link.track_id = keep.track_id
        self._end(gone.track_id)
        return keep

    # ---- lifetime, cues, output ----------------------------------------------------------------------
    def _contributing(self, track: Track, t: float, within: float | None = None) -> tuple[str, ...]:
        """Cameras that updated `track` within `within` (lost_timeout) before `t`."""
        limit = self.cfg.lost_timeout if within is None else within
        return tuple(sorted(c for c, seen in track.seen.items() if t - seen <= limit))

    def _end(self, track_id: int) -> None:
        if self.tracks.pop(track_id, None) is not None:
            self._ended.append(track_id)
            self.counts["ended"] += 1

    def _cue_window(self, camera: str) -> float:
        """[s] how long a track cued to `camera` may go without a sighting: `coast_frames` of its frame interval,
        never less than `lost_timeout`."""
        return max(self.cfg.lost_timeout, self.cfg.coast_frames * self.frame_interval(camera))

    def _coasting(self, track: Track, gap: float) -> bool:
        """Whether a cued `track` unseen for `gap` [s] is kept on its prediction: the gap is within its cue camera's
        `_cue_window`, and (3-D) the gate of its predicted bearing from that camera is within half the camera's
        view, so that the camera pointed at the prediction still has the drone in frame."""
        camera = track.cue_camera
        if not camera or camera not in self.mounts or gap > self._cue_window(camera):
            return False
        if track.kind != FUSED:
            return True
        q = self._noise(track, gap)
        position = track.x[0:3] + gap * track.x[3:6]
        bearing_row = angle_jacobian(position[None, :], self.mounts[camera])[0][0]
        variance = float(bearing_row @ kalman.position_covariance(track.p, gap, q) @ bearing_row)
        return math.sqrt(self._gate2 * variance) <= 0.5 * self.views[camera]

    def _end_lost(self) -> None:
        limit = self.cfg.max_position_sigma ** 2
        for tid, track in list(self.tracks.items()):
            gap = self._horizon - track.t
            lost = gap > self.cfg.lost_timeout and not self._coasting(track, gap)
            if not lost and track.kind == FUSED:
                p = kalman.position_covariance(track.p, gap, self._noise(track, gap))
                lost = float(np.trace(p)) > limit and float(np.max(np.linalg.eigvalsh(p))) > limit
            if lost:
                self._end(tid)
            elif track.kind == FUSED and len(self._contributing(track, track.t, self.cfg.single_camera_hold)) < 2:
                # its newest updates, over single_camera_hold, are one camera's alone (a track no camera updates
                # is coasting on its prediction: nothing walks its range)
                camera = max(track.seen, key=track.seen.get)
                track.kind, track.ray, track.ray_camera, track.x, track.p = RAY, track.rays[camera], camera, None, None
                track.steps = []
                track.seen = {camera: track.seen[camera]}
                self.counts["demoted"] += 1
        live = set(self.tracks)
        self._links = {k: v for k, v in self._links.items() if v.track_id in live}

    def _assign_cues(self) -> None:
        """The cue policy (docs/tracker.md): a confirmed 3-D track is given the nearest camera that sees
        it, while fewer than `cue_cameras` cameras cue; a camera keeps its cue while it still sees it (within its
        `_cue_window`: the frames its detector may miss in a row)."""
        busy = set()
        for track in self.tracks.values():
            camera = track.cue_camera
            if camera and camera in self._contributing(track, self._horizon, self._cue_window(camera)):
                busy.add(camera)
            else:
                track.cue_camera = ""
        for track in sorted(self.tracks.values(), key=lambda t: t.created):
            if len(busy) >= self.cfg.cue_cameras:
                return
            if track.kind != FUSED or not track.confirmed or track.cue_camera:
                continue
            free = [c for c in self._contributing(track, self._horizon) if c not in busy]
            if free:
                track.cue_camera = min(free, key=lambda c: (float(np.linalg.norm(track.x[0:3] - self.mounts[c])), c))
                busy.add(track.cue_camera)

    def snapshot(self, now: float) -> tuple[list[TrackState], list[int]]:
        """Every live track predicted to `now`, and the ids of those ended since the last snapshot."""
        out = []
        for track in sorted(self.tracks.values(), key=lambda t: t.track_id):
            pos = vel = cov = None
            if track.kind == FUSED:
                dt = max(0.0, now - track.t)
                x, cov = kalman.predict(track.x, track.p, dt, float(self._noise(track, dt)))
                pos, vel = x[0:3], x[3:6]
            out.append(TrackState(track.track_id, track.kind, now, track.confirmed, pos, vel, cov, track.ray,
                                  self._contributing(track, self._horizon), track.cue_camera, track.created,
                                  track.t, track.updates))
        ended, self._ended = self._ended, []
        return out, ended


def _ray_ranges(ray: Ray, others: list[Ray]) -> tuple[np.ndarray, np.ndarray]:
    """Distances along `ray` and along each of `others` to their lines' closest approach (n, 2) [m], and
    how far apart the lines pass there (n,) [m], all at once. Parallel lines get -1 (never paired)."""
    u = direction(ray.bearing, ray.elevation)
    v = np.array([direction(o.bearing, o.elevation) for o in others])
    w = ray.origin[None, :] - np.array([o.origin for o in others])
    b = v @ u
    d = w @ u
    e = np.einsum("ni,ni->n", v, w)
    denom = 1.0 - b * b
    ok = denom > 1e-9
    safe = np.where(ok, denom, 1.0)
    s = np.where(ok, (b * e - d) / safe, -1.0)
    t = np.where(ok, (e - b * d) / safe, -1.0)
    gap = w + s[:, None] * u[None, :] - t[:, None] * v
    return np.stack((s, t), axis=1), np.linalg.norm(gap, axis=1)


def _widened(ray: Ray, distance: float, motion: float) -> Ray:
    """`ray` with its sigmas widened by `motion` [m] of the drone at `distance` [m] from its camera."""
    extra = motion / max(distance, 1e-3)
    horizontal = max(math.cos(ray.elevation), 1e-3)
    return Ray(ray.origin, ray.bearing, ray.elevation, math.hypot(ray.bearing_sigma, extra / horizontal),
               math.hypot(ray.elevation_sigma, extra))
