"""Random Monte Carlo scenarios with the paper's Table I ranges; one seed gives one site, anywhere.

Where Table I is silent (docs/model.md, "Monte Carlo"): 6-9 buildings, each a convex polygon of
4-7 vertices on a circle of radius 6-14 m, 3 m apart and 15 m from start and goal; start (5, 5),
goal (145, 145); v_max 2.5 m/s, horizon 120 s, N = 60; half-sweep 30-75 deg; p0 = 0.05, sigma = 0.001.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..site import Site, building_from_vertices, parse_site, polygons_overlap


@dataclass(frozen=True)
class ScenarioRanges:
    map_size: float = 150.0  # [m]
    range_min: float = 10.0  # sensor range [m]
    range_max: float = 15.0
    fov_min_deg: float = 10.0
    fov_max_deg: float = 30.0
    sensors_min: int = 5  # per type
    sensors_max: int = 10
    pan_rate_max_deg_s: float = 10.0  # |rate| <= this
    buildings_min: int = 6
    buildings_max: int = 9
    peak_detection: float = 0.05
    sigma: float = 0.001  # the bias detects everywhere; larger values bury placement effects under a floor
    steps: int = 60
    horizon: float = 120.0  # [s]
    max_speed: float = 2.5  # [m/s]

    def validate(self) -> None:
        for lo, hi, name in ((self.range_min, self.range_max, "range"), (self.fov_min_deg, self.fov_max_deg, "fov"),
                             (self.sensors_min, self.sensors_max, "sensors"),
                             (self.buildings_min, self.buildings_max, "buildings")):
            if lo > hi:
                raise ValueError(f"--{name}-min {lo} is larger than --{name}-max {hi}; swap them")
            if lo <= 0:
                raise ValueError(f"--{name}-min must be > 0, got {lo}")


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
