"""Site description (map, convex buildings, sensors, attacker mission): dataclasses, YAML loading, validation.

Site files use SI units (metres, seconds); angles are given in degrees in the file (keys end in
`_deg`) and converted to radians here, the only place that does so. Every validation error
names the offending field and what to do about it (SiteError).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

DIRECTIONAL = "directional"
OMNI = "omni"


class SiteError(ValueError):
    """A site or option that cannot be used; `field` is the dotted path of the bad entry."""

    def __init__(self, field_path: str, problem: str) -> None:
        super().__init__(f"{field_path}: {problem}")
        self.field = field_path
        self.problem = problem

    def __reduce__(self):  # picklable, so it crosses process and Dask boundaries intact
        return (SiteError, (self.field, self.problem))


@dataclass(frozen=True)
class ModelParams:
    """Detection model constants the paper leaves open (see docs/model.md)."""

    sigma: float = 0.01  # minimal detection bias sigma [-]
    decay_at_range: float = 0.1  # D(R)/D(0) before the bias [-]; alpha = (1/q - 1)/R^2
    peak_detection: float = 0.01  # p0: per-step detection probability at zero distance, on the centreline [-]
    fov_sharpness: float = 4.0  # k: sigmoid argument at the centreline; c = k / (1 - cos(fov/2)) [-]
    boundary_epsilon: float = 0.5  # log-sum-exp smoothing of building boundaries [m]
    occlusion: bool = False  # buildings block line of sight (smooth term); off for paper runs
    occlusion_margin: float = 0.5  # a sight line must enter a building this deep to be half blocked [m]
    occlusion_sharpness: float = 8.0  # slope of the occlusion sigmoid [1/m]
    occlusion_samples: int = 8  # points sampled along each sight line [-]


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

    def point_at(self, s: np.ndarray) -> np.ndarray:
        """Points on the boundary at arc length s [m] from vertex 0, counter-clockwise; s wraps."""
        v = self.vertices
        edges = np.roll(v, -1, axis=0) - v
        lengths = np.linalg.norm(edges, axis=1)
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        s = np.mod(np.asarray(s, dtype=float), cum[-1])
        idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(v) - 1)
        frac = (s - cum[idx]) / lengths[idx]
        return v[idx] + frac[..., None] * edges[idx]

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

    @property
    def directional(self) -> bool:
        return self.kind == DIRECTIONAL


@dataclass(frozen=True)
class Mission:
    start: np.ndarray  # (2,) [m]
    goal: np.ndarray  # (2,) [m]
    max_speed: float  # v_max [m/s]
    horizon: float  # T_f [s]
    steps: int  # N [-]
    launch_offset: float = 0.0  # time of z_0 after the schedule epoch [s]
    clearance: float = 1.0  # minimum distance from building walls [m]

    @property
    def dt(self) -> float:
        return self.horizon / self.steps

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
        raise SiteError(where, "is not convex; split the building into convex parts")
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
    """Exact test: does segment p0-p1 come closer than `clearance` inside the polygon's half-spaces?

    Clips the segment against every half-space A_k x <= b_k + clearance (Cyrus-Beck); a non-empty
    remainder means the segment enters the (inflated) polygon.
    """
    d = p1 - p0
    t0, t1 = 0.0, 1.0
    for n, off in zip(building.A, building.b + clearance, strict=True):
        num = off - n @ p0
        den = n @ d
        if abs(den) < 1e-12:
            if num < 0:
                return False
            continue
        t = num / den
        if den > 0:
            t1 = min(t1, t)
        else:
            t0 = max(t0, t)
        if t0 > t1:
            return False
    return t1 - t0 > 1e-9


# ---------------------------------------------------------------- YAML loading

def _number(data: dict, key: str, where: str, *, default: Any = None, positive: bool = False,
            nonnegative: bool = False, integer: bool = False, bounds: tuple[float, float] | None = None) -> Any:
    if key not in data or data[key] is None:
        if default is None:
            raise SiteError(f"{where}.{key}", "is required")
        return default
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SiteError(f"{where}.{key}", f"must be a number, got {value!r}")
    if not math.isfinite(value):
        raise SiteError(f"{where}.{key}", f"must be finite, got {value!r}")
    if integer and int(value) != value:
        raise SiteError(f"{where}.{key}", f"must be a whole number, got {value!r}")
    if positive and value <= 0:
        raise SiteError(f"{where}.{key}", f"must be > 0, got {value!r}")
    if nonnegative and value < 0:
        raise SiteError(f"{where}.{key}", f"must be >= 0, got {value!r}")
    if bounds is not None and not bounds[0] <= value <= bounds[1]:
        raise SiteError(f"{where}.{key}", f"must be in [{bounds[0]}, {bounds[1]}], got {value!r}")
    return int(value) if integer else float(value)


def _point(data: dict, key: str, where: str) -> np.ndarray:
    value = data.get(key)
    if (not isinstance(value, list | tuple) or len(value) != 2
            or not all(isinstance(c, int | float) and not isinstance(c, bool) and math.isfinite(c) for c in value)):
        raise SiteError(f"{where}.{key}", f"must be [x, y] in metres, got {value!r}")
    return np.asarray(value, dtype=float)


def _mapping(data: Any, where: str) -> dict:
    if not isinstance(data, dict):
        raise SiteError(where, f"must be a mapping, got {type(data).__name__}")
    return data


def _entry_id(raw: Any, where: str, seen: set[str], what: str) -> tuple[dict, str]:
    """The mapping of a list entry and its unique, non-empty id."""
    raw = _mapping(raw, where)
    entry_id = str(raw.get("id", ""))
    if not entry_id:
        raise SiteError(f"{where}.id", "is required")
    if entry_id in seen:
        raise SiteError(f"{where}.id", f"duplicate {what} id {entry_id!r}")
    seen.add(entry_id)
    return raw, entry_id


def parse_model(data: dict | None, where: str = "model", base: ModelParams | None = None) -> ModelParams:
    """Model parameters from a mapping; unknown keys are errors (a typo must not pass silently)."""
    base = base or ModelParams()
    data = _mapping(data or {}, where)
    known = set(ModelParams.__dataclass_fields__)
    for key in data:
        if key not in known:
            raise SiteError(f"{where}.{key}", f"is not a model parameter; known: {', '.join(sorted(known))}")
    occlusion = data.get("occlusion", base.occlusion)
    if not isinstance(occlusion, bool):
        raise SiteError(f"{where}.occlusion", f"must be true or false, got {occlusion!r}")
    return ModelParams(
        sigma=_number(data, "sigma", where, default=base.sigma, nonnegative=True),
        decay_at_range=_number(data, "decay_at_range", where, default=base.decay_at_range, bounds=(1e-6, 1 - 1e-6)),
        peak_detection=_number(data, "peak_detection", where, default=base.peak_detection, bounds=(1e-9, 0.999)),
        fov_sharpness=_number(data, "fov_sharpness", where, default=base.fov_sharpness, positive=True),
        boundary_epsilon=_number(data, "boundary_epsilon", where, default=base.boundary_epsilon, positive=True),
        occlusion=occlusion,
        occlusion_margin=_number(data, "occlusion_margin", where, default=base.occlusion_margin, positive=True),
        occlusion_sharpness=_number(data, "occlusion_sharpness", where, default=base.occlusion_sharpness,
                                    positive=True),
        occlusion_samples=_number(data, "occlusion_samples", where, default=base.occlusion_samples, integer=True,
                                  bounds=(2, 64)),
    )


def parse_site(data: Any, site_hash: str = "") -> Site:
    """Build and validate a Site from the mapping a site YAML file holds."""
    if data is None:
        raise SiteError("site", "the file is empty; see docs/site-format.md for the schema")
    data = _mapping(data, "site")
    name = str(data.get("name", "site"))
    frame_id = str(data.get("frame_id", "map"))

    m = _mapping(data.get("map"), "map") if "map" in data else None
    if m is None:
        raise SiteError("map", "is required: {x_min, x_max, y_min, y_max} in metres")
    bounds = tuple(_number(m, k, "map") for k in ("x_min", "x_max", "y_min", "y_max"))
    if bounds[0] >= bounds[1] or bounds[2] >= bounds[3]:
        raise SiteError("map", "needs x_min < x_max and y_min < y_max")

    buildings: list[Building] = []
    raw_buildings = data.get("buildings")
    if not isinstance(raw_buildings, list) or not raw_buildings:
        raise SiteError("buildings", "must be a non-empty list of {id, vertices}")
    building_ids: set[str] = set()
    for i, raw in enumerate(raw_buildings):
        where = f"buildings[{i}]"
        raw, bid = _entry_id(raw, where, building_ids, "building")
        b = building_from_vertices(bid, raw.get("vertices"), f"{where}.vertices")
        lo = b.vertices.min(axis=0)
        hi = b.vertices.max(axis=0)
        if lo[0] < bounds[0] or hi[0] > bounds[1] or lo[1] < bounds[2] or hi[1] > bounds[3]:
            raise SiteError(f"{where}.vertices", "lie partly outside the map; move the building or enlarge map")
        for other in buildings:
            if polygons_overlap(b, other):
                raise SiteError(f"{where}.vertices", f"building {bid!r} overlaps building {other.id!r}; "
                                "separate them or merge them into one convex building")
        buildings.append(b)

    types = _mapping(data.get("sensor_types", {}), "sensor_types")
    sensors: list[Sensor] = []
    raw_sensors = data.get("sensors")
    if not isinstance(raw_sensors, list) or not raw_sensors:
        raise SiteError("sensors", "must be a non-empty list of {id, kind, building, ...}")
    sensor_ids: set[str] = set()
    for i, raw in enumerate(raw_sensors):
        where = f"sensors[{i}]"
        raw, sid = _entry_id(raw, where, sensor_ids, "sensor")
        kind = raw.get("kind")
        if kind not in (DIRECTIONAL, OMNI):
            raise SiteError(f"{where}.kind", f"must be 'directional' or 'omni', got {kind!r}")
        bid = raw.get("building")
        if bid not in building_ids:
            raise SiteError(f"{where}.building", f"unknown building {bid!r}; known: {', '.join(sorted(building_ids))}")
        defaults = _mapping(types.get(kind, {}), f"sensor_types.{kind}")
        merged = {**defaults, **raw}
        rng = _number(merged, "range", where, positive=True)
        if kind == DIRECTIONAL:
            fov = math.radians(_number(merged, "fov_deg", where, bounds=(0.1, 359.0)))
            psi0 = math.radians(_number(merged, "psi0_deg", where, default=0.0))
            half = math.radians(_number(merged, "half_sweep_deg", where, default=45.0, bounds=(0.0, 177.5)))
            rate = _number(merged, "pan_rate_deg_s", where, default=5.0)
            if rate == 0.0 or half == 0.0:
                period, half = 1.0, 0.0
            else:
                period = 4.0 * half / math.radians(abs(rate))
                half = math.copysign(half, rate)
        else:
            fov, psi0, half, period = 2 * math.pi, 0.0, 0.0, 1.0
        init = None
        if "position" in raw:
            p = _point(raw, "position", where)
            gap = abs(float(next(b for b in buildings if b.id == bid).signed_distance(p)))
            if gap > 1.0:
                raise SiteError(f"{where}.position", f"{p.tolist()} is {gap:.2f} m off the boundary of building "
                                f"{bid!r}; give a point on its edge (within 1 m)")
            init = (float(p[0]), float(p[1]))
        sensors.append(Sensor(id=sid, kind=kind, building=bid, range=rng, fov=fov, psi0=psi0, half_sweep=half,
                              period=period, initial_position=init))

    a = _mapping(data.get("attacker"), "attacker") if "attacker" in data else None
    if a is None:
        raise SiteError("attacker", "is required: {start, goal, max_speed, horizon, steps}")
    mission = Mission(
        start=_point(a, "start", "attacker"),
        goal=_point(a, "goal", "attacker"),
        max_speed=_number(a, "max_speed", "attacker", positive=True),
        horizon=_number(a, "horizon", "attacker", positive=True),
        steps=_number(a, "steps", "attacker", integer=True, bounds=(2, 2000)),
        launch_offset=_number(a, "launch_offset", "attacker", default=0.0),
        clearance=_number(a, "clearance", "attacker", default=1.0, nonnegative=True),
    )
    for key, p in (("start", mission.start), ("goal", mission.goal)):
        if not (bounds[0] <= p[0] <= bounds[1] and bounds[2] <= p[1] <= bounds[3]):
            raise SiteError(f"attacker.{key}", f"{p.tolist()} is outside the map {list(bounds)}")
        for b in buildings:
            if b.signed_distance(p) < mission.clearance:
                raise SiteError(f"attacker.{key}", f"{p.tolist()} is inside building {b.id!r} or closer than "
                                f"clearance {mission.clearance} m to it; move it into open space")
    distance = float(np.linalg.norm(mission.goal - mission.start))
    if distance > mission.max_speed * mission.horizon:
        raise SiteError("attacker.horizon", f"goal is {distance:.1f} m away but max_speed * horizon = "
                        f"{mission.max_speed * mission.horizon:.1f} m; raise horizon or max_speed")

    model = parse_model(data.get("model"))
    return Site(name=name, frame_id=frame_id, bounds=bounds, buildings=tuple(buildings), sensors=tuple(sensors),
                mission=mission, model=model, site_hash=site_hash)


def load_site(path: str | Path) -> Site:
    """Read and validate a site YAML file; raises SiteError naming the bad field."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise SiteError("site", f"cannot read {path}: {exc.strerror}") from None
    try:
        data = yaml.safe_load(raw)
    except yaml.YAMLError as exc:
        raise SiteError("site", f"{path} is not valid YAML: {exc}") from None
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
