"""The site file's schema (docs/site-format.md): structure, types, units and sizes, checked by pydantic.

Shared by the planner (which solves the 2-D game on it) and the sim (which builds the 3-D world from it).

What a schema can say is said here: unknown keys, missing keys, numbers that are strings, ids that
are null or lists, non-finite or absurd coordinates, list lengths. What needs geometry (convexity,
overlaps, reachability, mounts on their building) is checked in site.py on the validated data.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

MAX_COORDINATE = 1.0e6  # [m]: 1000 km from the origin; a site is a few km across
MAX_BUILDINGS = 500
MAX_VERTICES = 64
MAX_SENSORS = 200
MAX_STEPS = 2000
MAX_STEP_SENSOR_PRODUCT = 200_000  # N x M: the NLPs' size grows with it
MAX_MISSIONS = 16  # start/goal pairs: each is one attacker NLP and one lattice search per global answer

Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Coordinate = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-MAX_COORDINATE, le=MAX_COORDINATE)]
Positive = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0, le=MAX_COORDINATE)]
NonNegative = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=MAX_COORDINATE)]
Point = tuple[Coordinate, Coordinate]
Identifier = Annotated[str, Field(strict=True, min_length=1, max_length=64)]
Text = Annotated[str, Field(strict=True, max_length=256)]


class Strict(BaseModel):
    """Each model compiles its validator on its first validation, not at import (a CLI that refuses a missing
    file never pays for it); so the defaults below are `model_construct()`, the fields' own defaults unvalidated."""

    model_config = ConfigDict(extra="forbid", frozen=True, defer_build=True)


class MapBox(Strict):
    x_min: Coordinate
    x_max: Coordinate
    y_min: Coordinate
    y_max: Coordinate


class MissionSpec(Strict):
    """Where the intruder enters (`start`, or anywhere on `entry`, a segment of a map edge) and where it ends (`goal`,
    or anywhere inside `goal_region`, a convex polygon)."""

    start: Point | None = None
    entry: tuple[Point, Point] | None = None
    goal: Point | None = None
    goal_region: Annotated[list[Point], Field(min_length=3, max_length=MAX_VERTICES)] | None = None

    @model_validator(mode="after")
    def one_start_and_one_goal(self) -> MissionSpec:
        if (self.start is None) == (self.entry is None):
            raise ValueError("needs start or entry, exactly one of them")
        if (self.goal is None) == (self.goal_region is None):
            raise ValueError("needs goal or goal_region, exactly one of them")
        return self

    def nominal(self) -> tuple[Point, Point]:
        """The start, or the entry's midpoint; the goal, or the mean of the region's vertices (inside it: convex)."""
        start = self.start if self.entry is None else tuple((a + b) / 2.0 for a, b in zip(*self.entry, strict=True))
        goal = self.goal if self.goal_region is None else tuple(
            sum(c) / len(self.goal_region) for c in zip(*self.goal_region, strict=True))
        return start, goal


class AttackerSpec(Strict):
    """One start and goal (`start`, `goal`), or several the intruder chooses from (`missions`); the other keys are
    shared by every mission."""

    start: Point | None = None
    goal: Point | None = None
    missions: Annotated[list[MissionSpec], Field(min_length=1, max_length=MAX_MISSIONS)] | None = None
    max_speed: Positive  # v_max [m/s]
    horizon: Positive  # T_f [s]
    steps: Annotated[int, Field(strict=True, ge=2, le=MAX_STEPS)]  # N
    launch_offset: Number = 0.0  # time of z_0 after the schedule epoch [s]
    clearance: NonNegative = 1.0  # from building walls [m]

    @model_validator(mode="after")
    def one_way_to_give_the_missions(self) -> AttackerSpec:
        if self.missions is None and (self.start is None or self.goal is None):
            raise ValueError("needs start and goal, or a list of missions")
        if self.missions is not None and (self.start is not None or self.goal is not None):
            raise ValueError("give start and goal or missions, not both")
        return self

    def pairs(self) -> list[tuple[Point, Point]]:
        """Every mission's nominal (start, goal) in the file's order (MissionSpec.nominal): what the sim and the red
        team fly."""
        return [m.nominal() for m in self.mission_specs()]

    def mission_specs(self) -> list[MissionSpec]:
        """Every mission the intruder may choose, in the file's order."""
        if self.missions is None:
            return [MissionSpec.model_construct(start=self.start, goal=self.goal, entry=None, goal_region=None)]
        return list(self.missions)


class SensorDefaults(Strict):
    range: Positive | None = None  # [m]
    fov_deg: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.1, le=359.0)] | None = None
    half_sweep_deg: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=177.5)] | None = None
    psi0_deg: Number | None = None  # sweep centre, CCW from +x [deg]
    pan_rate_deg_s: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-360.0, le=360.0)] | None = None
    phase_deg: Number | None = None  # sweep phase phi: psi = psi0 + (2 dpsi / pi) asin(sin(2 pi t / T + phi)) [deg]


class SensorTypes(Strict):
    directional: SensorDefaults = SensorDefaults.model_construct()
    omni: SensorDefaults = SensorDefaults.model_construct()


class BuildingSpec(Strict):
    id: Identifier
    vertices: Annotated[list[Point], Field(min_length=3, max_length=MAX_VERTICES)]
    height: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0, le=1000.0)] = 10.0  # [m], sim only
    # the parts of its edges a sensor may be mounted on (default: every edge); each segment on one edge
    mountable: Annotated[list[tuple[Point, Point]], Field(max_length=MAX_VERTICES * 4)] | None = None


class SensorSpec(SensorDefaults):
    id: Identifier
    kind: Literal["directional", "omni"]
    building: Identifier
    position: Point | None = None  # optional initial mount, on the building's boundary
    mount_height: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=1000.0)] = 4.0  # [m] above ground
    fixed: Annotated[bool, Field(strict=True)] = False  # already installed: stays at `position`


Separation = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=1000.0)]  # [m]


class TypeMounting(Strict):
    min_separation: Separation | None = None  # [m]; None: mounting.min_separation
    max_per_building: Annotated[int, Field(strict=True, ge=0, le=MAX_SENSORS)] | None = None  # None: no limit


class PerTypeMounting(Strict):
    directional: TypeMounting = TypeMounting.model_construct()
    omni: TypeMounting = TypeMounting.model_construct()


class MountingSpec(Strict):
    """Rules a placement keeps (segame_planner/mounting.py); two sensors stay max(their types') apart."""

    min_separation: Separation = 1.0  # [m] between any two sensors
    per_type: PerTypeMounting = PerTypeMounting.model_construct()


# [deg/s]; the floor keeps a sweep period 4 dpsi / rate (and its square in the gradient) finite: 90 deg at 0.01 deg/s
# is a period of 10 h, far beyond any mission
PanRate = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.01, le=360.0)]


class ScheduleSpec(Strict):
    """Whether the defender chooses each directional sensor's sweep too (segame_planner/schedules.py), within
    the pan speeds the cameras' driver can hold (docs/ptz.md: the RLC-823A's levels 1-5 pan 1.5-7.8 deg/s)."""

    optimise: Annotated[bool, Field(strict=True)] = False
    min_pan_rate_deg_s: PanRate = 1.5  # slowest speed level: below it the camera would stop and go
    max_pan_rate_deg_s: PanRate = 7.8  # fastest speed level (uncalibrated RLC-823A figures)
    min_half_sweep_deg: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.1, le=89.0)] = 5.0


class GeodeticOrigin(Strict):
    """WGS84 position of the map origin; map x points east and y north there (vehicles flying GPS use it)."""

    latitude_deg: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=-90.0, lt=90.0)]
    longitude_deg: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-180.0, le=180.0)]
    height_m: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-1000.0, le=10000.0)] = 0.0  # ellipsoidal


class SiteFile(Strict):
    name: Text = "site"
    frame_id: Identifier = "map"
    map: MapBox
    geodetic_origin: GeodeticOrigin | None = None  # optional, for vehicles that fly WGS84
    attacker: AttackerSpec
    model: dict = {}  # ModelParams' own schema (site.py) checks it
    sensor_types: SensorTypes = SensorTypes.model_construct()
    mounting: MountingSpec = MountingSpec.model_construct()
    schedules: ScheduleSpec = ScheduleSpec.model_construct()
    buildings: Annotated[list[BuildingSpec], Field(min_length=1, max_length=MAX_BUILDINGS)]
    sensors: Annotated[list[SensorSpec], Field(min_length=1, max_length=MAX_SENSORS)]
