"""The 3-D world of a site file: its buildings extruded to their heights, its map as the clutter's area.

Reads the same file the planner solves (one schema, segame_common.site_schema). A non-convex footprint
is refused here too (the renderer's occlusion clip and the wall mounts assume convex buildings); overlaps
are the planner's to report.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from segame_common.bounded_load import load_yaml, read_bounded
from segame_common.site_schema import SiteFile
from segame_common.validation import validate

from .objects import Clutter, Prism

MAX_SITE_BYTES = 1024 * 1024


@dataclass(frozen=True)
class World:
    buildings: tuple[Prism, ...]
    area: tuple[float, float, float, float]  # x_min, x_max, y_min, y_max [m]
    mount_heights: dict[str, float]  # sensor id -> [m] above ground
    site_hash: str  # sha256 of the site file, as the plan carries it
    start: tuple[float, float] = (0.0, 0.0)  # attacker start [m]
    goal: tuple[float, float] = (0.0, 0.0)  # attacker goal [m]
    horizon: float = 1.0  # T_f [s]
    sensor_kinds: dict[str, str] | None = None  # sensor id -> directional | omni
    max_speed: float = 1.0  # [m/s] the attacker's v_max (attacker.max_speed)

    def clutter(self, seed: int) -> Clutter:
        return Clutter(seed=seed, area=self.area)


def convex(footprint: np.ndarray) -> bool:
    """Whether a simple polygon (n, 2) turns one way at every vertex (collinear vertices allowed)."""
    edges = np.roll(footprint, -1, axis=0) - footprint
    turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    scale = 1e-9 * float(np.max(np.abs(edges))) ** 2
    return bool(np.all(turns >= -scale) or np.all(turns <= scale))


def load_world(path: str | Path) -> World:
    """The world of a site file; LoadError or SchemaError (both one line, naming the field) otherwise."""
    raw = read_bounded(path, "site", MAX_SITE_BYTES)
    spec: SiteFile = validate(SiteFile, load_yaml(raw, "site", MAX_SITE_BYTES))
    for i, b in enumerate(spec.buildings):
        if not convex(np.asarray(b.vertices, dtype=float)):
            raise ValueError(f"buildings[{i}].vertices: building {b.id!r} is not convex; the sim (like the planner's "
                             "model) takes convex footprints only: split it into convex buildings")
    buildings = tuple(Prism(np.asarray(b.vertices, dtype=float), b.height) for b in spec.buildings)
    box = spec.map
    a = spec.attacker
    start, goal = a.pairs()[0]
    return World(buildings, (box.x_min, box.x_max, box.y_min, box.y_max),
                 {s.id: s.mount_height for s in spec.sensors}, hashlib.sha256(raw).hexdigest(),
                 tuple(map(float, start)), tuple(map(float, goal)), float(a.horizon),
                 {s.id: s.kind for s in spec.sensors}, float(a.max_speed))
