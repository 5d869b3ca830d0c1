"""Time-expanded grid search: the near-global attacker path against a fixed placement.

Dynamic programming over (cell, step): V_k(c) = h(c, t_k) + min_m V_{k-1}(c - m), with the
moves m all cell offsets reachable within v_max dt. Cells closer to a building than
clearance + one cell are blocked, so a move between free cells never enters a building
(distance is 1-Lipschitz and a move is at most two cells long). Exact on the grid; the NLP then
refines the path in continuous space.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .model import SensorConstants, headings, sensor_constants, sensor_hazard
from .site import Site, SiteError


@dataclass(frozen=True)
class Grid:
    cell: float  # cell edge [m]
    xs: np.ndarray  # (nx,) cell centres [m]
    ys: np.ndarray  # (ny,) cell centres [m]
    free: np.ndarray  # (ny, nx) bool
    moves: np.ndarray  # (n_moves, 2) integer (dx, dy) offsets in cells


class UnreachableGoal(SiteError):
    """No grid path reaches the goal within the horizon around the buildings: the site's attacker.goal."""

    def __init__(self, problem: str) -> None:
        super().__init__("attacker.goal", problem)

    def __reduce__(self):
        return (UnreachableGoal, (self.problem,))


def default_cell(site: Site) -> float:
    """Half a step's reach, but no finer than 1/200 of the map's longer side [m]."""
    m = site.mission
    x0, x1, y0, y1 = site.bounds
    return max(m.max_speed * m.dt / 2.0, max(x1 - x0, y1 - y0) / 200.0)


def build_grid(site: Site, cell: float | None = None) -> Grid:
    cell = cell or default_cell(site)
    x0, x1, y0, y1 = site.bounds
    nx = max(int(math.floor((x1 - x0) / cell)), 2)
    ny = max(int(math.floor((y1 - y0) / cell)), 2)
    xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    cell = max((x1 - x0) / nx, (y1 - y0) / ny)
    X, Y = np.meshgrid(xs, ys)
    pts = np.stack([X, Y], axis=-1)
    reach = site.mission.max_speed * site.mission.dt / cell
    r = int(math.floor(reach + 1e-9))
    if r < 1:
        raise ValueError(f"grid cell {cell:.3g} m is longer than one step's reach "
                         f"{site.mission.max_speed * site.mission.dt:.3g} m; use a finer cell")
    offsets = np.array([(dx, dy) for dy in range(-r, r + 1) for dx in range(-r, r + 1)
                        if dx * dx + dy * dy <= reach * reach + 1e-9])
    longest = float(np.max(np.linalg.norm(offsets, axis=1))) * cell
    free = np.ones((ny, nx), dtype=bool)
    for b in site.buildings:
        free &= b.signed_distance(pts) >= site.mission.clearance + longest / 2.0
    return Grid(cell=cell, xs=xs, ys=ys, free=free, moves=offsets)


def hazard_field(site: Site, positions: np.ndarray, grid: Grid, consts: SensorConstants | None = None) -> np.ndarray:
    """h(c, t_k) for every cell and steps k = 0..N-1: array (N, ny, nx) [-]."""
    consts = consts or sensor_constants(site)
    times = site.mission.step_times[:-1]
    cos_h, sin_h = headings(consts, times)
    zx = np.broadcast_to(grid.xs[None, None, :], (1, len(grid.ys), len(grid.xs)))
    zy = np.broadcast_to(grid.ys[None, :, None], (1, len(grid.ys), len(grid.xs)))
    total = np.zeros((len(times), len(grid.ys), len(grid.xs)))
    for j in range(len(site.sensors)):
        total += sensor_hazard(zx, zy, positions[j, 0], positions[j, 1], cos_h[j][:, None, None],
                               sin_h[j][:, None, None], j, consts, site)
    return total


def _nearest_free(grid: Grid, p: np.ndarray) -> tuple[int, int]:
    X, Y = np.meshgrid(grid.xs, grid.ys)
    d = (X - p[0]) ** 2 + (Y - p[1]) ** 2
    d[~grid.free] = np.inf
    iy, ix = np.unravel_index(np.argmin(d), d.shape)
    return int(iy), int(ix)


def grid_best_path(site: Site, positions: np.ndarray, grid: Grid | None = None,
                   consts: SensorConstants | None = None) -> tuple[np.ndarray, float]:
    """Cheapest grid path z_0..z_N (start and goal exact) and its grid cost J [-]."""
    grid = grid or build_grid(site)
    m = site.mission
    N = m.steps
    H = hazard_field(site, positions, grid, consts)
    H[:, ~grid.free] = np.inf
    ny, nx = grid.free.shape
    pad = int(np.max(np.abs(grid.moves)))
    sy, sx = _nearest_free(grid, m.start)
    gy, gx = _nearest_free(grid, m.goal)

    value = np.full((ny, nx), np.inf)
    value[sy, sx] = H[0, sy, sx]
    choice = np.zeros((N, ny, nx), dtype=np.int16)
    for k in range(1, N):
        padded = np.pad(value, pad, constant_values=np.inf)
        best = np.full((ny, nx), np.inf)
        arg = np.zeros((ny, nx), dtype=np.int16)
        for i, (dx, dy) in enumerate(grid.moves):
            # predecessor of (y, x) is (y - dy, x - dx)
            cand = padded[pad - dy:pad - dy + ny, pad - dx:pad - dx + nx]
            better = cand < best
            best = np.where(better, cand, best)
            arg = np.where(better, i, arg)
        value = best + H[k]
        choice[k] = arg
    # last hop: z_{N-1} -> goal cell, no hazard at step N
    final_best, final_arg = np.inf, -1
    for i, (dx, dy) in enumerate(grid.moves):
        py, px = gy - dy, gx - dx
        if 0 <= py < ny and 0 <= px < nx and value[py, px] < final_best:
            final_best, final_arg = value[py, px], i
    if not np.isfinite(final_best):
        raise UnreachableGoal("cannot be reached within the horizon at max_speed around the buildings on the "
                              "search lattice; raise attacker.horizon or attacker.max_speed, or open a way to it")
    cells = [(gy, gx)]
    y, x = gy - grid.moves[final_arg][1], gx - grid.moves[final_arg][0]
    for k in range(N - 1, 0, -1):
        cells.append((y, x))
        dx, dy = grid.moves[choice[k, y, x]]
        y, x = y - dy, x - dx
    cells.append((y, x))
    cells.reverse()
    path = np.array([[grid.xs[cx], grid.ys[cy]] for cy, cx in cells])
    path[0] = m.start
    path[-1] = m.goal
    return path, float(final_best)
