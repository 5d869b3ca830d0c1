"""Best responses: grid search is exactly optimal on its grid, NLPs improve and stay feasible, residuals are honest."""

import itertools
import math

import numpy as np
import pytest
from segame_planner.attacker import AttackerNlp, max_speed_violation, path_collisions
from segame_planner.bilevel import straight_path
from segame_planner.clearance import NEAREST_BUILDING_SMOOTHING, nearest_building_bound
from segame_planner.defender import (
    DefenderNlp,
    defender_best_response,
    perimeter_points,
    random_placement,
    scan_best_response,
)
from segame_planner.geodesic import point_clearances, segments_clear
from segame_planner.grid_search import build_grid, grid_best_path, hazard_field
from segame_planner.model import cumulative_hazard, headings, sensor_constants, sensor_hazard
from segame_planner.site import parse_site
from segame_planner.stp_rrt import stp_rrt_star
from segame_testing.sites import case_study_dict, tiny_site_dict


def sampled_clearance(p: np.ndarray, q: np.ndarray, site) -> float:
    """Smallest distance [m] from 2001 points along p-q to any building, by each point's own distance."""
    s = np.linspace(0.0, 1.0, 2001)[:, None]
    points = p + s * (q - p)
    best = np.inf
    for b in site.buildings:
        v = b.vertices
        inside = np.all(points @ b.A.T - b.b <= 0.0, axis=1)
        edge = np.full(len(points), np.inf)
        for i in range(len(v)):
            a, e = v[i], v[(i + 1) % len(v)] - v[i]
            t = np.clip((points - a) @ e / (e @ e), 0.0, 1.0)
            edge = np.minimum(edge, np.linalg.norm(points - a - t[:, None] * e, axis=1))
        best = min(best, float(np.min(np.where(inside, 0.0, edge))))
    return best


def test_grid_search_matches_brute_force():
    """On a tiny site, the DP's cost equals the minimum over every move sequence that flies: each hop
    no longer than v_max dt, inside the map, its whole segment (2001 samples) at least the clearance
    from the building, the last hop to the exact goal (13^4 sequences)."""
    doc = tiny_site_dict(steps=5)
    doc["attacker"]["goal"] = [4.0, 1.5]
    # a square whose corner the cheapest path between free cells would clip (1 m cells, 0.5 m clearance)
    doc["buildings"] = [{"id": "b", "vertices": [[2.92, 3.18], [1.77, 2.56], [2.38, 1.41], [3.54, 2.02]]}]
    site = parse_site(doc)
    positions = random_placement(site, np.random.default_rng(3))
    grid = build_grid(site, cell=1.0)
    path, cost = grid_best_path(site, positions, grid)
    H = hazard_field(site, positions, grid)
    reach, clearance = site.mission.max_speed * site.mission.dt, site.mission.clearance
    moves = [(dx, dy) for dx in range(-2, 3) for dy in range(-2, 3) if dx * dx + dy * dy <= 4]
    x0, x1, y0, y1 = site.bounds
    start = site.mission.start
    best, flown = math.inf, 0
    segment_clear: dict[tuple, bool] = {}  # hops shared by many sequences are sampled once

    def clear(a: np.ndarray, b: np.ndarray) -> bool:
        key = (*a, *b)
        if key not in segment_clear:
            segment_clear[key] = sampled_clearance(a, b, site) >= clearance
        return segment_clear[key]

    for seq in itertools.product(moves, repeat=site.mission.steps - 1):
        points = [start]
        for dx, dy in seq:
            points.append(points[-1] + grid.cell * np.array([dx, dy]))
        points.append(site.mission.goal)
        points = np.array(points)
        if np.any(points[:, 0] < x0) or np.any(points[:, 0] > x1) or np.any(points[:, 1] < y0) or \
                np.any(points[:, 1] > y1) or np.linalg.norm(points[-1] - points[-2]) > reach:
            continue
        if not all(clear(points[k], points[k + 1]) for k in range(len(points) - 1)):
            continue
        flown += 1
        cells = [(int(np.argmin(abs(grid.ys - p[1]))), int(np.argmin(abs(grid.xs - p[0])))) for p in points[:-1]]
        best = min(best, sum(H[k][c] for k, c in enumerate(cells)))
    assert flown > 100 and math.isfinite(best)
    assert cost == pytest.approx(best, rel=1e-12)
    assert path[0] == pytest.approx(start) and path[-1] == pytest.approx(site.mission.goal)
    assert cumulative_hazard(path, positions, site) == pytest.approx(cost, rel=1e-12)


@pytest.mark.parametrize("clearance", [None, 0.0])
def test_every_lattice_move_is_the_exact_clearance_test(clearance):
    """The lattice's allowed moves, where the ends' own clearances decide most of them, against the exact
    segment test run on every move from every cell of the case study (its own clearance, and none), with the
    move's end inside the attacker NLP's smooth clearance bound too (a path the NLP can start from; the move's
    start needs only the exact clearance, as the mission's start does)."""
    doc = case_study_dict()
    if clearance is not None:
        doc["attacker"]["clearance"] = clearance
    site = parse_site(doc)
    grid = build_grid(site)
    X, Y = np.meshgrid(grid.xs, grid.ys)
    ends = np.column_stack([X.ravel(), Y.ravel()])
    clearance = site.mission.clearance
    ny, nx = grid.free.shape
    # a cell centre exactly `clearance` from a wall (the case study's lattice of v_max dt / 3 meets integer
    # vertices) is a tie that the lattice's distances and the segment test may round either way: left out
    tie = np.abs(point_clearances(ends, site.buildings, cap=clearance + 1.0) - clearance) < 1e-9
    eps = site.model.boundary_epsilon
    smooth_free = nearest_building_bound(ends[:, 0], ends[:, 1], site.buildings, eps,
                                         eps * NEAREST_BUILDING_SMOOTHING).value >= clearance
    for i, (dx, dy) in enumerate(grid.moves):
        iy, ix = np.divmod(np.arange(ny * nx), nx)
        on_map = (iy - dy >= 0) & (iy - dy < ny) & (ix - dx >= 0) & (ix - dx < nx)
        before = np.clip(iy - dy, 0, ny - 1) * nx + np.clip(ix - dx, 0, nx - 1)  # the cell the move leaves
        starts = ends[before]
        expected = on_map & segments_clear(starts, ends, site.buildings, clearance) \
            & segments_clear(starts, starts, site.buildings, clearance) & segments_clear(ends, ends, site.buildings,
                                                                                          clearance) \
            & smooth_free
        decided = ~(tie | tie[before])
        assert np.array_equal(grid.allowed[i].ravel()[decided], expected[decided]), (dx, dy)
    assert 0 < grid.allowed.sum() < grid.allowed.size


@pytest.mark.parametrize("occlusion", [False, True])
def test_lattice_hazard_field_is_the_model_at_every_cell(occlusion):
    """The lattice takes the time-free parts of the hazard once per sensor; every cell and step still
    equals model.hazard_at, the formula the NLPs use."""
    from segame_planner.model import hazard_at

    site = parse_site(case_study_dict()).with_model(occlusion=occlusion)
    positions = random_placement(site, np.random.default_rng(5))
    grid = build_grid(site, cell=2.0)
    H = hazard_field(site, positions, grid)
    X, Y = np.meshgrid(grid.xs, grid.ys)
    points = np.column_stack([X.ravel(), Y.ravel()])
    for k in (0, 17, 63):
        expected = hazard_at(points, np.full(len(points), site.mission.step_times[k]), positions, site)
        assert H[k].ravel() == pytest.approx(expected, rel=1e-11)


@pytest.fixture(scope="module")
def case():
    site = parse_site(dict(case_study_dict(), mounting={"min_separation": 0.0}))  # the paper's unconstrained defender
    positions = random_placement(site, np.random.default_rng(7))
    return site, positions, AttackerNlp(site), DefenderNlp(site)


def test_occluded_scan_is_each_sensors_own_optimum():
    """The scan computes the occlusion factor once per building for the sensors mounted there: each sensor's
    choice is still the argmax of its own hazard, evaluated sensor by sensor with its own sight lines."""
    doc = case_study_dict()
    doc["model"] = {**doc.get("model", {}), "occlusion": True}
    site = parse_site(doc)
    path = np.linspace(site.mission.start, site.mission.goal, site.mission.steps + 1)
    path[1:-1] += np.random.default_rng(5).normal(0.0, 8.0, path[1:-1].shape)
    scan, total = scan_best_response(site, path, 120)
    consts = sensor_constants(site)
    cos_h, sin_h = headings(consts, site.mission.step_times[:-1])
    expected = 0.0
    for j, s in enumerate(site.sensors):
        cand = perimeter_points(site, [b.id for b in site.buildings].index(s.building), 120)
        h = [float(np.sum(sensor_hazard(path[:-1, 0], path[:-1, 1], q[0], q[1], cos_h[j], sin_h[j], j, consts, site)))
             for q in cand]
        assert np.array_equal(scan[j], cand[int(np.argmax(h))])
        expected += max(h)
    assert total == pytest.approx(expected, rel=1e-12)
    assert len({s.building for s in site.sensors}) < len(site.sensors)  # buildings that carry two sensors


def test_attacker_nlp_improves_and_is_feasible(case):
    site, positions, attacker, _ = case
    grid_path, _ = grid_best_path(site, positions)
    result = attacker.solve(positions, grid_path)
    assert result.success, result.status
    assert result.hazard <= cumulative_hazard(grid_path, positions, site) + 1e-9
    assert path_collisions(result.solution, site) == []
    assert max_speed_violation(result.solution, site) < 1e-6
    assert attacker.residual(result.solution, positions) < 1e-5
    # the residual is honest: it is large away from the optimum
    assert attacker.residual(straight_path(site), positions) > 100 * attacker.residual(result.solution, positions)


def test_grid_start_beats_straight_start(case):
    """The near-global start finds a cheaper local optimum than the naive straight-line start."""
    site, positions, attacker, _ = case
    from_grid = attacker.solve(positions, grid_best_path(site, positions)[0])
    from_line = attacker.solve(positions, straight_path(site))
    assert from_grid.success and from_line.success, (from_grid.status, from_line.status)
    assert from_grid.hazard < from_line.hazard


def test_stp_rrt_path_is_feasible(case):
    site, positions, attacker, _ = case
    path = stp_rrt_star(site, positions, np.random.default_rng(0), iterations=600)
    assert path_collisions(path, site) == [] and max_speed_violation(path, site) < 1e-9
    assert cumulative_hazard(path, positions, site) < cumulative_hazard(straight_path(site), positions, site) * 1.5


def test_defender_scan_is_the_per_sensor_optimum_and_nlp_polishes_it(case):
    site, positions, attacker, defender = case
    path = attacker.solve(positions, grid_best_path(site, positions)[0]).solution
    scan, scan_value = scan_best_response(site, path, 400)
    # J separates over sensors: moving any one sensor to any other sample point is no better
    for j, s in enumerate(site.sensors):
        b_index = [b.id for b in site.buildings].index(s.building)
        for q in perimeter_points(site, b_index, 400)[::7]:
            trial = scan.copy()
            trial[j] = q
            assert cumulative_hazard(path, trial, site) <= scan_value + 1e-12
    result = defender_best_response(site, path, defender, 400)
    assert result.success, result.status
    for j, s in enumerate(site.sensors):
        assert site.building(s.building).boundary_distance(result.solution[j]) < 1e-6
    # a local maximum on the boundary, checked without the NLP: sliding any one sensor 5 cm either way
    # along its building's edges (round a corner too) never raises J beyond second order
    J = cumulative_hazard(path, result.solution, site)
    for j, s in enumerate(site.sensors):
        b = site.building(s.building)
        _, _, arc = b.nearest_on_boundary(result.solution[j])
        for step in (-0.05, 0.05):
            trial = result.solution.copy()
            trial[j] = b.point_at(np.array([arc + step]))[0]
            assert cumulative_hazard(path, trial, site) <= J + 1e-6 * J, (s.id, step)
    assert defender.residual(path, result.solution) < 1e-6
    assert defender.residual(path, random_placement(site, np.random.default_rng(1))) > 1e-4


def test_attacker_threads_a_gap_keeping_clearance_from_both_walls():
    """One smooth-min constraint per point covers all buildings: through a 4 m gap the path keeps 1 m from each."""
    doc = tiny_site_dict(steps=20)
    doc["map"] = {"x_min": 0.0, "x_max": 30.0, "y_min": 0.0, "y_max": 20.0}
    doc["attacker"].update(start=[2.0, 10.0], goal=[28.0, 10.0], max_speed=2.0, horizon=20.0, clearance=1.0)
    doc["buildings"] = [{"id": "south", "vertices": [[10, 0], [14, 0], [14, 8], [10, 8]]},
                        {"id": "north", "vertices": [[10, 12], [14, 12], [14, 20], [10, 20]]}]
    doc["sensor_types"]["omni"]["range"] = 8.0
    doc["sensors"] = [{"id": "o", "kind": "omni", "building": "south"}]
    site = parse_site(doc)
    positions = np.array([[12.0, 8.0]])  # on the south wall of the gap: the attacker hugs the north wall
    attacker = AttackerNlp(site)
    result = attacker.solve(positions, straight_path(site))
    assert result.success, result.status
    path = result.solution
    assert path_collisions(path, site) == []
    in_gap = path[(path[:, 0] > 10.0) & (path[:, 0] < 14.0)]
    assert len(in_gap) >= 2
    north, south = site.buildings[1], site.buildings[0]
    # pressed against the north wall (its bound: 12 - clearance - eps ln 4 = 10.31 m), clear of both walls
    assert np.max(in_gap[:, 1]) > 10.2
    assert np.min(north.signed_distance(path)) >= site.mission.clearance - 1e-6
    assert np.min(south.signed_distance(path)) >= site.mission.clearance - 1e-6
    assert attacker.residual(path, positions) < 1e-5


def test_defender_box_bounds_hold_every_mount_with_room_to_spare():
    """The defender's variable bounds (against wild IPOPT steps) never bind on the boundary R = 0."""
    from segame_planner.montecarlo.scenario import scenario

    site = scenario(4)
    nlp = DefenderNlp(site)
    M = len(site.sensors)
    lower, upper = nlp._lbx.reshape(2, M).T, nlp._ubx.reshape(2, M).T
    ids = [b.id for b in site.buildings]
    eps = site.model.boundary_epsilon
    for j, s in enumerate(site.sensors):
        mounts = perimeter_points(site, ids.index(s.building), 200)
        assert np.all(mounts - lower[j] >= 3.0 * eps) and np.all(upper[j] - mounts >= 3.0 * eps)
    # and the box is tight enough to matter: no wider than the building plus the margin
    widths = upper - lower
    spans = np.array([np.ptp(site.building(s.building).vertices, axis=0) for s in site.sensors])
    assert np.all(widths <= spans + 8.0 * eps + 1e-9)
