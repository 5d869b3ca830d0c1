"""segame_msgs -> the viewer core's views (scene.py); the only module of the core's callers that knows
both the messages and the views."""

from __future__ import annotations

import math

from segame_msgs.msg import AttackerPath, FusedTrack, FusedTrackArray, SensorMountArray, SensorSpec, Sighting

from .scene import MountView, RayView, TrackView


def mounts_from_plan(msg: SensorMountArray) -> list[MountView]:
    views = []
    for i, m in enumerate(msg.mounts):
        p, spec, sched = m.position, m.spec, m.schedule
        values = (p.x, p.y, p.z, spec.fov, spec.range, sched.psi0, sched.half_sweep)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"mounts[{i}] ({m.sensor_id!r}): a position, fov, range or schedule value is not finite")
        views.append(MountView(m.sensor_id, (p.x, p.y, p.z), spec.kind == SensorSpec.KIND_DIRECTIONAL, spec.fov,
                               spec.range, sched.psi0, sched.half_sweep))
    return views


def waypoints_from_path(msg: AttackerPath) -> list[tuple[float, float, float]]:
    points = [(w.x, w.y, w.z) for w in msg.waypoints]
    bad = next((i for i, w in enumerate(points) if not all(map(math.isfinite, w))), None)
    if bad is not None:
        raise ValueError(f"waypoints[{bad}]: not finite")
    return points


def ray_from_sighting(s: Sighting) -> RayView:
    o = s.ray_origin
    if not all(map(math.isfinite, (o.x, o.y, o.z, s.bearing, s.elevation))):
        raise ValueError(f"sighting of {s.camera_id!r}: ray_origin, bearing or elevation is not finite")
    return RayView(s.camera_id, (o.x, o.y, o.z), s.bearing, s.elevation)


def _track(t: FusedTrack) -> TrackView:
    p = t.position
    cov = tuple(tuple(t.covariance[6 * r + c] for c in range(3)) for r in range(3))
    ray = None
    if t.kind == FusedTrack.KIND_RAY:
        o = t.ray_origin
        ray = RayView(t.cameras[0] if t.cameras else "", (o.x, o.y, o.z), t.bearing, t.elevation)
    return TrackView(t.track_id, t.kind == FusedTrack.KIND_FUSED, (p.x, p.y, p.z), cov, ray)


def tracks_from_msg(msg: FusedTrackArray) -> list[TrackView]:
    views = []
    for i, t in enumerate(msg.tracks):
        view = _track(t)
        numbers = (*view.position, *sum(view.position_covariance, ())) if view.fused else \
            (*view.ray.origin, view.ray.bearing, view.ray.elevation)
        if not all(map(math.isfinite, numbers)):
            raise ValueError(f"tracks[{i}] (track {t.track_id}): position, covariance or ray is not finite")
        views.append(view)
    return views
