"""An attacker best response written apart from the solver, to check claims made with the solver's own.

It reads only documented formats: the site YAML (map, buildings, mission) and a solution JSON
(sensor positions and model constants, docs/solution-format.md), evaluates the detection model
from those numbers in plain numpy, and searches a space-time lattice exhaustively by dynamic
programming: cell size v_max dt / `moves_per_step`, every move of length <= v_max dt (any angle,
not 8 or 13 directions), cells within the clearance of a building forbidden. The result is the
cheapest lattice path; as the lattice refines it approaches the global attacker best response.
"""

from __future__ import annotations

import math

import numpy as np


def _distance_to_polygon(px: np.ndarray, py: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Signed distance of points to a convex polygon [m] (negative inside)."""
    best = np.full(px.shape, np.inf)
    inside = np.ones(px.shape, dtype=bool)
    area2 = sum(vertices[i - 1, 0] * vertices[i, 1] - vertices[i, 0] * vertices[i - 1, 1] for i in range(len(vertices)))
    orientation = 1.0 if area2 > 0 else -1.0
    for i in range(len(vertices)):
        ax, ay = vertices[i]
        bx, by = vertices[(i + 1) % len(vertices)]
        ex, ey = bx - ax, by - ay
        s = np.clip(((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey), 0.0, 1.0)
        best = np.minimum(best, np.hypot(px - ax - s * ex, py - ay - s * ey))
        inside &= orientation * (ex * (py - ay) - ey * (px - ax)) >= 0.0
    return np.where(inside, -best, best)


def step_probability(px: np.ndarray, py: np.ndarray, t: float, doc: dict) -> np.ndarray:
    """K(z, S, t) of the solution file's model over a grid of points (paper eqs. 15-18)."""
    m = doc["model"]
    survive = np.ones(px.shape)
    for s in doc["sensors"]:
        dx, dy = px - s["position"][0], py - s["position"][1]
        d2 = dx * dx + dy * dy
        k = m["peak_detection"] * (1.0 / (s["alpha"] * d2 + 1.0) + m["sigma"]) / (1.0 + m["sigma"])
        if s["kind"] == "directional":
            u = 2.0 * math.pi * t / s["period"] + s.get("phase", 0.0)  # files before phases were written have none
            psi = s["psi0"] + 2.0 * s["half_sweep"] / math.pi * math.asin(math.sin(u))
            cos_g = (dx * math.cos(psi) + dy * math.sin(psi)) / np.sqrt(d2 + 1e-6)
            with np.errstate(over="ignore"):  # far outside a narrow FOV exp overflows to inf: k = 0 there
                k = k / (1.0 + np.exp(-s["sharpness"] * (cos_g - math.cos(s["fov"] / 2.0))))
        survive *= 1.0 - k
    return 1.0 - survive


def lattice_attacker(site_doc: dict, solution_doc: dict, moves_per_step: int = 4) -> float:
    """Smallest P_d over lattice paths from start to goal in the horizon (start and goal on the lattice)."""
    mission, box = site_doc["attacker"], site_doc["map"]
    steps, reach = int(mission["steps"]), mission["max_speed"] * mission["horizon"] / mission["steps"]
    cell = reach / moves_per_step
    xs = np.arange(box["x_min"], box["x_max"] + 1e-9, cell)
    ys = np.arange(box["y_min"], box["y_max"] + 1e-9, cell)
    px, py = np.meshgrid(xs, ys)
    blocked = np.zeros(px.shape, dtype=bool)
    for b in site_doc["buildings"]:
        blocked |= _distance_to_polygon(px, py, np.asarray(b["vertices"], float)) < mission.get("clearance", 0.0)
    start, goal = ((int(round((p[1] - box["y_min"]) / cell)), int(round((p[0] - box["x_min"]) / cell)))
                   for p in (mission["start"], mission["goal"]))
    r = moves_per_step
    moves = [(dy, dx) for dy in range(-r, r + 1) for dx in range(-r, r + 1) if dx * dx + dy * dy <= r * r + 1e-9]
    dt = mission["horizon"] / steps
    t0 = mission.get("launch_offset", 0.0)
    cost = np.full(px.shape, np.inf)
    cost[start] = -math.log1p(-step_probability(px[start], py[start], t0, solution_doc))
    for k in range(1, steps + 1):
        moved = np.full(px.shape, np.inf)
        ny, nx = px.shape
        for dy, dx in moves:
            src = cost[max(0, -dy):ny - max(0, dy), max(0, -dx):nx - max(0, dx)]
            dst = moved[max(0, dy):ny - max(0, -dy), max(0, dx):nx - max(0, -dx)]
            np.minimum(dst, src, out=dst)
        moved[blocked] = np.inf
        if k < steps:  # the hazard of step k is taken at z_k; z_N, the goal, adds none
            moved -= np.log1p(-step_probability(px, py, t0 + k * dt, solution_doc))
        cost = moved
    return float(-math.expm1(-cost[goal]))
