"""The global attacker against answers known without the solver: a closed-form optimum, a closed-form
shortest way around a building, and goals at the edge of reach that a slow lattice cannot make."""

import math

import numpy as np
import pytest
from segame_planner.bilevel import GameSolver, valid_path
from segame_planner.geodesic import shortest_path
from segame_planner.options import SolverOptions
from segame_planner.site import SiteError, parse_site

RAY_HEADING = math.radians(30.0)  # off every lattice axis and diagonal
CORNER = np.array([5.0, 5.0])  # the omni sensor, on a corner of its building [m]
P0, SIGMA, DECAY, RANGE = 0.2, 0.01, 0.1, 30.0


def ray_site(start_r: float, goal_r: float) -> dict:
    u = np.array([math.cos(RAY_HEADING), math.sin(RAY_HEADING)])
    return {"name": "ray", "map": {"x_min": 0.0, "x_max": 120.0, "y_min": 0.0, "y_max": 80.0},
            "attacker": {"start": (CORNER + start_r * u).tolist(), "goal": (CORNER + goal_r * u).tolist(),
                         "max_speed": 2.0, "horizon": 100.0, "steps": 100, "clearance": 1.0},
            "model": {"peak_detection": P0, "sigma": SIGMA, "decay_at_range": DECAY},
            "sensor_types": {"omni": {"range": RANGE}},
            "buildings": [{"id": "b", "vertices": [[1, 1], [5, 1], [5, 5], [1, 5]]}],
            "sensors": [{"id": "o", "kind": "omni", "building": "b"}]}


def test_global_attacker_meets_the_closed_form_optimum():
    """One omni sensor, start and goal on a ray from it. The hazard falls with distance r, and
    r(t_k) <= min(r_start + v t_k, r_goal + v (T - t_k)) for any path (triangle inequality), with
    equality for every k only by flying out along the ray and back at full speed: so
    J* = sum_k h(min(r_start + v t_k, r_goal + v (T - t_k))),
    h(r) = -ln(1 - p0 (1/(alpha r^2 + 1) + sigma)/(1 + sigma))."""
    site = parse_site(ray_site(6.0, 9.0))
    k = np.arange(100)
    r = np.minimum(6.0 + 2.0 * k, 9.0 + 2.0 * (100 - k))
    alpha = (1.0 / DECAY - 1.0) / RANGE**2
    expected = float(np.sum(-np.log1p(-P0 * (1.0 / (alpha * r**2 + 1.0) + SIGMA) / (1.0 + SIGMA))))
    answer = GameSolver(site, SolverOptions()).global_attacker(CORNER[None])
    assert answer.hazard == pytest.approx(expected, rel=1e-7)
    assert np.max(np.abs(np.linalg.norm(answer.solution[:-1] - CORNER, axis=1) - r)) < 1e-4
    assert valid_path(answer.solution, site)


def test_global_value_is_never_above_a_path_already_known():
    """A global attacker that stops short (one IPOPT iteration from a 4-neighbour lattice) still reports
    the cheaper known path: exploitability is never negative."""
    site = parse_site(ray_site(6.0, 9.0))
    solver = GameSolver(site, SolverOptions(ipopt_max_iterations=1, grid_cell=2.0))
    best = GameSolver(site, SolverOptions()).global_attacker(CORNER[None]).solution
    lone = solver.global_attacker(CORNER[None])
    assert lone.hazard > solver.evaluate(best, CORNER[None], global_attacker=False).hazard * 1.01
    evaluation = solver.evaluate(best, CORNER[None])
    assert evaluation.exploitability == 0.0


def diagonal_site(share: float) -> dict:
    """Start and goal on a diagonal, `share` of v_max T apart, a building beside the line."""
    length = share * 2.0 * 40.0
    start = np.array([5.0, 5.0])
    goal = start + length / math.sqrt(2.0) * np.array([1.0, 1.0])
    return {"name": "diagonal", "map": {"x_min": 0.0, "x_max": 80.0, "y_min": 0.0, "y_max": 80.0},
            "attacker": {"start": start.tolist(), "goal": goal.tolist(), "max_speed": 2.0, "horizon": 40.0,
                         "steps": 40, "clearance": 1.0},
            "model": {"peak_detection": 0.05}, "sensor_types": {"directional": {"range": 30.0, "fov_deg": 30.0},
                                                                 "omni": {"range": 20.0}},
            "buildings": [{"id": "b", "vertices": [[40, 20], [50, 20], [50, 30], [40, 30]]}],
            "sensors": [{"id": "d", "kind": "directional", "building": "b", "psi0_deg": 135},
                        {"id": "o", "kind": "omni", "building": "b"}]}


@pytest.mark.parametrize("share", [0.75, 0.97, 1.0])
def test_a_goal_within_reach_always_gets_a_path(share):
    """A 45 deg goal 75-100 % of v_max T away: a lattice of 8 or 13 moves crawls diagonals at 0.71 v_max
    and never arrives; the answer must still be a valid path to the goal, at least as cheap as the
    straight line flown at constant speed."""
    site = parse_site(diagonal_site(share))
    solver = GameSolver(site, SolverOptions())
    positions = np.array([[40.0, 25.0], [45.0, 20.0]])
    answer = solver.global_attacker(positions)
    assert valid_path(answer.solution, site)
    assert answer.solution[-1] == pytest.approx(site.mission.goal)
    line = site.mission.start + np.linspace(0.0, 1.0, 41)[:, None] * (site.mission.goal - site.mission.start)
    assert answer.hazard <= solver.evaluate(line, positions, global_attacker=False).hazard + 1e-12


def around_square(a: float, L: float, c: float) -> float:
    """Shortest way from (-L, 0) to (L, 0) around the square of half-side a with corners rounded to radius c:
    two tangents, two arcs and the top side, 2 (sqrt(D^2 - c^2) + c (phi + beta)) + 2a, with D the distance
    to a corner, phi its elevation and beta = asin(c / D)."""
    D = math.hypot(L - a, a)
    phi, beta = math.atan2(a, L - a), math.asin(c / D)
    return 2.0 * (math.sqrt(D * D - c * c) + c * (phi + beta)) + 2.0 * a


def test_shortest_way_around_a_square_has_the_closed_form_length():
    """The grown corners lie between the clearance circle and the circle of radius c / cos(15 deg): the
    way is no shorter than around the first and no longer than around the second."""
    a, L, c = 5.0, 20.0, 2.0
    square = parse_site({**diagonal_site(0.5), "buildings": [
        {"id": "b", "vertices": [[-a, -a], [a, -a], [a, a], [-a, a]]}], "map": {
            "x_min": -30.0, "x_max": 30.0, "y_min": -30.0, "y_max": 30.0}, "attacker": {
            "start": [-L, 0.0], "goal": [L, 0.0], "max_speed": 2.0, "horizon": 40.0, "steps": 40, "clearance": c},
        "sensors": [{"id": "o", "kind": "omni", "building": "b"}]}).buildings[0]
    way = shortest_path(np.array([-L, 0.0]), np.array([L, 0.0]), [square], c, (-30.0, 30.0, -30.0, 30.0))
    assert around_square(a, L, c) <= way.length <= around_square(a, L, c / math.cos(math.radians(15.0)))


def test_a_goal_too_far_around_the_buildings_is_refused_by_name():
    """The straight line fits v_max T but the way around a wall does not: the site check says so
    (attacker.horizon), and a goal walled off names attacker.goal."""
    doc = diagonal_site(0.5)
    doc["map"] = {"x_min": 0.0, "x_max": 60.0, "y_min": 0.0, "y_max": 40.0}
    doc["attacker"].update(start=[5.0, 20.0], goal=[55.0, 20.0], horizon=30.0, steps=30)
    doc["buildings"] = [{"id": "b", "vertices": [[28, 2], [32, 2], [32, 38], [28, 38]]}]
    with pytest.raises(SiteError) as err:
        parse_site(doc)
    assert err.value.field == "attacker.horizon" and "around the buildings" in err.value.problem
    doc["attacker"].update(horizon=60.0, steps=60)
    assert parse_site(doc).mission.horizon == 60.0  # 2 x sqrt(25^2 + 19^2) + 4 = 66.8 m < 120 m
    doc["buildings"] = [{"id": "b", "vertices": [[28, 0.5], [32, 0.5], [32, 39.5], [28, 39.5]]}]
    with pytest.raises(SiteError) as err:
        parse_site(doc)
    assert err.value.field == "attacker.goal"


def test_a_way_check_out_of_time_leaves_the_way_to_the_solver(monkeypatch):
    """A site check that runs out of time (hundreds of buildings take minutes) accepts the site on its
    straight line; a goal walled off is then named by the solver in one line (attacker.goal), not a
    traceback."""
    import segame_planner.site as site_module

    monkeypatch.setattr(site_module, "WAY_CHECK_BUDGET", 0.0)
    doc = diagonal_site(0.5)
    doc["map"] = {"x_min": 0.0, "x_max": 60.0, "y_min": 0.0, "y_max": 40.0}
    doc["attacker"].update(start=[5.0, 20.0], goal=[55.0, 20.0], horizon=30.0, steps=30)
    doc["buildings"] = [{"id": "b", "vertices": [[28, 0.5], [32, 0.5], [32, 39.5], [28, 39.5]]}]
    site = parse_site(doc)  # refused with the full check (test above)
    with pytest.raises(SiteError) as err:
        GameSolver(site, SolverOptions()).global_attacker(np.array([[28.0, 20.0], [32.0, 20.0]]))
    assert err.value.field == "attacker.goal" and "no way around the 1 buildings" in err.value.problem


def test_a_remembered_lattice_answer_is_the_search_and_its_own_copy(monkeypatch):
    """The lattice path of a placement asked about again comes from memory: the same path and J as a
    fresh search, one search for both questions, and a caller that edits its path cannot edit the
    memory. A moved placement is searched again."""
    import segame_planner.bilevel as bilevel
    from segame_planner.grid_search import grid_best_path

    site = parse_site(ray_site(6.0, 9.0))
    solver = GameSolver(site, SolverOptions())
    searches = []
    monkeypatch.setattr(bilevel, "grid_best_path", lambda *a: searches.append(1) or grid_best_path(*a))
    first, first_hazard = solver.lattice_answer(CORNER[None])
    first[1:-1] = 0.0
    again, again_hazard = solver.lattice_answer(CORNER[None].copy())
    fresh, fresh_hazard = grid_best_path(site, CORNER[None], solver.grid, solver.consts)
    assert len(searches) == 1
    assert np.array_equal(again, fresh) and again_hazard == fresh_hazard == first_hazard
    solver.lattice_answer(CORNER[None] + [0.0, 1e-9])
    assert len(searches) == 2


def channel_site() -> dict:
    """Omni sensors on the north wall of a long block; the cheap way runs round it through the channels between
    the block and the west, south and east map edges, at 0.97 v_max (straight legs along the axes). A Table I
    sized map: the lattice search is as large as the default budget takes at r = 5."""
    way = 2 * math.hypot(6.0, 20.0) + 2 * 52.0 + 128.0  # (5, 80) -> round the block's corners -> (145, 80) [m]
    return {"name": "channel", "map": {"x_min": 0.0, "x_max": 150.0, "y_min": 0.0, "y_max": 90.0},
            "attacker": {"start": [5.0, 80.0], "goal": [145.0, 80.0], "max_speed": 2.5,
                         "horizon": way / (0.97 * 2.5), "steps": 70, "clearance": 1.0},
            "model": {"peak_detection": 0.05, "sigma": 0.001}, "sensor_types": {"omni": {"range": 15.0}},
            "buildings": [{"id": "block", "vertices": [[12, 9], [138, 9], [138, 60], [12, 60]]}],
            "sensors": [{"id": f"o{i}", "kind": "omni", "building": "block"} for i in range(5)]}


def test_the_global_attacker_flies_the_axes_at_full_speed():
    """The way through the channels needs the axis moves at v_max: the default lattice finds it, as cheap as
    the exhaustive lattice written apart (within 0.002 in P_d); a lattice whose axis moves top out at
    0.943 v_max (r^2 = 18) cannot fly it in time and answers over the sensors, far dearer."""
    from dataclasses import asdict

    from segame_planner.model import detection_probability
    from segame_planner.solution_io import sensor_records
    from segame_testing.independent_attacker import lattice_attacker

    doc = channel_site()
    site = parse_site(doc)
    positions = np.array([[x, 60.0] for x in (20.0, 45.0, 75.0, 105.0, 130.0)])
    independent = lattice_attacker(doc, {"model": asdict(site.model), "sensors": sensor_records(site, positions)}, 5)
    answer = GameSolver(site, SolverOptions()).global_attacker(positions)
    assert valid_path(answer.solution, site)
    assert detection_probability(answer.hazard) <= independent + 0.002
    assert np.min(answer.solution[:, 1]) < 9.0  # through the south channel
    reach = site.mission.max_speed * site.mission.dt
    capped = GameSolver(site, SolverOptions(grid_cell=reach / math.sqrt(18.0))).global_attacker(positions)
    assert detection_probability(capped.hazard) > independent + 0.002
