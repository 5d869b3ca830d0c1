"""Every mount the solver returns lies on its building's walls (within 1e-6 m), measured apart from the solver.

The smoothed boundary R = 0 that the defender's NLPs keep cuts every corner (by 0.35 m at a right angle), so
a mount taken from it unchanged sits inside its building; the distances here are computed from the site's
vertices alone, segment by segment, without the solver's geometry.
"""

import math

import numpy as np
import pytest
from segame_planner.bilevel import solve_game
from segame_planner.defender import DefenderNlp
from segame_planner.model import cumulative_hazard
from segame_planner.mounts import BOUNDARY_TOLERANCE, MountOffBoundary, boundary_stationarity, check_on_boundary
from segame_planner.options import SolverOptions
from segame_planner.site import bundled_site, load_site


def distance_to_walls(p, vertices) -> float:
    """Distance from point p to the closed polygon's edges, one segment at a time [m]."""
    best = math.inf
    n = len(vertices)
    for i in range(n):
        ax, ay = vertices[i]
        bx, by = vertices[(i + 1) % n]
        ex, ey = bx - ax, by - ay
        t = ((p[0] - ax) * ex + (p[1] - ay) * ey) / (ex * ex + ey * ey)
        t = min(1.0, max(0.0, t))
        best = min(best, math.hypot(p[0] - (ax + t * ex), p[1] - (ay + t * ey)))
    return best


def walls_of(site, sensor_index: int):
    return [tuple(map(float, v)) for v in site.building(site.sensors[sensor_index].building).vertices]


def worst_gap(site, positions) -> float:
    return max(distance_to_walls(tuple(positions[j]), walls_of(site, j)) for j in range(len(site.sensors)))


@pytest.fixture(scope="module", params=["case_study", "airfield"])
def solved(request):
    site = load_site(bundled_site(request.param))
    return site, solve_game(site, SolverOptions(robust_rounds=2))


def test_every_returned_mount_is_on_its_walls(solved):
    """The LNE placement, the first start's placement and the robust placement: each mount within the
    contract's 1e-6 m of its own building's edges."""
    site, sol = solved
    assert sol.robust is not None
    for what, positions in (("returned", sol.positions), ("initial", sol.initial_positions),
                            ("robust", sol.robust.positions)):
        assert worst_gap(site, positions) <= BOUNDARY_TOLERANCE, what


def test_a_defender_response_ends_on_the_walls_and_is_stationary_there(solved):
    """A defender response from the returned pair's path: every mount on its walls, and sliding any one of them
    5 mm either way along its walls (past a corner too) does not raise J beyond second order."""
    site, sol = solved
    nlp = DefenderNlp(site)
    answer = nlp.solve(sol.path, sol.positions)
    assert answer.success, answer.status
    assert worst_gap(site, answer.solution) <= BOUNDARY_TOLERANCE
    J = cumulative_hazard(sol.path, answer.solution, site)
    for j, s in enumerate(site.sensors):
        b = site.building(s.building)
        _, _, arc = b.nearest_on_boundary(answer.solution[j])
        for step in (-0.005, 0.005):
            trial = answer.solution.copy()
            trial[j] = b.point_at(np.array([arc + step]))[0]
            assert cumulative_hazard(sol.path, trial, site) <= J * (1 + 1e-6), (s.id, step)
    assert nlp.residual(sol.path, answer.solution) < 1e-6 * max(J, 1.0)


def test_a_corner_maximum_is_stationary_and_a_mount_off_the_walls_is_refused():
    """At a vertex the residual asks for no ascent along either edge leaving it; a mount 1 mm inside its
    building breaks the contract and is refused by name."""
    site = load_site(bundled_site("case_study"))
    b = site.building(site.sensors[0].building)
    positions = np.array([site.building(s.building).vertices[0] for s in site.sensors], dtype=float)
    v = b.vertices
    out_ahead, out_back = v[1] - v[0], v[-1] - v[0]
    descent = -(out_ahead / np.linalg.norm(out_ahead) + out_back / np.linalg.norm(out_back))
    grad = np.zeros((len(site.sensors), 2))
    grad[0] = descent  # J falls along both edges leaving vertex 0: a corner maximum
    assert boundary_stationarity(site, positions, grad)[0] == 0.0
    grad[0] = -descent  # J rises along both: not stationary
    assert boundary_stationarity(site, positions, grad)[0] > 1.0
    check_on_boundary(site, positions, "corners")
    inside = positions.copy()
    inside[0] += 1e-3 * descent / np.linalg.norm(descent)
    with pytest.raises(MountOffBoundary, match=site.sensors[0].id):
        check_on_boundary(site, inside, "inside")
