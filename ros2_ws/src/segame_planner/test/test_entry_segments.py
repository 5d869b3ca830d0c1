"""Entry segments and goal regions (attacker.missions[i].entry, .goal_region): the schema, the global attacker
that enters anywhere on the segment and ends anywhere in the region, the game over them, the file, the CLI."""

import json

import numpy as np
import pytest
import yaml
from segame_planner.bilevel import GameSolver, valid_path
from segame_planner.cli import main
from segame_planner.entries import game_solver
from segame_planner.model import cumulative_hazard, detection_probability
from segame_planner.options import SolverOptions
from segame_planner.site import SiteError, bundled_site, load_site, parse_site
from segame_planner.solution_io import read_solution, solution_to_dict
from segame_testing.sites import modified

ENTRY = [[0.0, 1.0], [0.0, 29.0]]  # the yard's whole west edge but 1 m at each end
REGION = [[36.0, 1.0], [39.0, 1.0], [39.0, 29.0], [36.0, 29.0]]  # a strip along its east edge


def yard_dict(mission: dict, watched: str = "north") -> dict:
    """A 40 x 30 m yard: an omni sensor on a gatehouse watches the middle of the west edge, one on a post the
    middle of the east edge, and a third on a shed near the west edge's `watched` end and the east edge's other
    end: the intruder's best entry is the west edge's unwatched end, its best end the east strip's other one."""
    shed_y = (22.0, 26.0) if watched == "north" else (4.0, 8.0)
    east_y = (4.0, 8.0) if watched == "north" else (22.0, 26.0)
    return {
        "name": "yard_edges",
        "map": {"x_min": 0.0, "x_max": 40.0, "y_min": 0.0, "y_max": 30.0},
        "attacker": {"missions": [mission], "max_speed": 2.5, "horizon": 20.0, "steps": 20, "clearance": 0.5},
        "model": {"peak_detection": 0.2},
        "sensor_types": {"omni": {"range": 8.0}},
        "buildings": [
            {"id": "gate", "vertices": [[4, 13], [7, 13], [7, 17], [4, 17]]},
            {"id": "post", "vertices": [[31, 13], [34, 13], [34, 17], [31, 17]]},
            {"id": "shed", "vertices": [[4, shed_y[0]], [7, shed_y[0]], [7, shed_y[1]], [4, shed_y[1]]]},
            {"id": "kiosk", "vertices": [[31, east_y[0]], [34, east_y[0]], [34, east_y[1]], [31, east_y[1]]]},
        ],
        "sensors": [{"id": "west", "kind": "omni", "building": "gate", "position": [4.0, 15.0]},
                    {"id": "east", "kind": "omni", "building": "post", "position": [34.0, 15.0]},
                    {"id": "shed", "kind": "omni", "building": "shed", "position": [4.0, sum(shed_y) / 2]},
                    {"id": "kiosk", "kind": "omni", "building": "kiosk", "position": [34.0, sum(east_y) / 2]}],
    }


def placement(doc: dict) -> np.ndarray:
    return np.array([s["position"] for s in doc["sensors"]], dtype=float)


def field_of(doc: dict) -> str:
    with pytest.raises(SiteError) as err:
        parse_site(doc)
    return err.value.field


def test_a_bad_entry_or_goal_region_is_named():
    base = yard_dict({"entry": ENTRY, "goal_region": REGION})
    where = "attacker.missions[0]"
    for key, value, field in [
        ("entry", [[0.0, 1.0], [5.0, 29.0]], "entry"),  # not on one map edge
        ("entry", [[0.0, 1.0], [0.0, 1.0]], "entry"),  # a point
        ("entry", [[0.0, 1.0], [0.0, 35.0]], "entry"),  # beyond the map
        ("entry", [[0.0, 1.0]], "entry[1]"),  # one end
        ("entry", "west", "entry"),
        ("entry", [[0.0, "a"], [0.0, 3.0]], "entry[0][1]"),
        ("goal_region", [[36.0, 1.0], [39.0, 1.0]], "goal_region"),  # two vertices
        ("goal_region", [[36.0, 1.0], [39.0, 29.0], [39.0, 1.0], [36.0, 29.0]], "goal_region"),  # self-crossing
        ("goal_region", [[36.0, 1.0], [45.0, 1.0], [39.0, 29.0]], "goal_region"),  # outside the map
        ("goal_region", [[30.0, 10.0], [39.0, 10.0], [39.0, 20.0], [30.0, 20.0]], "goal_region"),  # over the post
        ("goal_region", [[36.0, 1.0], [39.0, float("nan")], [39.0, 29.0]], "goal_region[1][1]"),
    ]:
        assert field_of(modified(base, f"{where}.{key}", value)) == f"{where}.{field}", (key, value)
    assert field_of(modified(base, f"{where}.start", [0.0, 15.0])) == where
    assert field_of(modified(base, f"{where}.goal", [38.0, 15.0])) == where  # a goal and a region
    near_gate = modified(base, f"{where}.entry", [[0.0, 1.0], [0.0, 29.0]])
    near_gate = modified(near_gate, "attacker.clearance", 4.5)  # the gate's west wall is 4 m from the edge
    assert field_of(near_gate) == f"{where}.entry"
    far = modified(base, "attacker.horizon", 14.0)  # 35 m of flight; the strip is 36 m away
    assert field_of(far) == f"{where}.goal_region"


def global_level(mission: dict, watched: str) -> tuple[float, np.ndarray]:
    doc = yard_dict(mission, watched)
    answer = GameSolver(parse_site(doc)).global_attacker(placement(doc))
    assert answer.success
    return detection_probability(answer.hazard), answer.solution


@pytest.mark.parametrize("watched", ["north", "south"])
def test_the_global_attacker_enters_anywhere_on_the_segment_and_ends_anywhere_in_the_region(watched):
    """Against a fixed placement, the attacker free on the entry and in the region does at least as well as held
    to any of three points of the entry (its ends and middle) or of the region (two corners and its middle); in
    one of the two mirrored yards each single point is more than 0.02 worse, so an attacker held to one point of
    the segment or the region fails here."""
    site = parse_site(yard_dict({"entry": ENTRY, "goal_region": REGION}, watched))
    level, path = global_level({"entry": ENTRY, "goal_region": REGION}, watched)
    assert valid_path(path, site) and site.mission.flies(path)
    assert path[0][0] == 0.0 and 1.0 <= path[0][1] <= 29.0
    assert site.mission.goal_region.signed_distance(path[-1]) <= 1e-6
    starts = [global_level({"start": [0.0, y], "goal_region": REGION}, watched)[0] for y in (1.0, 15.0, 29.0)]
    ends = [global_level({"entry": ENTRY, "goal": g}, watched)[0] for g in ([37.5, 1.0], [37.5, 15.0], [37.5, 29.0])]
    assert level <= min(starts) + 1e-6
    assert level <= min(ends) + 1e-6
    assert max(starts) > level + 0.02 and max(ends) > level + 0.02  # the yard does tell the points apart
    best_end = 1.0 if watched == "north" else 29.0  # the shed watches the other end of the entry
    assert abs(path[0][1] - best_end) < abs(path[0][1] - (30.0 - best_end))


@pytest.fixture(scope="module")
def solved_yard():
    site = parse_site(yard_dict({"entry": ENTRY, "goal_region": REGION}))
    return site, game_solver(site, SolverOptions(robust_rounds=3)).solve()


def test_the_game_plays_against_every_entry(solved_yard):
    """The equilibrium's and the robust placement's levels are the global attacker's over the whole entry and
    region: no point of the entry the solver did not consider does better against either."""
    site, sol = solved_yard
    assert site.mission.flies(sol.path) and site.mission.flies(sol.global_path)
    for positions, level in ((sol.positions, sol.global_detection_probability),
                             (sol.robust.positions, sol.robust.detection_probability)):
        held = [GameSolver(parse_site(yard_dict({"start": [0.0, y], "goal_region": REGION}))).global_attacker(
            positions) for y in np.linspace(1.0, 29.0, 5)]
        assert level <= min(detection_probability(a.hazard) for a in held) + 1e-6
    assert sol.robust.detection_probability >= sol.global_detection_probability - 1e-12
    assert site.mission.flies(sol.robust.path)
    assert detection_probability(cumulative_hazard(sol.robust.path, sol.robust.positions, site)) == pytest.approx(
        sol.robust.detection_probability, abs=1e-9)


def test_the_solution_file_carries_the_entry_and_region(solved_yard, tmp_path, capsys):
    _, sol = solved_yard
    doc = json.loads(json.dumps(solution_to_dict(sol), allow_nan=False))
    assert doc["mission"]["entry"] == ENTRY and doc["mission"]["goal_region"] == REGION
    site_file, out = tmp_path / "yard.yaml", tmp_path / "yard.json"
    site_file.write_text(yaml.safe_dump(yard_dict({"entry": ENTRY, "goal_region": REGION})))
    assert main(["solve", str(site_file), "--out", str(out), "--quiet"]) == 0
    assert read_solution(out).mission["entry"] == ENTRY
    capsys.readouterr()
    assert main(["evaluate", str(site_file), str(out)]) == 0
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(yard_dict({"entry": [[0.0, 1.0], [3.0, 29.0]], "goal_region": REGION})))
    capsys.readouterr()
    assert main(["solve", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "attacker.missions[0].entry" in err[0] and "Traceback" not in err[0]


def test_the_bundled_site_of_entry_segments():
    site = load_site(bundled_site("case_study_edges"))
    assert [m.entry.tolist() for m in site.missions] == [[[0.0, 0.0], [0.0, 100.0]], [[0.0, 0.0], [100.0, 0.0]]]
    assert all(m.goal_region is not None and m.ends_at(np.array([90.0, 90.0])) for m in site.missions)


def test_occlusion_with_an_entry_is_refused_by_name(tmp_path, capsys):
    doc = modified(yard_dict({"entry": ENTRY, "goal_region": REGION}), "model.occlusion", True)
    with pytest.raises(SiteError) as err:
        GameSolver(parse_site(doc))
    assert err.value.field == "model.occlusion"
    site_file = tmp_path / "occluded.yaml"
    site_file.write_text(yaml.safe_dump(doc))
    capsys.readouterr()
    assert main(["solve", str(site_file), "--quiet"]) == 2
    err_lines = capsys.readouterr().err.strip().splitlines()
    refusals = [line for line in err_lines if "model.occlusion" in line]
    assert len(refusals) == 1 and not any("Traceback" in line for line in err_lines)
