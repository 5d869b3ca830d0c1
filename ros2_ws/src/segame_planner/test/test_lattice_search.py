"""The lattice search's fast paths against the plain ones: the DP's disc minimum against a minimum taken move by
move over the allowed moves, on Table I sites (bit for bit)."""

import numpy as np
import pytest
from segame_planner.defender import random_placement
from segame_planner.grid_search import _forward, _window, build_grid, hazard_field
from segame_planner.montecarlo.scenario import scenario


def forward_move_by_move(H: np.ndarray, grid, windows) -> np.ndarray:
    """V_k = H_k + min over the moves allowed at each cell of V_{k-1} at the move's source (+inf off the map)."""
    N, ny, nx = H.shape
    values = np.full(H.shape, np.inf)
    values[0][grid.start] = H[0][grid.start]
    for k in range(1, N):
        rows, cols = windows[k]
        best = np.full((ny, nx), np.inf)
        for (dx, dy), ok in zip(grid.moves, grid.allowed, strict=True):
            source = np.full((ny, nx), np.inf)
            source[max(0, dy):ny + min(0, dy), max(0, dx):nx + min(0, dx)] = \
                values[k - 1][max(0, -dy):ny - max(0, dy), max(0, -dx):nx - max(0, dx)]
            best = np.minimum(best, np.where(ok, source, np.inf))
        values[k][rows, cols] = (best + H[k])[rows, cols]
    return values


def lattice_case(site, seed: int, cell: float | None = None):
    positions = random_placement(site, np.random.default_rng(seed))
    grid = build_grid(site, cell)
    windows = [_window(grid, site, k, site.mission.steps) for k in range(site.mission.steps)]
    return grid, windows, hazard_field(site, positions, grid, None, windows)


@pytest.mark.parametrize("seed, cell", [(71006, 2.5), (71002, 1.7), (71003, 1.25)])  # disc radius 2, 2.9, 4
def test_disc_minimum_is_the_minimum_over_the_allowed_moves(seed, cell):
    site = scenario(seed)
    grid, windows, H = lattice_case(site, seed, cell)
    assert len(grid.exceptions.cells) > 0  # the sites' buildings clip some moves between free cells
    fast, plain = _forward(H, grid, windows), forward_move_by_move(H, grid, windows)
    assert np.isfinite(fast[-1]).any()
    assert np.array_equal(fast, plain)



@pytest.mark.parametrize("name, occlusion", [("case_study", False), ("71004", False), ("71005", True)])
def test_the_search_values_every_cell_a_path_in_time_holds_as_the_full_field_does(name, occlusion):
    """The search evaluates the directional sensors only at the cells a path that arrives in time can hold; at every
    such cell and step (reached from the start and within (N - k) reaches of the goal) its values equal those of the
    search over the whole field, bit for bit."""
    from segame_planner.site import bundled_site, load_site

    site = load_site(bundled_site(name)) if not name.isdigit() else scenario(int(name))
    site = site.with_model(occlusion=occlusion)
    grid, windows, H = lattice_case(site, 4)
    full = _forward(hazard_field(site, random_placement(site, np.random.default_rng(4)), grid), grid, windows)
    fast = _forward(H, grid, windows)
    m = site.mission
    X, Y = np.meshgrid(grid.xs, grid.ys)
    to_goal = np.hypot(X - m.goal[0], Y - m.goal[1])
    held = 0
    for k in range(m.steps):
        arrives = np.isfinite(full[k]) & (to_goal <= (m.steps - k) * m.max_speed * m.dt + 1e-9)
        assert np.array_equal(fast[k][arrives], full[k][arrives]), k
        held += int(arrives.sum())
    assert held > m.steps and not np.array_equal(fast, full)  # the search left some cells out


def test_lattice_paths_keep_to_the_attacker_nlps_smooth_clearance_bound():
    """An exactly valid lattice path can pass a gap between two buildings that the NLP's smooth bound
    closes, where every attacker NLP from it ends Infeasible_Problem_Detected (Table I tuning site 9006)."""
    from segame_planner.clearance import NEAREST_BUILDING_SMOOTHING, nearest_building_bound
    from segame_planner.defender import initial_placement
    from segame_planner.grid_search import grid_best_path

    site = scenario(9006).with_model(occlusion=True)
    path, _ = grid_best_path(site, initial_placement(site, np.random.default_rng(0)))
    eps = site.model.boundary_epsilon
    bound = nearest_building_bound(path[:, 0], path[:, 1], site.buildings, eps, eps * NEAREST_BUILDING_SMOOTHING)
    assert bound.value.min() >= site.mission.clearance
