"""Conversions between the solver's dataclasses and segame_msgs / nav_msgs / visualization_msgs."""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from nav_msgs.msg import Path
from segame_common.pan_schedule import pan_angle
from segame_common.time_conversions import time_from_seconds
from segame_msgs.msg import AttackerPath, PanSchedule, SensorMount, SensorMountArray, SensorSpec, SolutionSummary
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from .model import alpha_from_range, sigmoid_sharpness
from .records import CONVERGED, LIMIT_CYCLE, MAX_ROUNDS, SOLVER_FAILED, GameSolution
from .site import Site

STATUS_CODES = {CONVERGED: SolutionSummary.STATUS_CONVERGED, LIMIT_CYCLE: SolutionSummary.STATUS_LIMIT_CYCLE,
                MAX_ROUNDS: SolutionSummary.STATUS_MAX_ROUNDS, SOLVER_FAILED: SolutionSummary.STATUS_SOLVER_FAILED}


def _yaw_quaternion(yaw: float) -> Quaternion:
    return Quaternion(z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def mounts_message(site: Site, positions: np.ndarray, epoch: float, header: Header, plan_id: str) -> SensorMountArray:
    """Mounts with pan schedules phased from `epoch` [s, UTC]."""
    m = site.model
    mounts = []
    for j, s in enumerate(site.sensors):
        spec = SensorSpec(
            kind=SensorSpec.KIND_DIRECTIONAL if s.directional else SensorSpec.KIND_OMNI, fov=s.fov, range=s.range,
            decay_at_range=m.decay_at_range, alpha=alpha_from_range(s.range, m.decay_at_range), sigma=m.sigma,
            peak_detection=m.peak_detection,
            fov_sharpness=sigmoid_sharpness(s.fov, m.fov_sharpness) if s.directional else 0.0)
        sched = PanSchedule(psi0=s.psi0, half_sweep=s.half_sweep, period=s.period, epoch=time_from_seconds(epoch))
        mounts.append(SensorMount(sensor_id=s.id, building_id=s.building,
                                  position=Point(x=float(positions[j, 0]), y=float(positions[j, 1]),
                                                 z=float(s.mount_height)),
                                  spec=spec, schedule=sched))
    return SensorMountArray(header=header, plan_id=plan_id, site_hash=site.site_hash, mounts=mounts)


def attacker_path_message(sol: GameSolution, epoch: float, header: Header, plan_id: str) -> AttackerPath:
    m = sol.site.mission
    return AttackerPath(
        header=header, plan_id=plan_id, site_hash=sol.site.site_hash,
        launch_time=time_from_seconds(epoch + m.launch_offset),
        waypoints=[Point(x=float(x), y=float(y)) for x, y in sol.path],
        times=[float(t) for t in m.dt * np.arange(m.steps + 1)],
        max_speed=m.max_speed, detection_probability=sol.detection_probability, cumulative_hazard=sol.hazard)


def nav_path_message(sol: GameSolution, epoch: float, header: Header) -> Path:
    m = sol.site.mission
    poses = []
    for k, (x, y) in enumerate(sol.path):
        nxt = sol.path[min(k + 1, len(sol.path) - 1)]
        yaw = math.atan2(nxt[1] - y, nxt[0] - x) if k + 1 < len(sol.path) else 0.0
        stamp = time_from_seconds(epoch + m.launch_offset + k * m.dt)
        poses.append(PoseStamped(header=Header(stamp=stamp, frame_id=header.frame_id),
                                 pose=Pose(position=Point(x=float(x), y=float(y)), orientation=_yaw_quaternion(yaw))))
    return Path(header=header, poses=poses)


def summary_message(sol: GameSolution, header: Header, plan_id: str) -> SolutionSummary:
    g = sol.global_detection_probability
    return SolutionSummary(
        header=header, plan_id=plan_id, site_hash=sol.site.site_hash, status=STATUS_CODES[sol.status],
        status_text=sol.status_text, detection_probability=sol.detection_probability, cumulative_hazard=sol.hazard,
        attacker_residual=sol.attacker_residual, defender_residual=sol.defender_residual, rounds=sol.rounds,
        reinitializations=sol.reinitializations, solve_time=sol.solve_seconds,
        global_attacker_detection_probability=-1.0 if g is None else g,
        exploitability=0.0 if g is None else sol.exploitability)


def markers_message(sol: GameSolution, epoch: float, header: Header, now: float) -> MarkerArray:
    """Buildings (line strips), FOV wedges at `now` (triangle fans as line strips), the path."""
    site = sol.site
    out = MarkerArray()
    out.markers.append(Marker(header=header, ns="segame", id=0, action=Marker.DELETEALL))
    mid = 1
    grey = ColorRGBA(r=0.5, g=0.5, b=0.5, a=1.0)
    for b in site.buildings:
        pts = [Point(x=float(x), y=float(y)) for x, y in [*b.vertices, b.vertices[0]]]
        out.markers.append(Marker(header=header, ns="buildings", id=mid, type=Marker.LINE_STRIP, action=Marker.ADD,
                                  points=pts, color=grey, pose=Pose(orientation=Quaternion(w=1.0)),
                                  scale=_scale(0.4)))
        mid += 1
    for j, s in enumerate(site.sensors):
        x, y = sol.positions[j]
        color = ColorRGBA(r=0.1, g=0.4, b=1.0, a=0.8) if s.directional else ColorRGBA(r=1.0, g=0.6, b=0.0, a=0.8)
        if s.directional:
            psi = float(pan_angle(now - epoch, s.psi0, s.half_sweep, s.period))
            angles = np.linspace(psi - s.fov / 2, psi + s.fov / 2, 12)
        else:
            angles = np.linspace(0.0, 2 * math.pi, 36)
        arc = [Point(x=float(x + s.range * math.cos(a)), y=float(y + s.range * math.sin(a))) for a in angles]
        apex = Point(x=float(x), y=float(y))
        pts = [apex, *arc, apex] if s.directional else [*arc, arc[0]]
        out.markers.append(Marker(header=header, ns="fov", id=mid, type=Marker.LINE_STRIP, action=Marker.ADD,
                                  points=pts, color=color, pose=Pose(orientation=Quaternion(w=1.0)),
                                  scale=_scale(0.25), lifetime=Duration(sec=0)))
        mid += 1
    out.markers.append(Marker(header=header, ns="attacker", id=mid, type=Marker.LINE_STRIP, action=Marker.ADD,
                              points=[Point(x=float(x), y=float(y)) for x, y in sol.path],
                              color=ColorRGBA(r=1.0, g=0.0, b=0.0, a=1.0), pose=Pose(orientation=Quaternion(w=1.0)),
                              scale=_scale(0.5)))
    return out


def _scale(width: float):
    from geometry_msgs.msg import Vector3

    return Vector3(x=width, y=width, z=width)


MAP_SLACK = 0.01  # [m] a solved path may touch the map's edge within IPOPT's tolerance


def positions_from_mounts(site: Site, mounts: list[SensorMount]) -> np.ndarray:
    """Sensor positions (M, 2) in the site's sensor order; ValueError names the bad mount."""
    by_id: dict[str, SensorMount] = {}
    known = {s.id for s in site.sensors}
    for i, m in enumerate(mounts):
        if m.sensor_id not in known:
            raise ValueError(f"mounts[{i}].sensor_id: unknown sensor {m.sensor_id[:64]!r}")
        if m.sensor_id in by_id:
            raise ValueError(f"mounts[{i}].sensor_id: {m.sensor_id!r} is given twice")
        by_id[m.sensor_id] = m
    missing = [s.id for s in site.sensors if s.id not in by_id]
    if missing:
        raise ValueError(f"mounts: no mount for sensors {missing}")
    pos = np.array([[by_id[s.id].position.x, by_id[s.id].position.y] for s in site.sensors])
    for j, s in enumerate(site.sensors):
        i = mounts.index(by_id[s.id])
        if not np.all(np.isfinite(pos[j])):
            raise ValueError(f"mounts[{i}].position: must be finite")
        gap = abs(float(site.building(s.building).signed_distance(pos[j])))
        if gap > 1.0:
            raise ValueError(f"mounts[{i}].position: {gap:.3g} m off the boundary of building {s.building!r}")
    return pos


def path_from_message(site: Site, msg: AttackerPath) -> np.ndarray:
    """Waypoints (N+1, 2); ValueError names the count, timing or waypoint that does not fit the site."""
    n = site.mission.steps + 1
    if len(msg.waypoints) != n:
        raise ValueError(f"path.waypoints: {len(msg.waypoints)} given, the site needs {n} (steps + 1)")
    pts = np.array([[p.x, p.y] for p in msg.waypoints], dtype=float).reshape(-1, 2)
    if len(msg.times) and (len(msg.times) != n or not np.allclose(np.asarray(msg.times), site.mission.dt * np.arange(n),
                                                                   atol=1e-6)):
        raise ValueError(f"path.times: must be {n} values k * dt with dt = {site.mission.dt} s")
    slack = MAP_SLACK
    x0, x1, y0, y1 = site.bounds
    outside = ~(np.isfinite(pts).all(axis=1) & (pts[:, 0] >= x0 - slack) & (pts[:, 0] <= x1 + slack)
                & (pts[:, 1] >= y0 - slack) & (pts[:, 1] <= y1 + slack))
    if outside.any():
        k = int(np.argmax(outside))
        raise ValueError(f"path.waypoints[{k}]: {pts[k].tolist()} is outside the map {list(site.bounds)}")
    return pts
