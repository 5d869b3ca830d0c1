"""Site description (map, convex buildings, sensors, attacker mission): dataclasses, YAML loading, validation.

Site files use SI units (metres, seconds); angles are given in degrees in the file (keys end in
`_deg`) and converted to radians here, the only place that does so. Every validation error
names the offending field and what to do about it (SiteError).
"""

from __future__ import annotations

import hashlib
import math
import os
import stat
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import ConfigDict, Field, with_config
from segame_common.bounded_load import LoadError, load_yaml, read_bounded
from segame_common.site_schema import MAX_STEP_SENSOR_PRODUCT, AttackerSpec, SensorDefaults, SensorSpec, SiteFile
from segame_common.validation import SchemaError, validate

from .geodesic import clip_segments, segments_clear, shortest_path
from .mounting import MountingRules, check_room, parse_mounting

DIRECTIONAL = "directional"
OMNI = "omni"


WAY_CHECK_BUDGET = 3.0  # [s] of the site check's search for the way around the buildings
MAX_SITE_BYTES = 1024 * 1024  # a site file: 500 buildings of 64 vertices fit in 0.8 MB; bundled ones are < 4 KiB


class SiteError(SchemaError):
    """A site or option that cannot be used; `field` is the dotted path of the bad entry."""

    def __reduce__(self):  # picklable, so it crosses process and Dask boundaries intact
        return (SiteError, (self.field, self.problem))


Real = Annotated[float, Field(strict=True, allow_inf_nan=False)]


@with_config(ConfigDict(extra="forbid"))
@dataclass(frozen=True)
class ModelParams:
    """Detection model constants the paper leaves open (see docs/model.md); the types are the schema."""

    sigma: Annotated[Real, Field(ge=0.0, le=1e3)] = 0.01  # minimal detection bias sigma [-]
    decay_at_range: Annotated[Real, Field(ge=1e-6, le=1 - 1e-6)] = 0.1  # D(R)/D(0) before the bias [-]
    peak_detection: Annotated[Real, Field(ge=1e-9, le=0.999)] = 0.01  # p0: per-step detection at zero distance [-]
    fov_sharpness: Annotated[Real, Field(gt=0.0, le=1e3)] = 4.0  # k: c = k / (1 - cos(fov/2)) [-]
    boundary_epsilon: Annotated[Real, Field(gt=0.0, le=1e3)] = 0.5  # log-sum-exp smoothing of boundaries [m]
    occlusion: Annotated[bool, Field(strict=True)] = False  # buildings block line of sight (smooth term)
    occlusion_margin: Annotated[Real, Field(gt=0.0, le=1e3)] = 0.5  # depth into a building for half blocking [m]
    occlusion_sharpness: Annotated[Real, Field(gt=0.0, le=1e3)] = 8.0  # slope of the occlusion sigmoid [1/m]
    occlusion_smoothing: Annotated[Real, Field(ge=1e-3, le=10.0)] = 0.1  # temperature of the smoothed depth [m]


@dataclass(frozen=True)
class Building:
    """A convex polygon, vertices counter-clockwise; A x <= b with unit outward normals (rows of A)."""

    id: str
    vertices: np.ndarray  # (V, 2) [m], counter-clockwise
    A: np.ndarray  # (V, 2) unit outward normals [-]
    b: np.ndarray  # (V,) offsets [m]

    @property
    def perimeter(self) -> float:
        return float(np.sum(np.linalg.norm(np.roll(self.vertices, -1, axis=0) - self.vertices, axis=1)))

    @cached_property
    def enclosing_circle(self) -> tuple[np.ndarray, float]:
        """The centre of the vertices and the radius about it that holds the polygon [m]."""
        c = self.vertices.mean(axis=0)
        return c, float(np.max(np.linalg.norm(self.vertices - c, axis=1)))

    @cached_property
    def sharpest_vertex(self) -> float:
        """The least sin(interior angle / 2) over the vertices: outside the polygon, max_k (A_k x - b_k) is at
        least this share of the distance to it (beside a vertex, one of its two faces sees that much) [-]."""
        cos_turn = np.clip(np.sum(self.A * np.roll(self.A, -1, axis=0), axis=1), -1.0, 1.0)  # adjacent normals
        return float(np.min(np.sqrt(0.5 * (1.0 + cos_turn))))  # cos(turn / 2) = sin(interior angle / 2)

    def point_at(self, s: np.ndarray) -> np.ndarray:
        """Points on the boundary at arc length s [m] from vertex 0, counter-clockwise; s wraps."""
        v, edges, lengths, cum = self.vertices, self.edges, self.edge_lengths, self.arc_starts
        s = np.mod(np.asarray(s, dtype=float), cum[-1])
        idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(v) - 1)
        frac = (s - cum[idx]) / lengths[idx]
        return v[idx] + frac[..., None] * edges[idx]

    @cached_property
    def edges(self) -> np.ndarray:
        """Edge k from vertex k to vertex k + 1: (V, 2) [m] (the defender's boundary searches ask for them
        thousands of times a solve)."""
        return np.roll(self.vertices, -1, axis=0) - self.vertices

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        return np.linalg.norm(self.edges, axis=1)

    @cached_property
    def _edge_squares(self) -> np.ndarray:
        """|edge|^2 as a sum of squares: edge_lengths squared differs in its last bits, and those move the iterates."""
        return np.sum(self.edges * self.edges, axis=-1)

    @cached_property
    def _arc_lengths(self) -> np.ndarray:
        """Each edge's length as the difference of its ends' arc lengths (to the last bit what arc_starts holds)."""
        return np.diff(self.arc_starts)

    @cached_property
    def arc_starts(self) -> np.ndarray:
        """Arc length of each vertex from vertex 0, counter-clockwise, and the perimeter last: (V + 1,) [m]."""
        return np.concatenate([[0.0], np.cumsum(self.edge_lengths)])

    def nearest_on_boundary(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The nearest point of the polygon's edges to each of `points` (..., 2), exactly: (points, edge index,
        arc length from vertex 0) [m]. A point whose foot falls beyond an edge's ends gets that vertex itself."""
        p = np.asarray(points, dtype=float)
        v, e = self.vertices, self.edges
        t = np.clip(np.sum((p[..., None, :] - v) * e, axis=-1) / self._edge_squares, 0.0, 1.0)  # (..., V)
        feet = v + t[..., None] * e
        i = np.argmin(np.sum((p[..., None, :] - feet) ** 2, axis=-1), axis=-1)
        foot = np.take_along_axis(feet, i[..., None, None], axis=-2)[..., 0, :]
        ti = np.take_along_axis(t, i[..., None], axis=-1)[..., 0]
        foot = np.where((ti == 0.0)[..., None], v[i], np.where((ti == 1.0)[..., None], v[(i + 1) % len(v)], foot))
        return foot, i, self.arc_starts[i] + ti * self._arc_lengths[i]

    def boundary_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance of each point to the polygon's edges (inside or out) [m]."""
        p = np.asarray(points, dtype=float)
        return np.linalg.norm(p - self.nearest_on_boundary(p)[0], axis=-1)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """max_k (A_k x - b_k): > 0 outside, <= 0 inside (exact distance outside near edges) [m]."""
        return np.max(np.asarray(points) @ self.A.T - self.b, axis=-1)


@dataclass(frozen=True)
class Sensor:
    id: str
    kind: str  # DIRECTIONAL or OMNI
    building: str  # building id
    range: float  # R [m]
    fov: float  # theta [rad] (2 pi for omni)
    psi0: float  # sweep centre [rad], map frame, CCW from +x
    half_sweep: float  # signed half-sweep [rad]; sign = initial pan direction
    period: float  # sweep period T [s]
    initial_position: tuple[float, float] | None = None  # optional starting mount [m]
    mount_height: float = 4.0  # [m] above ground (the 2-D game ignores it; cameras and rays need it)
    phase: float = 0.0  # sweep phase phi [rad] (model.sweep_angle)

    @property
    def directional(self) -> bool:
        return self.kind == DIRECTIONAL


@dataclass(frozen=True)
class ScheduleRules:
    """Whether the defender chooses the directional sensors' sweeps, and within what (schedules.py) [rad, s]."""

    optimise: bool = False
    min_pan_rate: float = math.radians(1.5)  # [rad/s]
    max_pan_rate: float = math.radians(7.8)  # [rad/s]
    min_half_sweep: float = math.radians(5.0)  # [rad]


@dataclass(frozen=True)
class Mission:
    start: np.ndarray  # (2,) [m]
    goal: np.ndarray  # (2,) [m]
    max_speed: float  # v_max [m/s]
    horizon: float  # T_f [s]
    steps: int  # N [-]
    launch_offset: float = 0.0  # time of z_0 after the schedule epoch [s]
    clearance: float = 1.0  # minimum distance from building walls [m]
    # the intruder enters anywhere on this segment of a map edge, (2, 2) ends [m]; None: at `start` (then `start` is
    # only the nominal entry, the segment's midpoint: the straight initial path and the way check start there)
    entry: np.ndarray | None = None
    # it ends anywhere inside this convex polygon (A x <= b); None: at `goal` (else `goal` is the nominal end, the
    # mean of the region's vertices)
    goal_region: Building | None = None

    @property
    def dt(self) -> float:
        return self.horizon / self.steps

    def start_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of z_0 [m]: the entry lies on a map edge, so its bounding box is the segment
        itself (the edge's coordinate pinned, the other between the ends); the start alone without an entry."""
        if self.entry is None:
            return self.start.copy(), self.start.copy()
        return self.entry.min(axis=0), self.entry.max(axis=0)

    def start_segment(self) -> tuple[np.ndarray, np.ndarray]:
        """The ends of the entry, or the start twice [m]."""
        return (self.entry[0], self.entry[1]) if self.entry is not None else (self.start, self.start)

    def starts_at(self, point: np.ndarray, tolerance: float = 1e-6) -> bool:
        lo, hi = self.start_box()
        return bool(np.all(point >= lo - tolerance) and np.all(point <= hi + tolerance))

    def ends_at(self, point: np.ndarray, tolerance: float = 1e-6) -> bool:
        if self.goal_region is None:
            return bool(np.all(np.abs(point - self.goal) <= tolerance))
        return bool(self.goal_region.signed_distance(point) <= tolerance)

    def flies(self, path: np.ndarray) -> bool:
        """Whether `path` starts where this mission enters and ends where it may end."""
        return self.starts_at(path[0]) and self.ends_at(path[-1])

    @property
    def step_times(self) -> np.ndarray:
        """t_k of waypoints z_0..z_N, seconds after the schedule epoch."""
        return self.launch_offset + self.dt * np.arange(self.steps + 1)


@dataclass(frozen=True)
class Site:
    name: str
    frame_id: str
    bounds: tuple[float, float, float, float]  # x_min, x_max, y_min, y_max [m]
    buildings: tuple[Building, ...]
    sensors: tuple[Sensor, ...]
    mission: Mission
    model: ModelParams = field(default_factory=ModelParams)
    site_hash: str = ""
    mounting: MountingRules | None = None  # None: mounting.default_rules
    schedules: ScheduleRules = field(default_factory=lambda: ScheduleRules())  # the defender's schedule choice
    # the ends the intruder chooses from when the file lists several missions (attacker.missions), each (start, goal,
    # entry, goal_region) as in Mission, the first of them `mission`'s own; empty: `mission` is the only one
    entries: tuple[tuple[np.ndarray, np.ndarray, np.ndarray | None, Building | None], ...] = ()

    @property
    def missions(self) -> tuple[Mission, ...]:
        """Every mission the intruder may fly: its ends its own, the rest `mission`'s."""
        if not self.entries:
            return (self.mission,)
        return tuple(replace(self.mission, start=start, goal=goal, entry=entry, goal_region=region)
                     for start, goal, entry, region in self.entries)

    def for_mission(self, index: int) -> Site:
        """This site with mission `index` as its only one (the attacker's NLP and lattice are per mission)."""
        return replace(self, mission=self.missions[index], entries=())

    def building(self, building_id: str) -> Building:
        for b in self.buildings:
            if b.id == building_id:
                return b
        raise KeyError(building_id)

    def with_model(self, **changes: Any) -> Site:
        return replace(self, model=replace(self.model, **changes))


# ---------------------------------------------------------------- geometry helpers

def building_from_vertices(building_id: str, vertices: Any, where: str) -> Building:
    """Validate a convex simple polygon and return it counter-clockwise with its half-spaces."""
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
        raise SiteError(where, "needs at least 3 vertices, each [x, y] in metres")
    if not np.all(np.isfinite(v)):
        raise SiteError(where, "vertices must be finite numbers")
    edges = np.roll(v, -1, axis=0) - v
    if np.any(np.linalg.norm(edges, axis=1) < 1e-9):
        raise SiteError(where, "has repeated consecutive vertices; remove the duplicates")
    cross = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    if np.any(np.abs(cross) < 1e-9):
        raise SiteError(where, "has collinear consecutive vertices; drop the middle vertex")
    if not (np.all(cross > 0) or np.all(cross < 0)):
        raise SiteError(where, "is not convex; split it into convex parts")
    turning = np.sum(np.arctan2(cross, np.sum(edges * np.roll(edges, -1, axis=0), axis=1)))
    if abs(abs(turning) - 2 * math.pi) > 1e-6:
        raise SiteError(where, "is self-intersecting (its edges wind more than once); list vertices in order")
    if cross[0] < 0:
        v = v[::-1].copy()
        edges = np.roll(v, -1, axis=0) - v
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    b = np.sum(normals * v, axis=1)
    return Building(id=building_id, vertices=v, A=normals, b=b)


def polygons_overlap(p: Building, q: Building) -> bool:
    """Separating-axis test for two convex polygons (touching counts as overlap)."""
    for poly in (p, q):
        for n, off in zip(poly.A, poly.b, strict=True):
            other = q if poly is p else p
            if np.min(other.vertices @ n) >= off - 1e-9:
                return False
    return True


def segment_hits_building(p0: np.ndarray, p1: np.ndarray, building: Building, clearance: float = 0.0) -> bool:
    """Exact test: does segment p0-p1 come closer than `clearance` inside the polygon's half-spaces?"""
    return bool(segments_hit_building(p0[None], p1[None], building, clearance)[0])


def segments_hit_building(p0: np.ndarray, p1: np.ndarray, building: Building, clearance: float = 0.0) -> np.ndarray:
    """Which segments p0_i-p1_i (arrays (K, 2)) enter the polygon grown by `clearance` along its normals.

    Clips each segment against every half-space A_k x <= b_k + clearance (Cyrus-Beck); a remainder
    longer than 1e-9 of the segment means it enters.
    """
    t0, t1, beyond = clip_segments(p0, p1, building.A, building.b + clearance)
    return ~beyond & (t1 - t0 > 1e-9)


# ---------------------------------------------------------------- YAML loading

def parse_model(data: Any, where: str = "model", base: ModelParams | None = None) -> ModelParams:
    """Model parameters from a mapping over `base`; unknown keys are errors (a typo must not pass silently)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise SiteError(where, f"must be a mapping, got {type(data).__name__}")
    return validate(ModelParams, {**asdict(base or ModelParams()), **data}, prefix=where, error=SiteError)


def _buildings(spec: SiteFile, bounds: tuple[float, float, float, float]) -> list[Building]:
    buildings: list[Building] = []
    for i, raw in enumerate(spec.buildings):
        where = f"buildings[{i}]"
        if any(b.id == raw.id for b in buildings):
            raise SiteError(f"{where}.id", f"duplicate building id {raw.id!r}")
        b = building_from_vertices(raw.id, raw.vertices, f"{where}.vertices")
        lo, hi = b.vertices.min(axis=0), b.vertices.max(axis=0)
        if lo[0] < bounds[0] or hi[0] > bounds[1] or lo[1] < bounds[2] or hi[1] > bounds[3]:
            raise SiteError(f"{where}.vertices", "lie partly outside the map; move the building or enlarge map")
        for other in buildings:
            if polygons_overlap(b, other):
                raise SiteError(f"{where}.vertices", f"building {raw.id!r} overlaps building {other.id!r}; "
                                "separate them or merge them into one convex building")
        buildings.append(b)
    return buildings


def _sensor(raw: SensorSpec, defaults: SensorDefaults, building: Building, where: str) -> Sensor:
    """One sensor, its kind's defaults filled in; angles from degrees to radians."""
    given = raw.model_dump(exclude_unset=True)
    merged = {**defaults.model_dump(exclude_none=True), **{k: v for k, v in given.items() if v is not None}}
    if "range" not in merged:
        raise SiteError(f"{where}.range", f"is required (or set sensor_types.{raw.kind}.range)")
    if raw.kind == DIRECTIONAL:
        if "fov_deg" not in merged:
            raise SiteError(f"{where}.fov_deg", "is required (or set sensor_types.directional.fov_deg)")
        fov = math.radians(merged["fov_deg"])
        psi0 = math.radians(merged.get("psi0_deg", 0.0))
        half = math.radians(merged.get("half_sweep_deg", 45.0))
        rate = merged.get("pan_rate_deg_s", 5.0)
        if rate == 0.0 or half == 0.0:
            period, half = 1.0, 0.0
        else:
            period = 4.0 * half / math.radians(abs(rate))
            half = math.copysign(half, rate)
    else:
        fov, psi0, half, period = 2 * math.pi, 0.0, 0.0, 1.0
    init = None
    if raw.position is not None:
        p = np.asarray(raw.position, dtype=float)
        gap = abs(float(building.signed_distance(p)))
        if gap > 1.0:
            raise SiteError(f"{where}.position", f"{p.tolist()} is {gap:.2f} m off the boundary of building "
                            f"{building.id!r}; give a point on its edge (within 1 m)")
        init = (float(p[0]), float(p[1]))
    phase = math.radians(merged.get("phase_deg", 0.0)) if raw.kind == DIRECTIONAL else 0.0
    return Sensor(id=raw.id, kind=raw.kind, building=building.id, range=float(merged["range"]), fov=fov, psi0=psi0,
                  half_sweep=half, period=period, initial_position=init, mount_height=float(raw.mount_height),
                  phase=phase)


def _missions(spec: AttackerSpec, bounds: tuple[float, float, float, float],
              buildings: list[Building]) -> list[Mission]:
    """Every mission of the file, each checked; errors name `attacker.start` or `attacker.missions[i].start`."""
    missions = []
    for i, raw in enumerate(spec.mission_specs()):
        where = "attacker" if spec.missions is None else f"attacker.missions[{i}]"
        start, goal = raw.nominal()
        mission = Mission(start=np.asarray(start, dtype=float), goal=np.asarray(goal, dtype=float),
                          max_speed=spec.max_speed, horizon=spec.horizon, steps=spec.steps,
                          launch_offset=spec.launch_offset, clearance=spec.clearance)
        if raw.entry is not None:
            mission = replace(mission, entry=_entry(raw.entry, f"{where}.entry", bounds, buildings, spec.clearance))
        if raw.goal_region is not None:
            mission = replace(mission, goal_region=_goal_region(raw.goal_region, f"{where}.goal_region", bounds,
                                                                buildings, spec.clearance))
        missions.append(_mission(mission, where, bounds, buildings))
    return missions


def _entry(ends: Any, where: str, bounds: tuple[float, float, float, float], buildings: list[Building],
           clearance: float) -> np.ndarray:
    """An entry segment: on one edge of the map, not a point, clear of every building by the clearance."""
    e = np.asarray(ends, dtype=float)
    x0, x1, y0, y1 = bounds
    on_edge = (np.allclose(e[:, 0], x0, atol=1e-6, rtol=0.0) or np.allclose(e[:, 0], x1, atol=1e-6, rtol=0.0)
               or np.allclose(e[:, 1], y0, atol=1e-6, rtol=0.0) or np.allclose(e[:, 1], y1, atol=1e-6, rtol=0.0))
    if not on_edge or not np.all((e[:, 0] >= x0 - 1e-6) & (e[:, 0] <= x1 + 1e-6) & (e[:, 1] >= y0 - 1e-6)
                                 & (e[:, 1] <= y1 + 1e-6)):
        raise SiteError(where, f"{e.tolist()} is not a segment of one map edge {list(bounds)}; give both ends on "
                        "the same edge (x = x_min, x = x_max, y = y_min or y = y_max)")
    if float(np.linalg.norm(e[1] - e[0])) < 1e-3:
        raise SiteError(where, "is shorter than 1 mm; give a start instead")
    e = np.column_stack([np.clip(e[:, 0], x0, x1), np.clip(e[:, 1], y0, y1)])
    if not segments_clear(e[0], e[1], buildings, clearance)[0]:
        raise SiteError(where, f"passes closer than clearance {clearance:g} m to a building; shorten it")
    return e


def _goal_region(vertices: Any, where: str, bounds: tuple[float, float, float, float], buildings: list[Building],
                 clearance: float) -> Building:
    """A goal region: a convex polygon inside the map that keeps the clearance from every building (so every point
    of it is a place the intruder may end)."""
    region = building_from_vertices("goal_region", vertices, where)
    lo, hi = region.vertices.min(axis=0), region.vertices.max(axis=0)
    if lo[0] < bounds[0] or hi[0] > bounds[1] or lo[1] < bounds[2] or hi[1] > bounds[3]:
        raise SiteError(where, f"lies partly outside the map {list(bounds)}")
    edges = np.roll(region.vertices, -1, axis=0)
    for b in buildings:
        if polygons_overlap(region, b) or not np.all(segments_clear(region.vertices, edges, [b], clearance)):
            raise SiteError(where, f"overlaps building {b.id!r} or comes closer than clearance {clearance:g} m to it; "
                            "keep the region in open space")
    return region


def set_distance(mission: Mission) -> float:
    """The least distance from a point the mission may start at to one it may end at [m]."""
    a, b = mission.start_segment()
    region = mission.goal_region
    if region is None:
        return _point_to_segment(mission.goal, a, b)
    if np.all(region.A @ a <= region.b) or np.all(region.A @ b <= region.b):
        return 0.0
    t0, t1, beyond = clip_segments(a[None], b[None], region.A, region.b)
    if not beyond[0] and t1[0] >= t0[0]:
        return 0.0
    return min(float(region.boundary_distance(a)), float(region.boundary_distance(b)),
               min(_point_to_segment(v, a, b) for v in region.vertices))


def _point_to_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    e = b - a
    t = 0.0 if not np.any(e) else float(np.clip(np.dot(p - a, e) / np.dot(e, e), 0.0, 1.0))
    return float(np.linalg.norm(p - a - t * e))


def _mission(mission: Mission, where: str, bounds: tuple[float, float, float, float],
             buildings: list[Building]) -> Mission:
    """The start and the goal (or the nominal ones of an entry and a goal region, checked with them) inside the map
    and clear; some end in reach of some start, in a straight line and around the buildings."""
    keys = ("start" if mission.entry is None else "entry", "goal" if mission.goal_region is None else "goal_region")
    for key, p in zip(keys, (mission.start, mission.goal), strict=True):
        if not (bounds[0] <= p[0] <= bounds[1] and bounds[2] <= p[1] <= bounds[3]):
            raise SiteError(f"{where}.{key}", f"{p.tolist()} is outside the map {list(bounds)}")
        for b in buildings:
            if b.signed_distance(p) < mission.clearance:
                raise SiteError(f"{where}.{key}", f"{p.tolist()} is inside building {b.id!r} or closer than "
                                f"clearance {mission.clearance} m to it; move it into open space")
    too_far = _too_far(where, keys[1])
    distance = set_distance(mission)
    flight = mission.max_speed * mission.horizon
    if distance > flight:
        raise SiteError(too_far, f"goal is {distance:.1f} m away but max_speed * horizon = "
                        f"{flight:.1f} m; raise horizon or max_speed")
    if not segments_clear(mission.start, mission.goal, buildings, mission.clearance)[0]:
        way = shortest_path(mission.start, mission.goal, buildings, mission.clearance, bounds, WAY_CHECK_BUDGET)
        if not way.complete:
            return mission  # too many buildings to tell in time: the solver's lattice finds the way
        if not way.exists:
            raise SiteError(f"{where}.{keys[1]}", f"no way leads from the start to the goal "
                            f"{clearance_phrase(mission)} inside the map; open a gap between the buildings or lower "
                            "attacker.clearance")
        # from the nominal ends: a way from any other start to any other end is at most this much shorter (the entry
        # and the region are clear and convex, so their points are that far apart in a straight line)
        slack = nominal_slack(mission)
        if way.length - slack > flight:
            raise SiteError(too_far, f"the way to the goal around the buildings is {way.length - slack:.1f} m "
                            f"{clearance_phrase(mission)} but max_speed * horizon = {flight:.1f} m; raise horizon or "
                            "max_speed")
    return mission


def nominal_slack(mission: Mission) -> float:
    """How much closer than the nominal start and goal any start and end of the mission can be [m]."""
    a, b = mission.start_segment()
    half = float(np.linalg.norm(b - a)) / 2.0
    region = mission.goal_region
    radius = 0.0 if region is None else float(np.max(np.linalg.norm(region.vertices - mission.goal, axis=1)))
    return half + radius


def _too_far(where: str, goal_key: str = "goal") -> str:
    """The field a goal out of reach names: the horizon of the one mission, the goal of one of several."""
    return "attacker.horizon" if where == "attacker" else f"{where}.{goal_key}"



def clearance_phrase(mission: Mission) -> str:
    return f"keeping clearance {mission.clearance:g} m from the walls"


def parse_site(data: Any, site_hash: str = "") -> Site:
    """Build and validate a Site from the mapping a site YAML file holds."""
    if data is None:
        raise SiteError("site", "the file is empty; see docs/site-format.md for the schema")
    if not isinstance(data, dict):
        raise SiteError("site", f"must be a mapping of the keys in docs/site-format.md, got {type(data).__name__}")
    spec: SiteFile = validate(SiteFile, data, error=SiteError)
    box = spec.map
    bounds = (box.x_min, box.x_max, box.y_min, box.y_max)
    if bounds[0] >= bounds[1] or bounds[2] >= bounds[3]:
        raise SiteError("map", "needs x_min < x_max and y_min < y_max")
    if spec.attacker.steps * len(spec.sensors) > MAX_STEP_SENSOR_PRODUCT:
        raise SiteError("attacker.steps", f"{spec.attacker.steps} steps x {len(spec.sensors)} sensors is more than "
                        f"{MAX_STEP_SENSOR_PRODUCT}; use fewer steps or sensors")
    buildings = _buildings(spec, bounds)
    by_id = {b.id: b for b in buildings}
    sensors: list[Sensor] = []
    for i, raw in enumerate(spec.sensors):
        where = f"sensors[{i}]"
        if any(s.id == raw.id for s in sensors):
            raise SiteError(f"{where}.id", f"duplicate sensor id {raw.id!r}")
        if raw.building not in by_id:
            raise SiteError(f"{where}.building",
                            f"unknown building {raw.building!r}; known: {', '.join(sorted(by_id))}")
        sensors.append(_sensor(raw, getattr(spec.sensor_types, raw.kind), by_id[raw.building], where))
    missions = _missions(spec.attacker, bounds, buildings)
    entries = () if len(missions) == 1 else tuple((m.start, m.goal, m.entry, m.goal_region) for m in missions)
    site = Site(name=spec.name, frame_id=spec.frame_id, bounds=bounds, buildings=tuple(buildings),
                sensors=tuple(sensors), mission=missions[0], model=parse_model(spec.model), site_hash=site_hash,
                entries=entries,
                mounting=parse_mounting(spec, buildings, sensors, SiteError), schedules=_schedules(spec, sensors))
    check_room(site, SiteError)
    return site


def _schedules(spec: SiteFile, sensors: list[Sensor]) -> ScheduleRules:
    """The schedule rules; with `optimise`, refused when some directional sensor has no sweep that keeps them: on an
    edge both sweep limits stay half the field of view inside the wall's half-plane (schedules.wall_cone), which
    leaves a half-sweep of at most 90 deg - fov / 2."""
    s = spec.schedules
    if s.min_pan_rate_deg_s > s.max_pan_rate_deg_s:
        raise SiteError("schedules.min_pan_rate_deg_s", f"{s.min_pan_rate_deg_s:g} is above max_pan_rate_deg_s "
                        f"{s.max_pan_rate_deg_s:g}")
    for i, sensor in enumerate(sensors):
        room = 90.0 - math.degrees(sensor.fov) / 2.0  # the widest half-sweep the wall rule leaves on an edge [deg]
        if s.optimise and sensor.directional and s.min_half_sweep_deg > room:
            own = spec.sensors[i].fov_deg is not None
            field = ("schedules.min_half_sweep_deg" if room > 0.0 else
                     f"sensors[{i}].fov_deg" if own else "sensor_types.directional.fov_deg")
            raise SiteError(field, f"with schedules.optimise, sensor {sensor.id!r} (fov {math.degrees(sensor.fov):g} "
                            f"deg) has no sweep of at least min_half_sweep_deg {s.min_half_sweep_deg:g} that keeps its "
                            "field of view out of its wall: needs fov_deg / 2 + min_half_sweep_deg <= 90")
    return ScheduleRules(optimise=s.optimise, min_pan_rate=math.radians(s.min_pan_rate_deg_s),
                         max_pan_rate=math.radians(s.max_pan_rate_deg_s), min_half_sweep=math.radians(
                             s.min_half_sweep_deg))


def refuse_unless_regular(path: str | Path, field: str) -> None:
    """SiteError unless `path` is a regular file: opening a FIFO (or a terminal) to read it would block until
    something writes to it, and a planner waiting there answers nothing."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return  # a missing or unreadable file: the read says why
    if not stat.S_ISREG(mode):
        kind = "a directory" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode) else "not a regular file"
        raise SiteError(field, f"{path} is {kind}; give a regular file")


def load_site(path: str | Path) -> Site:
    """Read and validate a site YAML file; raises SiteError naming the bad field."""
    refuse_unless_regular(path, "site")
    try:
        raw = read_bounded(path, "site", MAX_SITE_BYTES)
        data = load_yaml(raw, "site", MAX_SITE_BYTES)
    except LoadError as exc:
        raise SiteError(exc.field, exc.problem) from None
    return parse_site(data, site_hash=hashlib.sha256(raw).hexdigest())


def bundled_site(name: str) -> Path:
    """Path of a site bundled with the package (source tree or installed share)."""
    here = Path(__file__).resolve().parent
    candidates = [here.parent / "sites" / f"{name}.yaml"]
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory("segame_planner")) / "sites" / f"{name}.yaml")
    except Exception:  # noqa: BLE001 - ament index absent outside a ROS environment
        pass
    prefix = here.parents[3]  # install/segame_planner/lib/pythonX/site-packages/segame_planner -> install/...
    candidates.append(prefix / "share" / "segame_planner" / "sites" / f"{name}.yaml")
    for c in candidates:
        if c.exists():
            return c
    raise FileNotFoundError(f"bundled site {name!r} not found (looked in {', '.join(map(str, candidates))})")
