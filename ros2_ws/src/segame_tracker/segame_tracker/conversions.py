"""segame_msgs <-> the tracker core's dataclasses."""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point, Vector3
from segame_common.time_conversions import seconds_from_time, time_from_seconds
from segame_msgs.msg import FusedTrack, FusedTrackArray, SensorMountArray, SensorSpec
from segame_msgs.msg import Sighting as SightingMsg
from std_msgs.msg import Header

from .tracker import FULL_VIEW, FUSED, Sighting, TrackState


def sighting_from_msg(msg: SightingMsg) -> Sighting:
    return Sighting(seconds_from_time(msg.header.stamp), msg.camera_id, msg.plan_id, msg.bearing, msg.elevation,
                    msg.bearing_stddev, msg.elevation_stddev, int(msg.track_id))


def mounts_from_plan(msg: SensorMountArray) -> dict[str, np.ndarray]:
    """Every mount's position [m]; ValueError naming the first that is not finite or repeats an id."""
    mounts: dict[str, np.ndarray] = {}
    for i, m in enumerate(msg.mounts):
        p = (m.position.x, m.position.y, m.position.z)
        if not all(math.isfinite(v) for v in p):
            raise ValueError(f"mounts[{i}].position: not finite {p}")
        if m.sensor_id in mounts:
            raise ValueError(f"mounts[{i}].sensor_id: {m.sensor_id!r} repeats")
        mounts[m.sensor_id] = np.array(p, dtype=float)
    return mounts


def views_from_plan(msg: SensorMountArray) -> dict[str, float]:
    """Every mount's full horizontal view [rad]: FULL_VIEW for an omni sensor and for a spec that states none (fov 0,
    the message's default); ValueError naming the first directional one whose `spec.fov` is not inside [0, 2 pi]."""
    views: dict[str, float] = {}
    for i, m in enumerate(msg.mounts):
        if m.spec.kind == SensorSpec.KIND_OMNI or m.spec.fov == 0.0:
            views[m.sensor_id] = FULL_VIEW
            continue
        if not (math.isfinite(m.spec.fov) and 0.0 < m.spec.fov <= FULL_VIEW):
            raise ValueError(f"mounts[{i}].spec.fov: {m.spec.fov!r} is not inside (0, 2 pi]")
        views[m.sensor_id] = float(m.spec.fov)
    return views


def track_to_msg(state: TrackState, header: Header, plan_id: str) -> FusedTrack:
    msg = FusedTrack(header=header, track_id=state.track_id, plan_id=plan_id, confirmed=state.confirmed,
                     cameras=list(state.cameras), cue_camera=state.cue_camera,
                     first_seen=time_from_seconds(state.created), last_update=time_from_seconds(state.last_update),
                     updates=state.updates)
    if state.kind == FUSED:
        msg.kind = FusedTrack.KIND_FUSED
        msg.position = Point(x=float(state.position[0]), y=float(state.position[1]), z=float(state.position[2]))
        msg.velocity = Vector3(x=float(state.velocity[0]), y=float(state.velocity[1]), z=float(state.velocity[2]))
        msg.covariance = [float(v) for v in state.covariance.reshape(-1)]
    else:
        ray = state.ray
        msg.kind = FusedTrack.KIND_RAY
        msg.ray_origin = Point(x=float(ray.origin[0]), y=float(ray.origin[1]), z=float(ray.origin[2]))
        msg.bearing, msg.bearing_stddev = float(ray.bearing), float(ray.bearing_sigma)
        msg.elevation, msg.elevation_stddev = float(ray.elevation), float(ray.elevation_sigma)
    return msg


def tracks_message(states: list[TrackState], ended: list[int], header: Header, plan_id: str) -> FusedTrackArray:
    return FusedTrackArray(header=header, plan_id=plan_id, tracks=[track_to_msg(s, header, plan_id) for s in states],
                           ended=[int(e) for e in ended])
