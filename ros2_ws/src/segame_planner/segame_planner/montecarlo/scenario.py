"""Random Monte Carlo scenarios with the paper's Table I ranges; one seed gives one site, anywhere.

Where Table I is silent (docs/model.md, "Monte Carlo"): 6-9 buildings, each a convex polygon of
4-7 vertices on a circle of radius 6-14 m, 3 m apart and 15 m from start and goal; start (5, 5),
goal (145, 145); v_max 2.5 m/s, horizon 120 s, N = 60; half-sweep 30-75 deg; p0 = 0.05, sigma = 0.001.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Annotated

import numpy as np
from pydantic import ConfigDict, Field, with_config
from segame_common.site_schema import MAX_STEPS
from segame_common.validation import validate

from ..site import Site, SiteError, building_from_vertices, parse_site, polygons_overlap


def _real(low: float, high: float, *, open_low: bool = False):
    bound = {"gt": low} if open_low else {"ge": low}
    return Annotated[float, Field(strict=True, allow_inf_nan=False, le=high, **bound)]


def _count(low: int, high: int):
    return Annotated[int, Field(strict=True, ge=low, le=high)]


@with_config(ConfigDict(extra="forbid"))
@dataclass(frozen=True)
class ScenarioRanges:
    """What varies between trials; the types bound each setting (the CLI flag is --<name with dashes>)."""

    map_size: _real(40.0, 10_000.0) = 150.0  # [m]; start and goal sit 5 m in from the corners
    range_min: _real(0.0, 1000.0, open_low=True) = 10.0  # sensor range [m]
    range_max: _real(0.0, 1000.0, open_low=True) = 15.0
    fov_min_deg: _real(0.1, 359.0) = 10.0
    fov_max_deg: _real(0.1, 359.0) = 30.0
    sensors_min: _count(1, 100) = 5  # per type
    sensors_max: _count(1, 100) = 10
    pan_rate_max_deg_s: _real(0.0, 360.0, open_low=True) = 10.0  # |rate| <= this
    buildings_min: _count(1, 100) = 6
    buildings_max: _count(1, 100) = 9
    peak_detection: _real(1e-9, 0.999) = 0.05
    sigma: _real(0.0, 1.0) = 0.001  # the bias detects everywhere; larger values bury placement effects
    steps: _count(2, MAX_STEPS) = 60
    horizon: _real(0.0, 1e6, open_low=True) = 120.0  # [s]
    max_speed: _real(0.0, 1e3, open_low=True) = 2.5  # [m/s]

    def validate(self) -> None:
        """Each setting against its bounds, then min <= max; errors name the command-line flag."""
        try:
            validate(ScenarioRanges, asdict(self), error=SiteError)
        except SiteError as exc:
            raise SiteError("--" + exc.field.replace("_", "-"), exc.problem) from None
        for lo, hi, name in ((self.range_min, self.range_max, "range"), (self.fov_min_deg, self.fov_max_deg, "fov"),
                             (self.sensors_min, self.sensors_max, "sensors"),
                             (self.buildings_min, self.buildings_max, "buildings")):
            if lo > hi:
                raise SiteError(f"--{name}-min", f"{lo} is larger than --{name}-max {hi}; swap them")


# Table I sites no test, tuning or earlier study used: the benches' held-out set (scripts/bench/bench_solver.py
# --held-out, scripts/bench/check_global_attacker.py --held-out). Keep them out of everything else, or they stop
# being held out. TUNING_SEEDS were the held-out set before the occluded solve was tuned on them (issue 39);
# SPENT_SEEDS were held-out sets after them, each run and read, so no longer unseen (docs/benchmarks.md).
HELD_OUT_SEEDS = range(95001, 95021)
SPENT_SEEDS = (*range(39001, 39021), *range(59001, 59021), *range(83001, 83021), *range(85001, 85021),
               *range(87001, 87021), *range(89001, 89021), *range(91001, 91021), *range(93001, 93021))
TUNING_SEEDS = range(9001, 9021)


def scenario_dict(seed: int, ranges: ScenarioRanges = ScenarioRanges()) -> dict:
    """The site mapping of trial `seed` (same seed, same site)."""
    rng = np.random.default_rng([seed, 20261213])
    L = ranges.map_size
    start, goal = np.array([5.0, 5.0]), np.array([L - 5.0, L - 5.0])
    n_buildings = int(rng.integers(ranges.buildings_min, ranges.buildings_max + 1))
    buildings = []
    attempts = 0
    while len(buildings) < n_buildings and attempts < 2000:
        attempts += 1
        r = rng.uniform(6.0, 14.0)
        c = rng.uniform(r + 2.0, L - r - 2.0, 2)
        if min(np.linalg.norm(c - start), np.linalg.norm(c - goal)) < r + 15.0:
            continue
        n = int(rng.integers(4, 8))
        ang = np.sort(rng.uniform(0.0, 2 * math.pi, n))
        gaps = np.diff(np.concatenate([ang, [ang[0] + 2 * math.pi]]))
        if np.min(gaps) < 0.3 or np.max(gaps) > 2.5:  # no slivers; the centre stays well inside
            continue
        verts = c + r * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        b = building_from_vertices(f"b{len(buildings)}", verts, "generated")
        centroid = verts.mean(axis=0)
        spread = verts - centroid
        grown_verts = centroid + spread * (1.0 + 3.0 / np.linalg.norm(spread, axis=1, keepdims=True))
        grown = building_from_vertices("grown", grown_verts, "generated")  # contains b, >= 3 m larger
        if any(polygons_overlap(grown, o) for o in buildings):
            continue
        buildings.append(b)
    rng_r = rng.uniform(ranges.range_min, ranges.range_max)
    fov = rng.uniform(ranges.fov_min_deg, ranges.fov_max_deg)
    sensors = []
    for kind, count in (("directional", int(rng.integers(ranges.sensors_min, ranges.sensors_max + 1))),
                        ("omni", int(rng.integers(ranges.sensors_min, ranges.sensors_max + 1)))):
        for i in range(count):
            s = {"id": f"{kind[0]}{i}", "kind": kind, "building": buildings[int(rng.integers(len(buildings)))].id}
            if kind == "directional":
                rate = rng.uniform(-ranges.pan_rate_max_deg_s, ranges.pan_rate_max_deg_s)
                s.update(psi0_deg=float(np.degrees(rng.uniform(0, 2 * math.pi))),
                         half_sweep_deg=float(rng.uniform(30.0, 75.0)), pan_rate_deg_s=float(rate) or 1.0)
            sensors.append(s)
    return {
        "name": f"montecarlo-{seed}",
        "map": {"x_min": 0.0, "x_max": L, "y_min": 0.0, "y_max": L},
        "attacker": {"start": start.tolist(), "goal": goal.tolist(), "max_speed": ranges.max_speed,
                     "horizon": ranges.horizon, "steps": ranges.steps, "clearance": 1.0},
        "model": {"peak_detection": ranges.peak_detection, "sigma": ranges.sigma},
        "sensor_types": {"directional": {"range": float(rng_r), "fov_deg": float(fov)},
                         "omni": {"range": float(rng_r)}},
        "buildings": [{"id": b.id, "vertices": b.vertices.tolist()} for b in buildings],
        "sensors": sensors,
    }


def scenario(seed: int, ranges: ScenarioRanges = ScenarioRanges()) -> Site:
    return parse_site(scenario_dict(seed, ranges), site_hash=f"montecarlo-{seed}")
