"""The `planner` executable as its own process: latched plan, values equal to the library, services, bad input."""

import json
import math
import re
import time

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Point
from nav_msgs.msg import Path as NavPath
from rcl_interfaces.srv import GetParameters
from segame_common.qos import PLAN_QOS
from segame_msgs.msg import AttackerPath, SensorMount, SensorMountArray, SolutionSummary
from segame_msgs.srv import EvaluatePlacement, SolveSite
from segame_planner.site import bundled_site, load_site
from segame_testing.sites import case_study_dict, modified

CASE = bundled_site("case_study")


def params_file(tmp_path, site_file: str, **solver) -> str:
    doc = {"planner": {"ros__parameters": {"site_file": site_file, "frame_id": "map",
                                           "solver": {"seed": 0, **solver}}}}
    path = tmp_path / "planner.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def wait_plan(ros, timeout=60.0):
    boxes = {t: ros.collect(m, f"/segame/plan/{t}", PLAN_QOS) for t, m in
             (("mounts", SensorMountArray), ("attacker_path", AttackerPath), ("summary", SolutionSummary),
              ("path", NavPath))}
    assert ros.spin_until(lambda: all(boxes.values()), timeout), {k: len(v) for k, v in boxes.items()}
    return boxes


def test_late_subscriber_gets_plan_matching_the_library(processes, ros, tmp_path, solved):
    planner = processes.start("segame_planner", "planner", params_file=params_file(tmp_path, str(CASE)))
    planner.wait_for_output(r"plan \S+: converged", timeout=120)
    time.sleep(0.5)  # subscribe only after the plan was published
    boxes = wait_plan(ros)
    mounts, path, summary = boxes["mounts"][-1], boxes["attacker_path"][-1], boxes["summary"][-1]
    assert mounts.plan_id == path.plan_id == summary.plan_id != ""
    assert mounts.site_hash == load_site(CASE).site_hash
    assert mounts.header.frame_id == "map" and len(boxes["path"][-1].poses) == len(path.waypoints)
    # the same site through `segame solve --seed 0` (separate process, same defaults) gives the same plan
    cli = solved("case_study")
    assert cli.proc.returncode == 0, cli.proc.stderr
    expected = json.loads(cli.solution.read_text())
    assert summary.detection_probability == pytest.approx(expected["result"]["detection_probability"], abs=1e-6)
    assert summary.exploitability == pytest.approx(expected["result"]["exploitability"], abs=1e-6)
    got = np.array([[m.position.x, m.position.y] for m in mounts.mounts])
    np.testing.assert_allclose(got, [s["position"] for s in expected["sensors"]], atol=1e-5)
    np.testing.assert_allclose([[p.x, p.y] for p in path.waypoints], expected["path"]["waypoints"], atol=1e-4)
    assert [m.sensor_id for m in mounts.mounts] == [s["id"] for s in expected["sensors"]]
    raw = {s["id"]: s for s in yaml.safe_load(CASE.read_text())["sensors"]}
    assert [m.position.z for m in mounts.mounts] == [raw[m.sensor_id].get("mount_height", 4.0) for m in mounts.mounts]
    assert mounts.mounts[0].schedule.period == pytest.approx(expected["sensors"][0]["period"])
    assert all(math.isfinite(v) for v in (summary.cumulative_hazard, summary.attacker_residual,
                                          summary.defender_residual, summary.exploitability))
    epoch = mounts.mounts[0].schedule.epoch
    assert all(m.schedule.epoch == epoch for m in mounts.mounts) and epoch.sec > 1_600_000_000

    # evaluate service: the plan's own pair evaluates to the published P_d
    client = ros.node.create_client(EvaluatePlacement, "/segame/planner/evaluate")
    res = ros.call(client, EvaluatePlacement.Request(mounts=mounts.mounts, path=path))
    assert res.success, res.message
    assert res.detection_probability == pytest.approx(summary.detection_probability, abs=1e-9)
    bad = EvaluatePlacement.Request(mounts=mounts.mounts[:-1], path=path)
    res = ros.call(client, bad)
    assert not res.success and "no mount for sensors" in res.message


def test_resolve_while_responsive(processes, ros, tmp_path):
    planner = processes.start("segame_planner", "planner", params_file=params_file(tmp_path, str(CASE)))
    planner.wait_for_output(r"plan \S+: converged", timeout=120)
    first = wait_plan(ros)["summary"][-1].plan_id
    solve = ros.node.create_client(SolveSite, "/segame/planner/solve")
    params = ros.node.create_client(GetParameters, "/planner/get_parameters")
    assert solve.wait_for_service(timeout_sec=10) and params.wait_for_service(timeout_sec=10)
    future = solve.call_async(SolveSite.Request(options_yaml="{initializer: stp_rrt, max_reinitializations: 1}"))
    planner.wait_for_output(r"initializer stp_rrt", timeout=30)
    answered_during_solve = 0
    while not future.done():
        p = params.call_async(GetParameters.Request(names=["frame_id"]))
        t0 = time.monotonic()
        assert ros.spin_until(p.done, timeout=5.0), "parameter query not answered while solving"
        if not future.done():
            answered_during_solve += 1
            assert p.result().values[0].string_value == "map"
        ros.spin_until(future.done, timeout=0.3)
        assert time.monotonic() - t0 < 120
    assert answered_during_solve >= 1
    result = future.result()
    assert result.success, result.message
    summaries = ros.collect(SolutionSummary, "/segame/plan/summary", PLAN_QOS)
    assert ros.spin_until(lambda: summaries and summaries[-1].plan_id != first, timeout=10)


def test_bad_site_fails_cleanly_then_recovers(processes, ros, tmp_path):
    bad = tmp_path / "bad_site.yaml"
    bad.write_text(yaml.safe_dump(modified(case_study_dict(), "sensors[3].building", "b42")))
    planner = processes.start("segame_planner", "planner", params_file=params_file(tmp_path, str(bad)))
    line = planner.wait_for_output(r"invalid input: .*", timeout=60).group(0)
    assert "sensors[3].building" in line and "Traceback" not in planner.output
    diags = ros.collect(DiagnosticArray, "/diagnostics", 10)
    assert ros.spin_until(lambda: any(s.level == DiagnosticStatus.ERROR and "sensors[3].building" in s.message
                                      for d in diags for s in d.status), timeout=10)
    mounts = ros.collect(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
    ros.spin_until(lambda: bool(mounts), timeout=2.0)
    assert mounts == [] and planner.running()

    solve = ros.node.create_client(SolveSite, "/segame/planner/solve")
    res = ros.call(solve, SolveSite.Request(site_file=str(bad)))
    assert not res.success and "sensors[3].building" in res.message
    off_edge = tmp_path / "off_edge.yaml"  # an entry segment that is on no map edge
    attacker = {k: v for k, v in case_study_dict()["attacker"].items() if k not in ("start", "goal")}
    attacker["missions"] = [{"entry": [[0.0, 10.0], [20.0, 40.0]], "goal": [95.0, 95.0]}]
    off_edge.write_text(yaml.safe_dump(modified(case_study_dict(), "attacker", attacker)))
    res = ros.call(solve, SolveSite.Request(site_file=str(off_edge)))
    assert not res.success and "attacker.missions[0].entry" in res.message and planner.running()
    west_edge = tmp_path / "west_edge.yaml"  # the same on the map's west edge: solved
    attacker["missions"] = [{"entry": [[0.0, 10.0], [0.0, 90.0]], "goal": [95.0, 95.0]}]
    west_edge.write_text(yaml.safe_dump(modified(case_study_dict(), "attacker", attacker)))
    res = ros.call(solve, SolveSite.Request(site_file=str(west_edge)), timeout=120)
    assert res.success, res.message
    res = ros.call(solve, SolveSite.Request(site_file=str(CASE)), timeout=120)
    assert res.success, res.message
    assert ros.spin_until(lambda: bool(mounts), timeout=10)
    assert all(math.isfinite(m.position.x) for m in mounts[-1].mounts)


def test_bad_parameter_is_named_and_node_stays_up(processes, ros, tmp_path):
    planner = processes.start("segame_planner", "planner",
                              params_file=params_file(tmp_path, str(CASE), tolerance=-1.0))
    planner.wait_for_output(r"parameter solver.tolerance: .*fix it in the params file", timeout=60)
    diags = ros.collect(DiagnosticArray, "/diagnostics", 10)
    assert ros.spin_until(lambda: any(s.level == DiagnosticStatus.ERROR for d in diags for s in d.status), 10)
    mounts = ros.collect(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
    ros.spin_until(lambda: bool(mounts), timeout=2.0)
    assert mounts == [] and planner.running()


HOSTILE_SITES = {  # file text -> a word the one-line answer must hold
    "list for an id": (yaml.safe_dump(modified(case_study_dict(), "buildings[0].id", ["b1"])), "buildings[0].id"),
    "mapping for an id": (yaml.safe_dump(modified(case_study_dict(), "sensors[0].id", {"a": 1})), "sensors[0].id"),
    "letters in a vertex": (yaml.safe_dump(modified(case_study_dict(), "buildings[1].vertices",
                                                    [[55, 10], ["7x", 12], [72, 28]])), "buildings[1].vertices[1][0]"),
    "400-digit number": (yaml.safe_dump(case_study_dict()).replace("x_max: 100.0", "x_max: " + "9" * 400), "map.x_max"),
    "100k nested brackets": ("a: " + "[" * 100_000 + "]" * 100_000, "nest"),
    "billion laughs": ("a: &a [x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
                       "c: [*b, *b, *b, *b, *b, *b, *b, *b, *b]\n", "alias"),
    "binary file": ("\udcff\udcfe\x00\x01", "UTF-8"),
    "duplicated key": (yaml.safe_dump(case_study_dict()) + "map: {x_min: 0, x_max: 5, y_min: 0, y_max: 5}\n",
                       "given twice"),
    "typo'd key": (yaml.safe_dump(modified(case_study_dict(), "sensor", [])), "did you mean 'sensors'"),
    "5 MB file": ("name: x\n" + "# padding\n" * 500_000, "bytes allowed"),
    "goal too far around the buildings": (yaml.safe_dump(modified(case_study_dict(), "attacker.max_speed", 1.28)),
                                          "around the buildings"),
}


def test_hostile_requests_get_one_line_answers_and_the_node_keeps_its_plan(processes, ros, tmp_path):
    nested = tmp_path / "nested.yaml"
    nested.write_text(HOSTILE_SITES["100k nested brackets"][0])
    planner = processes.start("segame_planner", "planner", params_file=params_file(tmp_path, str(nested)))
    planner.wait_for_output(r"invalid input: .*nest", timeout=60)
    solve = ros.node.create_client(SolveSite, "/segame/planner/solve")
    evaluate = ros.node.create_client(EvaluatePlacement, "/segame/planner/evaluate")
    mounts = ros.collect(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
    paths = ros.collect(AttackerPath, "/segame/plan/attacker_path", PLAN_QOS)
    good = ros.call(solve, SolveSite.Request(site_file=str(CASE)), timeout=120)
    assert good.success, good.message
    assert ros.spin_until(lambda: bool(mounts) and bool(paths), timeout=10)
    plan_id = mounts[-1].plan_id
    for label, (text, words) in HOSTILE_SITES.items():
        site = tmp_path / "hostile.yaml"
        site.write_bytes(text.encode("utf-8", "surrogateescape"))
        res = ros.call(solve, SolveSite.Request(site_file=str(site)), timeout=60)
        assert not res.success and words in res.message and "\n" not in res.message, (label, res.message)
    for options, words in (("{max_rounds: '3'}", "options.max_rounds"), ("[1, 2]", "options_yaml"),
                           ("{occlusion: 'no'}", "options.occlusion"), ("{a: &x 1, b: *x}", "alias"),
                           ("{tolerence: 1e-3}", "did you mean 'tolerance'"),
                           ("{grid_cell: 50.0}", "options.grid_cell")):
        res = ros.call(solve, SolveSite.Request(site_file=str(CASE), options_yaml=options), timeout=60)
        assert not res.success and words in res.message, (options, res.message)
    far = AttackerPath(plan_id=plan_id, waypoints=[Point(x=1e308, y=-1e308)] * len(paths[-1].waypoints))
    res = ros.call(evaluate, EvaluatePlacement.Request(mounts=mounts[-1].mounts, path=far))
    assert not res.success and "path.waypoints[0]" in res.message
    moved = [SensorMount(sensor_id=m.sensor_id, position=Point(x=m.position.x + 18.0, y=m.position.y))
             for m in mounts[-1].mounts]
    res = ros.call(evaluate, EvaluatePlacement.Request(mounts=moved, path=paths[-1]))
    assert not res.success and "off the boundary" in res.message
    # every bad request left the published plan alone, and it still evaluates
    res = ros.call(evaluate, EvaluatePlacement.Request(mounts=mounts[-1].mounts, path=paths[-1]))
    assert res.success and mounts[-1].plan_id == plan_id, res.message
    assert planner.running() and "Traceback" not in planner.output


def test_evaluate_answers_for_the_plan_the_moment_it_is_published(processes, ros, tmp_path):
    mounts = ros.collect(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
    paths = ros.collect(AttackerPath, "/segame/plan/attacker_path", PLAN_QOS)
    evaluate = ros.node.create_client(EvaluatePlacement, "/segame/planner/evaluate")
    processes.start("segame_planner", "planner", params_file=params_file(tmp_path, str(CASE)))
    assert ros.spin_until(lambda: bool(mounts) and bool(paths), timeout=120)
    res = ros.call(evaluate, EvaluatePlacement.Request(mounts=mounts[-1].mounts, path=paths[-1]))
    assert res.success, res.message


def test_sigint_stops_it_in_the_middle_of_a_solve(processes, tmp_path):
    """SIGINT while IPOPT is busy (the occlusion LNE takes 8-20 s): the process exits 0 without finishing the
    solve (no plan logged), within the supervisor's SIGINT window; how fast it stops is not judged here, as it
    depends on machine load."""
    planner = processes.start("segame_planner", "planner",
                              params_file=params_file(tmp_path, str(CASE), occlusion=True, max_rounds=40))
    planner.wait_for_output(r"solving site", timeout=60)
    time.sleep(2.0)
    assert planner.running()
    assert planner.stop() == 0
    assert not re.search(r"plan \S+: ", planner.output), planner.output[-2000:]
    assert "Traceback" not in planner.output


def test_runtime_parameter_changes_are_checked_by_the_option_schema(processes, ros, tmp_path):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    planner = processes.start("segame_planner", "planner", params_file=params_file(tmp_path, str(CASE)))
    planner.wait_for_output(r"plan \S+: converged", timeout=120)
    client = ros.node.create_client(SetParameters, "/planner/set_parameters")
    text = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="magic")
    res = ros.call(client, SetParameters.Request(parameters=[Parameter(name="solver.initializer", value=text)]))
    assert not res.results[0].successful and "solver.initializer" in res.results[0].reason
    good = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="stp_rrt")
    res = ros.call(client, SetParameters.Request(parameters=[Parameter(name="solver.initializer", value=good)]))
    assert res.results[0].successful, res.results[0].reason
    assert planner.running()


def test_a_site_of_two_missions_publishes_the_plan_of_the_attackers_best_entry(processes, ros, tmp_path):
    """The node solves a site of several missions as the library does (entries.py): the published path flies the
    mission the global attacker takes (the second listed), and the plan can be evaluated."""
    from segame_planner.entries import game_solver
    from segame_planner.options import SolverOptions
    from segame_testing.sites import missions_site_dict

    site_file = tmp_path / "two_missions.yaml"
    site_file.write_text(yaml.safe_dump(missions_site_dict()))
    expected = game_solver(load_site(site_file), SolverOptions(seed=0)).solve()
    assert expected.path_mission == expected.attacker_mission == 1
    processes.start("segame_planner", "planner", params_file=params_file(tmp_path, str(site_file)))
    boxes = wait_plan(ros, timeout=120)
    path, summary = boxes["attacker_path"][-1], boxes["summary"][-1]
    start = missions_site_dict()["attacker"]["missions"][1]["start"]
    assert [path.waypoints[0].x, path.waypoints[0].y] == pytest.approx(start)
    assert summary.global_attacker_detection_probability == pytest.approx(
        expected.global_detection_probability, abs=1e-9)
    evaluate = ros.node.create_client(EvaluatePlacement, "/segame/planner/evaluate")
    res = ros.call(evaluate, EvaluatePlacement.Request(mounts=boxes["mounts"][-1].mounts, path=path))
    assert res.success, res.message
    assert res.detection_probability == pytest.approx(expected.detection_probability, abs=1e-9)


HUGE_OPTIONS = "{scan_points: 100000, rrt_iterations: 1000000, initializer: stp_rrt, max_rounds: 100000}"


def test_a_huge_solve_gives_way_to_the_next_and_evaluate_judges_the_mounts_schedule(processes, ros, tmp_path):
    """Issue 34: a solve with valid but huge options (hours of work) is answered 'superseded' by the next request,
    which solves; /evaluate with a NaN period in a mount's schedule names that field (it evaluates the schedule
    the mounts carry, not the plan's)."""
    planner = processes.start("segame_planner", "planner", params_file=params_file(tmp_path, str(CASE)))
    boxes = wait_plan(ros, timeout=120)
    evaluate = ros.node.create_client(EvaluatePlacement, "/segame/planner/evaluate")
    bad = list(boxes["mounts"][-1].mounts)
    j = next(k for k, m in enumerate(bad) if m.schedule.period > 0.0)
    bad[j].schedule.period = math.nan
    res = ros.call(evaluate, EvaluatePlacement.Request(mounts=bad, path=boxes["attacker_path"][-1]))
    assert not res.success and f"mounts[{j}].schedule.period" in res.message, res.message
    solve = ros.node.create_client(SolveSite, "/segame/planner/solve")
    assert solve.wait_for_service(timeout_sec=10)
    huge = solve.call_async(SolveSite.Request(site_file=str(CASE), options_yaml=HUGE_OPTIONS))
    planner.wait_for_output(r"initializer stp_rrt", timeout=30)
    normal = solve.call_async(SolveSite.Request(site_file=str(CASE)))
    assert ros.spin_until(lambda: huge.done() and normal.done(), timeout=300), \
        f"huge answered {huge.done()}, the next {normal.done()}\n{planner.output[-1500:]}"
    assert not huge.result().success and "superseded" in huge.result().message, huge.result().message
    assert normal.result().success, normal.result().message
    assert planner.running() and "Traceback" not in planner.output
