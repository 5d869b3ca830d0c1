"""Every path written to a solution file lies inside the map, checked as a strict reader would: no tolerance.

IPOPT relaxes variable bounds by 1e-8 relative (its bound_relax_factor), so a path pressed against a map edge
at y = 100 m came out up to 1e-6 m beyond it; the solver clips to the map, and the writer refuses a path outside.
"""

import json

import numpy as np
import pytest
from segame_planner.bilevel import solve_game
from segame_planner.options import SolverOptions
from segame_planner.site import parse_site
from segame_planner.solution_io import solution_to_dict, write_solution

MAP = {"x_min": 200.0, "x_max": 260.0, "y_min": 100.0, "y_max": 140.0}


def edge_site() -> dict:
    """An omni sensor north of the straight line: the cheapest way runs along the map's south edge."""
    return {"name": "edge", "map": MAP,
            "attacker": {"start": [205.0, 101.5], "goal": [255.0, 101.5], "max_speed": 2.0, "horizon": 40.0,
                         "steps": 40, "clearance": 1.0},
            "model": {"peak_detection": 0.05}, "sensor_types": {"omni": {"range": 30.0}},
            "buildings": [{"id": "b", "vertices": [[226, 110], [234, 110], [234, 118], [226, 118]]}],
            "sensors": [{"id": "o", "kind": "omni", "building": "b"}]}


def strictly_inside(points) -> bool:
    return all(MAP["x_min"] <= x <= MAP["x_max"] and MAP["y_min"] <= y <= MAP["y_max"] for x, y in points)


def test_written_paths_lie_inside_the_map(tmp_path):
    site = parse_site(edge_site())
    sol = solve_game(site, SolverOptions(robust_rounds=1))
    assert np.min(sol.path[:, 1]) - MAP["y_min"] < 1e-3  # the path does run along the edge
    out = tmp_path / "edge.json"
    write_solution(sol, out)
    doc = json.loads(out.read_text())
    paths = {"path": doc["path"]["waypoints"], "initial": doc["initial"]["path"], "global": doc["global_path"],
             "robust": doc["robust"]["path"]}
    for what, points in paths.items():
        assert strictly_inside(points), what


def test_the_writer_refuses_a_path_outside_the_map():
    site = parse_site(edge_site())
    sol = solve_game(site, SolverOptions(max_rounds=1, max_reinitializations=0, descent_rounds=0,
                                         exploitability=False, unconverged_robust_rounds=0))
    sol.path = sol.path.copy()
    sol.path[5, 1] = MAP["y_min"] - 1e-9
    with pytest.raises(ValueError, match="waypoint 5"):
        solution_to_dict(sol)
