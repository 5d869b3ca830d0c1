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

from .model import (
    SCHEDULE_COLUMNS,
    alpha_from_range,
    phase_delay,
    placement_constants,
    sensor_constants,
    sigmoid_sharpness,
)
from .records import CONVERGED, LIMIT_CYCLE, MAX_ROUNDS, SOLVER_FAILED, GameSolution
from .site import Site

STATUS_CODES = {CONVERGED: SolutionSummary.STATUS_CONVERGED, LIMIT_CYCLE: SolutionSummary.STATUS_LIMIT_CYCLE,
                MAX_ROUNDS: SolutionSummary.STATUS_MAX_ROUNDS, SOLVER_FAILED: SolutionSummary.STATUS_SOLVER_FAILED}


def _yaw_quaternion(yaw: float) -> Quaternion:
    return Quaternion(z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def schedule_epoch(epoch: float, period: float, phase: float) -> float:
    """The epoch [s, UTC] of one camera's PanSchedule message: the plan's epoch delayed so that the driver's
    psi0 + (2 dpsi / pi) asin(sin(2 pi (t - epoch_j) / T)) is the model's sweep with phase phi, i.e.
    epoch_j = epoch + (-phi T / (2 pi) mod T), never before the plan's epoch."""
    return epoch + phase_delay(period, phase)


def mounts_message(site: Site, positions: np.ndarray, epoch: float, header: Header, plan_id: str) -> SensorMountArray:
    """Mounts with pan schedules phased from `epoch` [s, UTC]: the placement's own schedules when it carries
    them (the defender chose them, schedules.py), else the site's; each sweep's phase is its message's epoch."""
    m = site.model
    consts = placement_constants(sensor_constants(site), positions)
    mounts = []
    for j, s in enumerate(site.sensors):
        spec = SensorSpec(
            kind=SensorSpec.KIND_DIRECTIONAL if s.directional else SensorSpec.KIND_OMNI, fov=s.fov, range=s.range,
            decay_at_range=m.decay_at_range, alpha=alpha_from_range(s.range, m.decay_at_range), sigma=m.sigma,
            peak_detection=m.peak_detection,
            fov_sharpness=sigmoid_sharpness(s.fov, m.fov_sharpness) if s.directional else 0.0)
        psi0, half, period, phase = (float(getattr(consts, name)[j]) for name in SCHEDULE_COLUMNS)
        if not s.directional:
            psi0, half, period, phase = 0.0, 0.0, 1.0, 0.0
        sched = PanSchedule(psi0=psi0, half_sweep=half, period=period,
                            epoch=time_from_seconds(schedule_epoch(epoch, period, phase)))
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
        x, y = sol.positions[j, 0], sol.positions[j, 1]
        color = ColorRGBA(r=0.1, g=0.4, b=1.0, a=0.8) if s.directional else ColorRGBA(r=1.0, g=0.6, b=0.0, a=0.8)
        if s.directional:
            c = placement_constants(sensor_constants(site), sol.positions)
            psi = float(pan_angle(now - schedule_epoch(epoch, c.period[j], c.phase[j]), c.psi0[j], c.half_sweep[j],
                                  c.period[j]))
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


MODEL_FIELDS = ("sigma", "decay_at_range", "peak_detection")  # one per site (ModelParams), so equal on every mount


def _finite(value: float, where: str, low: float | None = None, high: float | None = None, *,
            open_low: bool = False) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{where}: must be a finite number, got {value!r}")
    if low is not None and (value < low or (open_low and value == low)):
        raise ValueError(f"{where}: must be {'>' if open_low else '>='} {low:g}, got {value:g}")
    if high is not None and value > high:
        raise ValueError(f"{where}: must be <= {high:g}, got {value:g}")
    return value


def site_for_mounts(site: Site, mounts: list[SensorMount], path: AttackerPath, plan_epoch: float) -> Site:
    """The site as the mounts describe it: each sensor with its mount's spec and pan schedule, the model's
    constants from the specs (one value per site, so every mount must agree), and the path's launch time
    after the mounts' shared epoch. ValueError names the field (mounts[i].schedule.period, ...)."""
    from dataclasses import replace

    from segame_common.time_conversions import seconds_from_time

    order = {m.sensor_id: i for i, m in enumerate(mounts)}
    model, sensors, epochs, shared = site.model, [], {}, {}
    for s in site.sensors:
        i = order[s.id]
        spec, sched, where = mounts[i].spec, mounts[i].schedule, f"mounts[{i}]"
        directional = spec.kind == SensorSpec.KIND_DIRECTIONAL
        if spec.kind not in (SensorSpec.KIND_DIRECTIONAL, SensorSpec.KIND_OMNI):
            raise ValueError(f"{where}.spec.kind: must be {SensorSpec.KIND_DIRECTIONAL} (directional) or "
                             f"{SensorSpec.KIND_OMNI} (omni), got {spec.kind}")
        for name, low, high in (("sigma", 0.0, 1e3), ("decay_at_range", 1e-6, 1 - 1e-6),
                                ("peak_detection", 1e-9, 0.999)):
            value = _finite(getattr(spec, name), f"{where}.spec.{name}", low, high)
            if shared.setdefault(name, (value, i))[0] != value:
                raise ValueError(f"{where}.spec.{name}: {value:g} differs from mounts[{shared[name][1]}]'s "
                                 f"{shared[name][0]:g}; the model has one value per site")
        rng = _finite(spec.range, f"{where}.spec.range", 0.0, 1e6, open_low=True)
        fov, psi0, half, period = 2 * math.pi, 0.0, 0.0, 1.0
        if directional:
            fov = _finite(spec.fov, f"{where}.spec.fov", 0.0, 2 * math.pi, open_low=True)
            k = _finite(spec.fov_sharpness, f"{where}.spec.fov_sharpness", 0.0, 1e6, open_low=True) * (
                1.0 - math.cos(fov / 2.0))  # the model's factor k of c = k / (1 - cos(fov / 2))
            if not math.isclose(shared.setdefault("fov_sharpness", (k, i))[0], k, rel_tol=1e-9):
                raise ValueError(f"{where}.spec.fov_sharpness: gives the model factor {k:g}, mounts"
                                 f"[{shared['fov_sharpness'][1]}] {shared['fov_sharpness'][0]:g}; one per site")
            psi0 = _finite(sched.psi0, f"{where}.schedule.psi0", -1e3, 1e3)
            half = _finite(sched.half_sweep, f"{where}.schedule.half_sweep", -math.pi, math.pi)
            period = _finite(sched.period, f"{where}.schedule.period", 0.0, 1e6, open_low=True)
        if directional:
            epochs[s.id] = seconds_from_time(sched.epoch)
        sensors.append(replace(s, kind="directional" if directional else "omni", range=rng, fov=fov, psi0=psi0,
                               half_sweep=half, period=period))
    # each camera's epoch is its sweep's phase after the plan's (schedule_epoch); without a plan epoch the
    # earliest mount's is the reference
    epoch = plan_epoch or min(epochs.values(), default=0.0)
    for i, s in enumerate(sensors):
        if s.id in epochs:
            delay = _finite(epochs[s.id] - epoch, f"mounts[{order[s.id]}].schedule.epoch", -1e9, 1e9)
            sensors[i] = replace(s, phase=(-2.0 * math.pi * delay / s.period) % (2.0 * math.pi))
    launch = seconds_from_time(path.launch_time)
    offset = site.mission.launch_offset if launch == 0.0 and epoch == 0.0 else _finite(
        launch - (epoch or plan_epoch), "path.launch_time", -1e9, 1e9)
    model = replace(model, **{name: shared[name][0] for name in MODEL_FIELDS if name in shared})
    if "fov_sharpness" in shared and not math.isclose(shared["fov_sharpness"][0], model.fov_sharpness, rel_tol=1e-9):
        model = replace(model, fov_sharpness=shared["fov_sharpness"][0])  # else the site's own: c was derived from it
    if math.isclose(offset, site.mission.launch_offset, rel_tol=0.0, abs_tol=1e-6):
        offset = site.mission.launch_offset  # the plan's own launch time, to the nanoseconds of a Time message
    return replace(site, sensors=tuple(sensors), model=model, mission=replace(site.mission, launch_offset=offset))


def same_detection(a: Site, b: Site) -> bool:
    """Whether two versions of a site detect alike: the same sensors, model and launch time."""
    return (a.sensors, a.model, a.mission.launch_offset) == (b.sensors, b.model, b.mission.launch_offset)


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
