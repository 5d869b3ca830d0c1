"""Time-expanded lattice search: the global attacker path against a fixed placement.

Dynamic programming over (cell, step):
    V_0(start) = h(start, t_0),   V_k(c) = h(c, t_k) + min_{m allowed at c} V_{k-1}(c - m)
The moves m are every cell offset no longer than v_max dt, so with a cell of v_max dt / r the
attacker flies any heading: after many steps its reachable set is the convex hull of the moves,
whose narrowest radius is 0.949 v_max (r = 5, 81 moves), 0.884 (r = 4, 49 moves) or 0.894 (r = 3,
29 moves), where 8 or 13 fixed moves give 0.71 v_max on the diagonals. r is a whole number, so the
moves along the axes, (r, 0) and (0, r), fly at v_max: a way along a map edge or a street at full
speed is on the lattice (r^2 = 18, whose hull is 0.943 v_max everywhere, flies the axes at 0.943 v_max
only, and missed such a way on a held-out site). A move is allowed at c only when the segment c - m -> c keeps the
clearance from every building, tested exactly (geodesic.segments_clear, where the ends' own
clearances d_a + d_b >= |m| + 2 clearance do not already prove it), so every lattice path is
flyable as it is. The lattice is laid so that the start is a cell centre; the last step goes from a
cell to the exact goal. The spacing is the finest of those r whose work N x cells x moves fits
LATTICE_BUDGET (r = 3 when none does, memory permitting). Exact on the lattice (test_responses
brute-forces a small one); the NLP then polishes the path in continuous space
(bilevel.GameSolver.global_attacker).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .clearance import NEAREST_BUILDING_SMOOTHING, nearest_building_bound
from .geodesic import point_clearances, segments_clear, shortest_path, timed_along
from .model import (
    TINY_DISTANCE_SQ,
    SensorConstants,
    cumulative_hazard,
    fov_factor,
    headings,
    placement_constants,
    sensor_constants,
    sight_line_visibility_near,
    static_detection,
    step_hazard,
)
from .site import Mission, Site, SiteError

LATTICE_BUDGET = 1.2e8  # lattice moves examined per search, N x cells x moves: r = 5 on Table I sites [-]
REACH_IN_CELLS_SQ = (25, 16, 9)  # r^2 for a cell of v_max dt / r, whole r, finest first
LATTICE_MEMORY = 4e7  # N x cells at most: the DP keeps V_k of every step (8 bytes each) [-]
WAY_SEARCH_BUDGET = 60.0  # [s] for the way around the buildings when the lattice cannot arrive
FOV_UNDERFLOW = 44.0  # model.sigmoid(x) = (1 + tanh(x / 2)) / 2 is exactly 0 for x <= -44: tanh(-22) rounds to -1
COARSEST_REACH_IN_CELLS_SQ = 2  # 9 moves, 0.71 v_max on the axes: only when r = 3 does not fit in memory


@dataclass(frozen=True)
class Grid:
    cell: float  # cell edge [m]
    xs: np.ndarray  # (nx,) cell centres [m]
    ys: np.ndarray  # (ny,) cell centres [m]
    free: np.ndarray  # (ny, nx) bool: at least the clearance from every building
    moves: np.ndarray  # (n_moves, 2) integer (dx, dy) offsets in cells
    allowed: np.ndarray  # (n_moves, ny, nx) bool: move i may end at the cell (segment clear, both ends free)
    start: tuple[int, int]  # (iy, ix) of the (nominal) start, a cell centre
    sources: np.ndarray  # flat indices of the cells a path may start at: the start's, or every one on the entry
    goal_cells: np.ndarray  # flat indices of the cells from which the goal (region) is one clear step away
    goal_points: np.ndarray  # (len(goal_cells), 2) where each of them ends: the goal, or its nearest region point [m]
    exceptions: LatticeExceptions  # the cells where a disallowed move would matter (_forward)


@dataclass(frozen=True)
class LatticeExceptions:
    """The free cells with a move that is not allowed although it leaves a cell a path can hold (a free cell or
    a start cell): a segment between two free cells that clips a building's clearance. Everywhere else the minimum
    over all moves is the minimum over the allowed ones (_forward)."""

    cells: np.ndarray  # (n, 2) (iy, ix)
    sources: np.ndarray  # (n, moves) flat index of each move's source cell in the search's bordered array
    barrier: np.ndarray  # (n, moves) 0 where the move is allowed, +inf where not

    @classmethod
    def of(cls, free: np.ndarray, allowed: np.ndarray, moves: np.ndarray, sources: np.ndarray) -> LatticeExceptions:
        ny, nx = free.shape
        r = int(np.abs(moves).max())
        holdable = free.copy()
        holdable.reshape(-1)[sources] = True
        bordered = np.zeros((ny + 2 * r, nx + 2 * r), dtype=bool)
        bordered[r:r + ny, r:r + nx] = holdable
        matters = np.zeros((ny, nx), dtype=bool)
        for (dx, dy), ok in zip(moves, allowed, strict=True):
            source = bordered[r - dy:r - dy + ny, r - dx:r - dx + nx]
            matters |= source & ~ok
        matters &= free
        iy, ix = np.nonzero(matters)
        sources = (iy[:, None] - moves[None, :, 1] + r) * (nx + 2 * r) + (ix[:, None] - moves[None, :, 0] + r)
        barrier = np.where(allowed[:, iy, ix].T, 0.0, np.inf)
        return cls(np.column_stack([iy, ix]), sources, barrier)

    def within(self, y0: int, y1: int, x0: int, x1: int) -> np.ndarray:
        """Which of the cells lie in rows y0..y1-1 and columns x0..x1-1."""
        iy, ix = self.cells[:, 0], self.cells[:, 1]
        return (iy >= y0) & (iy < y1) & (ix >= x0) & (ix < x1)


def lattice_moves(moves_per_step: float) -> np.ndarray:
    """Integer offsets (dx, dy) no longer than `moves_per_step` cells."""
    r = int(math.floor(moves_per_step + 1e-9))
    return np.array([(dx, dy) for dy in range(-r, r + 1) for dx in range(-r, r + 1)
                     if dx * dx + dy * dy <= moves_per_step * moves_per_step + 1e-9])


def default_cell(site: Site) -> float:
    """v_max dt / r for the finest r of REACH_IN_CELLS_SQ whose search fits LATTICE_BUDGET, else the
    coarsest of them when it fits LATTICE_MEMORY [m]."""
    m = site.mission
    x0, x1, y0, y1 = site.bounds
    reach = m.max_speed * m.dt
    for r_sq in REACH_IN_CELLS_SQ:
        cells = (x1 - x0) * (y1 - y0) / (reach * reach / r_sq)
        if m.steps * cells * len(lattice_moves(math.sqrt(r_sq))) <= LATTICE_BUDGET:
            return reach / math.sqrt(r_sq)
    if m.steps * cells <= LATTICE_MEMORY:
        return reach / math.sqrt(REACH_IN_CELLS_SQ[-1])
    return reach / math.sqrt(COARSEST_REACH_IN_CELLS_SQ)


def _axis(lo: float, hi: float, through: float, cell: float) -> np.ndarray:
    """Cell centres lo <= x <= hi spaced `cell` apart, one of them at `through`."""
    first = through - math.floor((through - lo) / cell + 1e-9) * cell
    return first + cell * np.arange(int(math.floor((hi - first) / cell + 1e-9)) + 1)


def build_grid(site: Site, cell: float | None = None) -> Grid:
    m = site.mission
    reach = m.max_speed * m.dt
    cell = cell or default_cell(site)
    if cell > reach:
        raise SiteError("options.grid_cell", f"{cell:.3g} m is longer than one step's reach v_max dt = {reach:.3g} m; "
                        "give a finer cell or 0 (chosen from the site)")
    x0, x1, y0, y1 = site.bounds
    xs, ys = _axis(x0, x1, m.start[0], cell), _axis(y0, y1, m.start[1], cell)
    X, Y = np.meshgrid(xs, ys)
    pts = np.column_stack([X.ravel(), Y.ravel()])
    clearances = point_clearances(pts, site.buildings, cap=m.clearance + reach).reshape(X.shape)
    free = (clearances >= m.clearance) & _inside_smooth_bound(site, pts).reshape(X.shape)
    moves = lattice_moves(reach / cell)
    allowed = _allowed(site, pts, clearances, free, moves, cell)
    start = (int(np.argmin(np.abs(ys - m.start[1]))), int(np.argmin(np.abs(xs - m.start[0]))))
    sources = np.array([start[0] * len(xs) + start[1]])
    if m.entry is not None:  # the cell centres on the entry (the lattice's axis on its edge runs through the start)
        lo, hi = m.start_box()
        sources = np.flatnonzero(np.all((pts >= lo - 1e-9) & (pts <= hi + 1e-9), axis=1))
    ends = _goal_points(m, pts)
    near_goal = np.flatnonzero(free.ravel() & (np.linalg.norm(pts - ends, axis=1) <= reach + 1e-9))
    near_goal = near_goal[segments_clear(pts[near_goal], ends[near_goal], site.buildings, m.clearance)]
    return Grid(cell=cell, xs=xs, ys=ys, free=free, moves=moves, allowed=allowed, start=start, sources=sources,
                goal_cells=near_goal, goal_points=ends[near_goal],
                exceptions=LatticeExceptions.of(free, allowed, moves, sources))


def _goal_points(mission: Mission, pts: np.ndarray) -> np.ndarray:
    """Where a path whose last cell is each of `pts` ends: the goal, or the nearest point of the goal region (the
    cell itself inside it; z_N adds nothing to J, so any point of the region in reach serves)."""
    region = mission.goal_region
    if region is None:
        return np.repeat(mission.goal[None], len(pts), axis=0)
    inside = region.signed_distance(pts) <= 0.0
    return np.where(inside[:, None], pts, region.nearest_on_boundary(pts)[0])


def _distance_to_goal(mission: Mission, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Distance of points to the goal, or to the goal region (0 inside it) [m]."""
    if mission.goal_region is None:
        return np.hypot(px - mission.goal[0], py - mission.goal[1])
    pts = np.stack([px, py], axis=-1)
    return np.linalg.norm(pts - _goal_points(mission, pts.reshape(-1, 2)).reshape(pts.shape), axis=-1)


def _distance_to_start(mission: Mission, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Distance of points to the start, or to the entry segment [m]."""
    a, b = mission.start_segment()
    e = b - a
    t = np.zeros(px.shape) if not np.any(e) else np.clip(((px - a[0]) * e[0] + (py - a[1]) * e[1]) / np.dot(e, e),
                                                             0.0, 1.0)
    return np.hypot(px - a[0] - t * e[0], py - a[1] - t * e[1])


def _inside_smooth_bound(site: Site, pts: np.ndarray) -> np.ndarray:
    """Points where the attacker NLP's smooth clearance bound (clearance.py) holds too: that bound closes
    gaps between buildings a little wider than 2 clearance, and a lattice path through one starts the
    NLP where no path near it is feasible (it ends Infeasible_Problem_Detected)."""
    if not site.buildings:
        return np.ones(len(pts), dtype=bool)
    eps = site.model.boundary_epsilon
    bound = nearest_building_bound(pts[:, 0], pts[:, 1], site.buildings, eps, eps * NEAREST_BUILDING_SMOOTHING)
    return bound.value >= site.mission.clearance


def _allowed(site: Site, pts: np.ndarray, clearances: np.ndarray, free: np.ndarray, moves: np.ndarray,
             cell: float) -> np.ndarray:
    """Where each move (dx, dy) may end (n_moves, ny, nx): its end free, its start at the exact clearance (the
    mission's start may lie where only the NLP's smooth bound fails; every other cell a path holds is free) and
    the segment clear of every building (exact).

    A point of the segment a -> b is within s of a and within L - s of b, so it is at least
    (d_a + d_b - L) / 2 from every building: where d_a + d_b >= L + 2 clearance the segment is clear
    without the exact test, which is left for the cells near a building; one test takes every move's segments
    (its cost is mostly per call and per building)."""
    ny, nx = clearances.shape
    clearance = site.mission.clearance
    allowed = np.empty((len(moves), ny, nx), dtype=bool)
    tested = []  # (move, the cells whose segment the exact test decides)
    for i, (dx, dy) in enumerate(moves.tolist()):
        before = np.full_like(clearances, -np.inf)  # clearance of the cell the move starts from, -inf off the map
        before[max(0, dy):ny + min(0, dy), max(0, dx):nx + min(0, dx)] = \
            clearances[max(0, -dy):ny - max(0, dy), max(0, -dx):nx - max(0, dx)]
        allowed[i] = (before >= clearance) & free
        if site.buildings and (dx or dy):
            length = cell * math.hypot(dx, dy)
            tested.append((i, np.flatnonzero(allowed[i].ravel() & (before + clearances < length + 2.0 * clearance
                                                                     ).ravel())))
    if tested:
        ends = np.concatenate([pts[flat] for _, flat in tested])
        clear = segments_clear(np.concatenate([pts[flat] - cell * moves[i] for i, flat in tested]), ends,
                               site.buildings, clearance)
        by_move, at = allowed.reshape(len(moves), -1), 0
        for i, flat in tested:
            by_move[i, flat[~clear[at:at + len(flat)]]] = False
            at += len(flat)
    return allowed


def hazard_field(site: Site, positions: np.ndarray, grid: Grid, consts: SensorConstants | None = None,
                 windows: list[tuple[slice, slice]] | None = None) -> np.ndarray:
    """h(c, t_k) for every cell and steps k = 0..N-1: array (N, ny, nx) [-].

    The model's own pieces (model.sensor_hazard), with what does not change with time taken once per
    sensor: an omni sensor's hazard, a directional one's range factor and bearing to every cell. With
    `windows` (rows, columns per step, as the search passes them) a directional sensor is evaluated only at the
    cells a path that arrives in time can hold at that step (_holdable_cells); the other cells hold the omni
    sensors' hazard alone (a path through them never reaches the goal, so the search's answer never reads them).
    With occlusion, a directional sensor's sight lines are traced only to the cells its field of view reaches at
    some step: elsewhere Psi is exactly 0 (the sigmoid underflows some 35 deg off a narrow view), and so is K
    whatever V is; with `windows`, an omni sensor's only to the cells held at some step (the others hold V = 1).
    """
    consts = placement_constants(consts or sensor_constants(site), positions)
    cos_h, sin_h = headings(consts, site.mission.step_times[:-1])
    zx, zy = (axis.ravel() for axis in np.meshgrid(grid.xs, grid.ys))
    steps = cos_h.shape[1]
    every = np.arange(zx.size)
    cells = [every] * steps if windows is None else _holdable_cells(grid, site, windows)
    total = np.zeros((steps, zx.size))
    still = np.zeros(zx.shape)  # the omni sensors' hazard, the same at every step
    held = None  # with `windows`, the cells held at some step: an omni sensor's sight lines are traced to these only
    if windows is not None and site.model.occlusion and site.buildings:
        held = np.zeros(zx.shape, dtype=bool)
        for at in cells:
            held[at] = True
    for j in range(len(site.sensors)):
        sx, sy = positions[j, 0], positions[j, 1]
        dx, dy = zx - sx, zy - sy
        dist_sq = dx * dx + dy * dy
        if not consts.directional[j]:
            still += step_hazard(static_detection(dist_sq, sx, sy, zx, zy, j, consts, site,
                                                  visibility=_visibility(site, sx, sy, zx, zy, held)))
            continue
        norm = np.sqrt(dist_sq + TINY_DISTANCE_SQ)
        ux, uy = dx / norm, dy / norm
        off_view = float(consts.cos_half_fov[j]) - FOV_UNDERFLOW / float(consts.sharpness[j])
        fov = [_in_view(ux[at] * cos_h[j, step] + uy[at] * sin_h[j, step], at, off_view, j, consts)
               for step, at in enumerate(cells)]
        seen = None
        if site.model.occlusion and site.buildings:
            seen = np.zeros(zx.shape, dtype=bool)
            for near, f in fov:
                seen[near[f > 0.0]] = True
        k = static_detection(dist_sq, sx, sy, zx, zy, j, consts, site, visibility=_visibility(site, sx, sy, zx, zy,
                                                                                              seen))
        for step, (near, f) in enumerate(fov):
            total[step, near] += step_hazard(k[near] * f)
    total += still
    return total.reshape(steps, len(grid.ys), len(grid.xs))


def _holdable_cells(grid: Grid, site: Site, windows: list[tuple[slice, slice]]) -> list[np.ndarray]:
    """Per step k, the flat indices of the cells of window k that a lattice path arriving in time can hold at t_k:
    free (or a start cell), within k reaches of the start (or entry) and N - k reaches of the goal (or region)
    (every move, the last to the goal included, is at most v_max dt long). A cell a path holds just before one of
    these is one of the previous step's (within one reach of it), so the search's values on them, its answer and the
    path it backtracks depend on these cells alone."""
    m = site.mission
    reach, ny, nx = m.max_speed * m.dt, len(grid.ys), len(grid.xs)
    zx, zy = np.meshgrid(grid.xs, grid.ys)
    slack = 1e-6  # [steps]: a move may exceed v_max dt by its rounding (lattice_moves, build_grid's 1e-9)
    if m.entry is None:
        first = np.ceil(np.hypot(zx - grid.xs[grid.start[1]], zy - grid.ys[grid.start[0]]) / reach - slack)
    else:
        first = np.ceil(_distance_to_start(m, zx, zy) / reach - slack)
    last = m.steps - np.ceil(_distance_to_goal(m, zx, zy) / reach - slack)
    holdable = grid.free.copy()
    holdable.reshape(-1)[grid.sources] = True
    first[~holdable] = np.inf
    cells = []
    for k, (rows, cols) in enumerate(windows):
        y0, x0 = rows.indices(ny)[0], cols.indices(nx)[0]
        iy, ix = np.nonzero((first[rows, cols] <= k) & (last[rows, cols] >= k))
        cells.append((iy + y0) * nx + (ix + x0))
    return cells


def _in_view(cos_gamma: np.ndarray, at: np.ndarray, off_view: float, j: int,
             consts: SensorConstants) -> tuple[np.ndarray, np.ndarray]:
    """Of the cells `at` (flat indices) with these cos_gamma, the ones where cos_gamma > off_view, and fov_factor
    there: elsewhere the sigmoid's argument is below -FOV_UNDERFLOW and its value exactly 0, and so is the step's
    hazard (-log1p(-0) adds nothing), so the sigmoid and the hazard are taken only at the cells in or near the view."""
    near = cos_gamma > off_view
    return at[near], fov_factor(cos_gamma[near], j, consts)


def _visibility(site: Site, sx: float, sy: float, zx: np.ndarray, zy: np.ndarray,
                where: np.ndarray | None = None) -> np.ndarray | None:
    """V of the sight lines from (sx, sy) to the cells (zx, zy) where `where` holds (all when None), 1 elsewhere;
    None without occlusion (model.static_detection then has no V)."""
    if not (site.model.occlusion and site.buildings):
        return None
    if where is None:
        return sight_line_visibility_near(sx, sy, zx, zy, site.buildings, site.model)
    out = np.ones(zx.shape)
    out[where] = sight_line_visibility_near(sx, sy, zx[where], zy[where], site.buildings, site.model)
    return out


def _window(grid: Grid, site: Site, k: int, steps: int) -> tuple[slice, slice]:
    """Rows and columns of the cells a path can hold at step k: within k reaches of the start (or entry) and
    steps - k reaches of the goal (or region): a bounding box of the two grown sets."""
    m = site.mission
    reach = m.max_speed * m.dt
    starts = np.array([[grid.xs[grid.start[1]], grid.ys[grid.start[0]]]]) if m.entry is None else m.entry
    goals = m.goal[None] if m.goal_region is None else m.goal_region.vertices
    box = []
    for axis, centres in ((1, grid.ys), (0, grid.xs)):
        lo = max(starts[:, axis].min() - k * reach, goals[:, axis].min() - (steps - k) * reach) - 1e-9
        hi = min(starts[:, axis].max() + k * reach, goals[:, axis].max() + (steps - k) * reach) + 1e-9
        box.append(slice(int(np.searchsorted(centres, lo)), int(np.searchsorted(centres, hi, side="right"))))
    return box[0], box[1]


def _forward(H: np.ndarray, grid: Grid, windows: list[tuple[slice, slice]]) -> np.ndarray:
    """V_k for k = 0..N-1 (N, ny, nx): the cheapest lattice path cost from the start to each cell at t_k.

    The moves are a disc of cells, each of its rows dy a run of offsets |dx| <= w(dy): the minimum over the disc
    is the minimum over dy of V_{k-1}'s running minimum of half-width w(dy) along x, shifted by dy (a few array
    passes per step, not one per move). That is the minimum over every move; where a move is not allowed the
    lattice differs from it only at the cells LatticeExceptions lists (their minimum is taken move by move) and
    at the cells that are not free (never reached). V_{k-1} sits in an infinite-bordered copy, so a move from
    off the map costs +inf. Exactly the minimum over the allowed moves (test_lattice_search.py checks it move
    by move).
    """
    N, ny, nx = H.shape
    r = int(np.abs(grid.moves).max())
    half_widths = _row_half_widths(grid.moves)
    exceptions = grid.exceptions
    unfree = np.where(grid.free, 0.0, np.inf)
    values = np.full(H.shape, np.inf)
    values[0].reshape(-1)[grid.sources] = H[0].reshape(-1)[grid.sources]
    bordered = np.full((ny + 2 * r, nx + 2 * r), np.inf)
    flat = bordered.ravel()
    for k in range(1, N):
        rows, cols = windows[k]
        y0, y1, _ = rows.indices(ny)
        x0, x1, _ = cols.indices(nx)
        if y1 <= y0 or x1 <= x0:
            continue
        bordered[r:r + ny, r:r + nx] = values[k - 1]
        best = _disc_minimum(bordered[y0:y1 + 2 * r, x0:x1 + 2 * r], r, half_widths)
        inside = exceptions.within(y0, y1, x0, x1)
        if inside.any():
            cells = exceptions.cells[inside]
            best[cells[:, 0] - y0, cells[:, 1] - x0] = np.min(flat[exceptions.sources[inside]]
                                                               + exceptions.barrier[inside], axis=1)
        best += unfree[rows, cols]
        values[k][rows, cols] = best + H[k][rows, cols]
    return values


def _row_half_widths(moves: np.ndarray) -> dict[int, int]:
    """w(dy) of a disc of moves: each row dy holds exactly the offsets -w(dy)..w(dy)."""
    widths = {}
    for dy in sorted({int(dy) for dy in moves[:, 1]}):  # not np.unique, whose first call loads numpy.ma (0.05 s)
        dxs = np.sort(moves[moves[:, 1] == dy, 0])
        w = int(dxs[-1])
        if not np.array_equal(dxs, np.arange(-w, w + 1)):
            raise ValueError(f"lattice moves of row {dy} are not a run -w..w: {dxs}")
        widths[int(dy)] = w
    return widths


def _disc_minimum(block: np.ndarray, r: int, half_widths: dict[int, int]) -> np.ndarray:
    """min over the moves (dx, dy) of block[r + i - dy, r + j - dx] for the block's inner (rows - 2r, cols - 2r)."""
    ny, nx = block.shape[0] - 2 * r, block.shape[1] - 2 * r
    running = [block]  # running[w][:, c - w]: the minimum of block[:, c - w..c + w]
    for w in range(1, max(half_widths.values()) + 1):
        last = running[-1]
        if w == 1:
            running.append(np.minimum(np.minimum(last[:, :-2], last[:, 1:-1]), last[:, 2:]))
        else:
            running.append(np.minimum(last[:, :-2], last[:, 2:]))
    best = None
    for dy, w in half_widths.items():
        view = running[w][r - dy:r - dy + ny, r - w:r - w + nx]
        best = view.copy() if best is None else np.minimum(best, view, out=best)
    return best


def _backtrack(values: np.ndarray, grid: Grid, last: tuple[int, int]) -> list[tuple[int, int]]:
    """Cells of steps 0..N-1 of the cheapest path that is at `last` at step N-1."""
    ny, nx = grid.free.shape
    cells = [last]
    y, x = last
    for k in range(len(values) - 1, 0, -1):
        best, pick = np.inf, None
        for (dx, dy), ok in zip(grid.moves, grid.allowed, strict=True):
            py, px = y - dy, x - dx
            if ok[y, x] and 0 <= py < ny and 0 <= px < nx and values[k - 1][py, px] < best:
                best, pick = values[k - 1][py, px], (py, px)
        y, x = pick
        cells.append(pick)
    return cells[::-1]


def grid_best_path(site: Site, positions: np.ndarray, grid: Grid | None = None,
                   consts: SensorConstants | None = None) -> tuple[np.ndarray, float]:
    """Cheapest lattice path z_0..z_N (from the start or a cell of the entry, to the goal or a point of the region)
    and its cost J [-].

    When the lattice holds no path that reaches the goal in time (a goal almost v_max T away, or a
    gap between buildings narrower than the lattice resolves), the path is the shortest way around
    the buildings (geodesic.py) flown at the speed it needs; J is then its cost along that path.
    """
    grid = grid or build_grid(site)
    m = site.mission
    windows = [_window(grid, site, k, m.steps) for k in range(m.steps)]
    H = hazard_field(site, positions, grid, consts, windows)
    if len(grid.goal_cells):
        values = _forward(H, grid, windows)
        last = values[-1].ravel()[grid.goal_cells]
        i = int(np.argmin(last))
        if np.isfinite(last[i]):
            cells = _backtrack(values, grid, divmod(int(grid.goal_cells[i]), len(grid.xs)))
            path = np.array([[grid.xs[cx], grid.ys[cy]] for cy, cx in cells] + [list(grid.goal_points[i])])
            return path, float(last[i])
    return geodesic_path(site, positions, consts)


def geodesic_path(site: Site, positions: np.ndarray, consts: SensorConstants | None = None) -> tuple[np.ndarray, float]:
    """The shortest way around the buildings as waypoints z_0..z_N, and its cost J [-]."""
    m = site.mission
    way = shortest_path(m.start, m.goal, site.buildings, m.clearance, site.bounds, WAY_SEARCH_BUDGET)
    if not way.exists:
        why = "within the search budget" if not way.complete else "at all"
        raise SiteError("attacker.goal", f"the lattice holds no path in time and no way around the "
                        f"{len(site.buildings)} buildings was found {why}; open a gap or lower attacker.clearance")
    path = timed_along(way, m.steps, m.max_speed * m.dt)
    return path, cumulative_hazard(path, positions, site, consts)
