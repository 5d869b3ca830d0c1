"""The busy scene the renderer's benches and its pinned-digest test draw: six prisms of 4-6 sides, 6-18 m high,
scattered over a 100 m square (seeded, so every run draws the same one)."""

from __future__ import annotations

import math

import numpy as np
from segame_sim.world.objects import Prism

CENTRES = ((30, 20), (62, 18), (25, 58), (55, 48), (82, 54), (50, 82))  # [m] of the prisms


def busy_buildings(seed: int = 11) -> list[Prism]:
    rng = np.random.default_rng(seed)
    buildings = []
    for cx, cy in CENTRES:
        r, n = rng.uniform(5, 9), int(rng.integers(4, 7))  # [m] circumradius, sides
        a = np.sort(rng.uniform(0, 2 * math.pi, n))
        buildings.append(Prism(np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)]), rng.uniform(6, 18)))
    return buildings
