"""Mounting rules (mounting.py): every check here is computed in the test from the site dict, not by mounting.py."""

import numpy as np
import pytest
from segame_planner.bilevel import solve_game
from segame_planner.defender import DefenderNlp, defender_best_response, scan_best_response
from segame_planner.montecarlo.scenario import scenario_dict
from segame_planner.mounting import enforce
from segame_planner.options import SolverOptions
from segame_planner.site import SiteError, bundled_site, load_site, parse_site
from segame_testing.sites import case_study_dict, modified

FEW_ROUNDS = SolverOptions(max_rounds=2, max_reinitializations=0, descent_rounds=0, exploitability=False)


def edges_of(vertices) -> list[tuple[np.ndarray, np.ndarray]]:
    v = np.asarray(vertices, dtype=float)
    return [(v[i], v[(i + 1) % len(v)]) for i in range(len(v))]


def point_segment_distance(p, a, b) -> float:
    e = b - a
    t = min(1.0, max(0.0, float(np.dot(p - a, e) / np.dot(e, e))))
    return float(np.linalg.norm(a + t * e - p))


def check_rules(data: dict, positions: np.ndarray, fixed: dict[int, list[float]] = ()) -> None:
    """The rules as the site file states them: separation, mountable segments (or edges), fixed mounts."""
    separation = data.get("mounting", {}).get("min_separation", 1.0)
    buildings = {b["id"]: b for b in data["buildings"]}
    for j, s in enumerate(data["sensors"]):
        if j in fixed:
            assert positions[j].tolist() == list(fixed[j]), s["id"]
            continue
        b = buildings[s["building"]]
        segments = ([(np.asarray(p, float), np.asarray(q, float)) for p, q in b["mountable"]]
                    if "mountable" in b else edges_of(b["vertices"]))
        off = min(point_segment_distance(positions[j], a, c) for a, c in segments)
        assert off <= 1e-6, (s["id"], positions[j], off)  # on the wall itself: the solver's contract
    gaps = np.linalg.norm(positions[:, None, :] - positions[None, :, :], axis=2) + np.eye(len(positions)) * 1e9
    assert gaps.min() >= separation - 1e-6, gaps.min()


def straight_path(site) -> np.ndarray:
    return np.linspace(site.mission.start, site.mission.goal, site.mission.steps + 1)


@pytest.mark.parametrize("seed", range(60))
def test_enforced_scan_keeps_separation_on_montecarlo_sites(seed):
    data = modified(scenario_dict(seed), "mounting", {"min_separation": 2.0})
    site = parse_site(data)
    raw, _ = scan_best_response(site, straight_path(site), 300)
    check_rules(data, enforce(site, raw))


def test_the_scan_alone_would_break_the_separation():
    """Why the rules matter: J separates over sensors, so two sensors of a kind on one building share a mount."""
    broken = 0
    for seed in range(60):
        site = parse_site(scenario_dict(seed))
        raw, _ = scan_best_response(site, straight_path(site), 300)
        gaps = np.linalg.norm(raw[:, None] - raw[None, :], axis=2) + np.eye(len(raw)) * 1e9
        broken += gaps.min() < 1.0
    assert broken >= 10


@pytest.mark.parametrize("name", ["case_study", "airfield", "kilometre"])
def test_enforced_scan_keeps_the_rules_on_bundled_sites(name):
    import yaml

    data = yaml.safe_load(bundled_site(name).read_text())
    data["mounting"] = {"min_separation": 3.0}
    site = parse_site(data)
    raw, _ = scan_best_response(site, straight_path(site), 300)
    check_rules(data, enforce(site, raw))


@pytest.mark.parametrize("seed", [3, 11])
def test_defender_best_response_keeps_the_rules(seed):
    """Scan and IPOPT polish together, on Monte Carlo sites where the scan alone collapses two sensors."""
    data = modified(scenario_dict(seed), "mounting", {"min_separation": 2.0})
    site = parse_site(data)
    result = defender_best_response(site, straight_path(site), DefenderNlp(site), 300)
    check_rules(data, result.solution)


@pytest.fixture(scope="module")
def constrained_case_study():
    """Case study with d2 fixed off its best mount, b1's sensors (d1, o1) on one 6 m stretch, 4 m apart."""
    data = case_study_dict()
    data["sensors"][1].update(position=[58.0, 25.0], fixed=True)  # a corner of b2
    data["buildings"][0]["mountable"] = [[[22.0, 30.0], [28.0, 30.0]]]  # part of b1's north edge
    data["mounting"] = {"min_separation": 4.0}
    return data, solve_game(parse_site(data), FEW_ROUNDS)


def test_solve_keeps_fixed_sensors_and_segments(constrained_case_study, solution_doc):
    data, sol = constrained_case_study
    check_rules(data, sol.positions, fixed={1: [58.0, 25.0]})
    check_rules(data, sol.initial_positions, fixed={1: [58.0, 25.0]})
    free = np.asarray(solution_doc["sensors"][1]["position"])  # the same solve without the rules
    assert np.linalg.norm(free - [58.0, 25.0]) > 1.0


@pytest.mark.parametrize(("path", "value", "field"), [
    ("sensors[0].fixed", True, "sensors[0].fixed"),
    ("buildings[0].mountable", [[[20.0, 15.0], [35.0, 30.0]]], "buildings[0].mountable[0]"),
    ("buildings[0].mountable", [], "buildings[0].mountable"),
    ("mounting", {"per_type": {"omni": {"max_per_building": 0}}}, "sensors[5].building"),
    ("mounting", {"min_separation": 40.0}, "mounting"),
    ("mounting", {"min_separation": -1.0}, "mounting.min_separation"),
    ("sensors[0].fixed", "yes", "sensors[0].fixed"),
])
def test_bad_rules_name_the_field(path, value, field):
    with pytest.raises(SiteError) as err:
        parse_site(modified(case_study_dict(), path, value))
    assert err.value.field == field, err.value


def test_default_separation_is_not_zero():
    site = load_site(bundled_site("case_study"))
    proposed = np.array([site.building(s.building).vertices[0] for s in site.sensors], dtype=float)
    proposed[0], proposed[5] = [35.0, 20.0], [35.0, 20.2]  # d1 and o1, both on b1, 0.2 m apart
    positions = enforce(site, proposed)
    assert np.linalg.norm(positions[0] - positions[5]) == pytest.approx(1.0, abs=1e-6)


def test_a_rule_that_holds_a_mount_back_is_not_an_ascent():
    """d1 pushed 1 m from o1 along b1's edge, J rising towards o1: the separation blocks that way, so the mount
    is stationary; with the separation dropped, the same gradient is an ascent."""
    from segame_planner.mounts import boundary_stationarity

    data = case_study_dict()
    south = np.array([[20.0, 15.0], [35.0, 15.0]])  # b1's south edge runs east from (20, 15)
    for kept, rule in ((True, 1.0), (False, 0.0)):
        site = parse_site(modified(data, "mounting", {"min_separation": rule}))
        positions = np.array([site.building(s.building).vertices[0] for s in site.sensors], dtype=float)
        positions[5] = [27.0, 15.0]  # o1
        positions[0] = [26.0, 15.0]  # d1, 1 m west of o1
        grad = np.zeros_like(positions)
        grad[0] = south[1] - south[0]  # J rises eastwards, into o1
        residual = boundary_stationarity(site, positions, grad)[0]
        assert (residual == 0.0) if kept else (residual > 1.0), (rule, residual)
