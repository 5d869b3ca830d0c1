"""Sites of several missions (entries.py): the schema, the worst case over the missions, the file, the CLI."""

import json
import math

import numpy as np
import pytest
import yaml
from segame_planner.bilevel import GameSolver
from segame_planner.cli import main
from segame_planner.entries import MissionGame, game_solver
from segame_planner.model import detection_probability
from segame_planner.options import SolverOptions
from segame_planner.site import SiteError, parse_site
from segame_planner.solution_io import read_solution, solution_to_dict
from segame_testing.independent_attacker import lattice_attacker, step_probability
from segame_testing.sites import DELETE, case_study_dict, missions_site_dict, modified


def field_of(doc: dict) -> str:
    with pytest.raises(SiteError) as err:
        parse_site(doc)
    return err.value.field


def test_a_bad_mission_is_named_by_its_index():
    base = missions_site_dict()
    assert field_of(modified(base, "attacker.missions[1].goal", [20.0, 15.0])) == "attacker.missions[1].goal"
    assert field_of(modified(base, "attacker.missions[0].start", [-5.0, 15.0])) == "attacker.missions[0].start"
    assert field_of(modified(base, "attacker.missions[1].goal", "far")) == "attacker.missions[1].goal"
    assert field_of(modified(base, "attacker.missions", [])) == "attacker.missions"
    assert field_of(modified(base, "attacker.start", [2.0, 15.0])) == "attacker"  # both ways at once
    single = case_study_dict()
    assert field_of(modified(single, "attacker.goal", DELETE)) == "attacker"
    far = modified(base, "attacker.missions[1].goal", [38.0, 29.0])
    far = modified(far, "attacker.horizon", 15.5)
    assert field_of(far) == "attacker.missions[1].goal"  # 36 m in reach, 43 m not


def test_a_site_of_one_mission_keeps_its_solver_and_file():
    site = parse_site(case_study_dict())
    assert site.entries == () and len(site.missions) == 1
    assert type(game_solver(site)) is GameSolver
    two = parse_site(missions_site_dict())
    assert len(two.missions) == 2 and type(game_solver(two)) is MissionGame
    np.testing.assert_array_equal(two.mission.start, two.missions[0].start)


@pytest.fixture(scope="module")
def two_missions():
    site = parse_site(missions_site_dict())
    return site, game_solver(site, SolverOptions(robust_rounds=3)).solve()


def independent_levels(site_doc: dict, doc: dict) -> list[float]:
    """Each mission's P_d of the independent lattice attacker (segame_testing, no segame code) against the file."""
    levels = []
    for m in site_doc["attacker"]["missions"]:
        one = {**site_doc, "attacker": {**{k: v for k, v in site_doc["attacker"].items() if k != "missions"}, **m}}
        levels.append(lattice_attacker(one, doc))
    return levels


def path_detection_probability(waypoints: list, doc: dict) -> float:
    pts, times = np.asarray(waypoints, dtype=float), doc["path"]["times"]
    J = -sum(math.log1p(-float(step_probability(pts[k, 0], pts[k, 1], times[k], doc))) for k in range(len(pts) - 1))
    return -math.expm1(-J)


def test_the_global_attacker_takes_the_cheapest_mission(two_missions):
    """Against the returned placement, the global attacker's P_d is the least over the missions, here the second
    listed: a global attacker held to the first mission reads 0.14 against the independent lattice's 0.13 on the
    second."""
    site, sol = two_missions
    doc = json.loads(json.dumps(solution_to_dict(sol), allow_nan=False))
    independent = independent_levels(missions_site_dict(), doc)
    assert int(np.argmin(independent)) == 1
    assert sol.global_detection_probability <= min(independent) + 1e-3
    per_mission = [detection_probability(GameSolver(site.for_mission(i)).global_attacker(sol.positions).hazard)
                   for i in range(2)]
    assert sol.global_detection_probability == pytest.approx(min(per_mission), abs=1e-9)
    assert doc["result"]["attacker_mission"] == 1 == int(np.argmin(per_mission))
    start = doc["missions"][doc["result"]["attacker_mission"]]["start"]
    assert doc["global_path"][0] == pytest.approx(start)
    assert path_detection_probability(doc["global_path"], doc) == pytest.approx(sol.global_detection_probability,
                                                                                rel=1e-9)


def test_the_equilibrium_plays_the_attackers_best_mission(two_missions):
    _, sol = two_missions
    assert sol.status == "converged"
    assert sol.path_mission == sol.attacker_mission == 1
    doc = solution_to_dict(sol)
    assert doc["path"]["waypoints"][0] == pytest.approx(doc["missions"][1]["start"])
    assert doc["mission"]["start"] == pytest.approx(doc["missions"][1]["start"])


def test_the_robust_placement_holds_on_every_mission(two_missions):
    site, sol = two_missions
    r = sol.robust
    assert r is not None and len(r.mission_detection_probabilities) == 2
    per_mission = [detection_probability(GameSolver(site.for_mission(i)).global_attacker(r.positions).hazard)
                   for i in range(2)]
    assert r.detection_probability == pytest.approx(min(per_mission), abs=1e-9)
    assert r.mission == int(np.argmin(per_mission))
    assert r.detection_probability >= sol.global_detection_probability - 1e-12


def test_solve_and_evaluate_a_site_of_two_missions(tmp_path, capsys):
    site_file, out = tmp_path / "two.yaml", tmp_path / "two.json"
    site_file.write_text(yaml.safe_dump(missions_site_dict()))
    assert main(["solve", str(site_file), "--out", str(out), "--quiet"]) == 0
    doc = read_solution(out)
    assert [m.start for m in doc.missions] == [(2.0, 15.0), (2.0, 1.5)]
    capsys.readouterr()
    assert main(["evaluate", str(site_file), str(out)]) == 0
    printed = dict(line.rsplit(None, 1) for line in capsys.readouterr().out.splitlines())
    assert float(printed["P_d global vs d"]) == pytest.approx(doc.result["global_detection_probability"], abs=1e-6)


def test_without_a_stationary_pair_the_plan_is_the_security_level_over_the_missions():
    """One round, no restart: the returned path is the global attacker's on its cheapest mission, so P_d is the
    placement's security level over both missions."""
    site = parse_site(missions_site_dict())
    sol = game_solver(site, SolverOptions(max_rounds=1, max_reinitializations=0, descent_rounds=0,
                                          unconverged_robust_rounds=0)).solve()
    assert sol.status != "converged"
    assert sol.path_mission == sol.attacker_mission
    assert sol.detection_probability == pytest.approx(sol.global_detection_probability, abs=1e-12)
    assert sol.detection_probability == pytest.approx(min(sol.mission_detection_probabilities), abs=1e-12)
    doc = solution_to_dict(sol)
    assert doc["path"]["waypoints"][0] == pytest.approx(doc["missions"][sol.path_mission]["start"])
