"""The pan schedule as a defender variable (schedules.py): its gradient, its limits, the defender answering with it."""

import dataclasses
import json
import math

import casadi as ca
import numpy as np
import pytest
from segame_common.pan_schedule import pan_angle
from segame_planner.bilevel import straight_path
from segame_planner.defender import initial_placement, make_defender_nlp
from segame_planner.model import cumulative_hazard, sensor_constants, site_schedules, sweep_angle
from segame_planner.schedule_defender import ScheduleDefenderNlp
from segame_planner.schedules import (
    ScheduleVariables,
    directional_indices,
    project_schedules,
    schedule_gradient,
    schedule_residual,
    schedule_violations,
    with_schedules,
)
from segame_planner.site import bundled_site, load_site, parse_site
from segame_planner.solution_io import sensor_records
from segame_testing.independent_attacker import step_probability


def optimising(site):
    return dataclasses.replace(site, schedules=dataclasses.replace(site.schedules, optimise=True))


@pytest.fixture(scope="module")
def case():
    site = optimising(load_site(bundled_site("case_study")))
    return site, straight_path(site), initial_placement(site, np.random.default_rng(4))


def test_the_nlps_sweep_formula_is_the_drivers_clock():
    """model.sweep_angle (both backends) against segame_common.pan_schedule (what ptz_driver runs), phase as a time
    shift, over many periods and signs."""
    rng = np.random.default_rng(0)
    t = np.linspace(-50.0, 400.0, 4001)
    for _ in range(20):
        psi0, half, period, phase = rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(2, 90), rng.uniform(-7, 7)
        ours = sweep_angle(t, psi0, half, period, phase)
        clock = pan_angle(t + phase * period / (2 * math.pi), psi0, half, period)
        assert np.max(np.abs(ours - clock)) < 1e-9
        symbolic = ca.Function("f", [], [sweep_angle(ca.DM(t), psi0, half, period, phase, ca)])()["o0"]
        assert np.max(np.abs(np.array(symbolic).ravel() - ours)) < 1e-12


def test_closed_form_schedule_gradient_matches_casadi_automatic_derivatives(case):
    """schedule_gradient (numpy, by hand) against ca.gradient of the model's J written through model.py in CasADi."""
    site, path, d0 = case
    rng = np.random.default_rng(1)
    variables = ScheduleVariables(site)
    X = ca.MX.sym("X", len(site.sensors), 2)
    Zp = ca.MX.sym("Zp", site.mission.steps + 1, 2)
    J = variables.hazard(Zp, X)
    f = ca.Function("J", [variables.vector, ca.vec(X), ca.vec(Zp)], [J, ca.gradient(J, variables.vector)])
    index = directional_indices(site)
    times = site.mission.step_times[:-1]
    checked = 0
    for _ in range(6):
        placement = d0.copy()
        placement[index, 2] += rng.uniform(-0.5, 0.5, len(index))
        placement[index, 3] = rng.uniform(0.3, 1.2, len(index))
        placement[index, 4] = rng.uniform(20.0, 80.0, len(index))
        placement[index, 5] = rng.uniform(0.0, 2 * math.pi, len(index))
        u = 2 * math.pi * times[None, :] / placement[index, 4:5] + placement[index, 5:6]
        if np.min(np.abs(np.cos(u))) < 1e-6:  # a step on a turning point: the slope is one-sided there
            continue
        value, automatic = f(variables.pack(placement), placement[:, :2].T.ravel(), path.T.ravel())
        assert float(value) == pytest.approx(cumulative_hazard(path, placement, site), rel=1e-12)
        closed = schedule_gradient(path, placement, site)[index]
        automatic = np.array(automatic).ravel().reshape(4, len(index)).T
        assert np.max(np.abs(closed - automatic)) <= 1e-9 * max(np.max(np.abs(automatic)), 1e-12)
        checked += 1
    assert checked >= 4


def square_site(**schedules):
    """One 10 m square building at the map's centre, one camera on its south wall, the attacker's way north along
    x = 40, east of it: the camera would see most of it by looking east and north, along or through its wall."""
    return optimising(parse_site({
        "map": {"x_min": 0, "x_max": 60, "y_min": 0, "y_max": 60},
        "attacker": {"start": [40, 2], "goal": [40, 58], "max_speed": 2.0, "horizon": 40.0, "steps": 40},
        "model": {"peak_detection": 0.3, "sigma": 0.001},
        "buildings": [{"id": "b", "vertices": [[25, 25], [35, 25], [35, 35], [25, 35]]}],
        "sensors": [{"id": "cam", "kind": "directional", "building": "b", "range": 30, "fov_deg": 30,
                     "psi0_deg": -40, "half_sweep_deg": 20, "pan_rate_deg_s": 5, "position": [30, 25], "fixed": True}],
        "schedules": schedules,
    }))


def test_a_sweep_never_looks_into_its_own_wall():
    """The NLP's own answer (before any projection) keeps the field of view out of the wall the camera is on, though
    the path lies behind that wall; the check is the plain geometry, independent of the NLP's smoothed normal."""
    site = square_site()
    path = straight_path(site)
    nlp = ScheduleDefenderNlp(site)
    start = project_schedules(site, initial_placement(site, np.random.default_rng(0)))
    result = nlp.solve(path, start)
    assert result.success, result.status
    raw = nlp.raw_answer
    psi0, half = raw[0, 2], raw[0, 3]
    for limit in (psi0 - half, psi0 + half):  # the south wall's outward normal is -y: the wedge stays below y = 25
        assert math.sin(limit) <= -math.sin(math.radians(15.0)) + 1e-6
    assert any(abs(math.sin(limit) + math.sin(math.radians(15.0))) < 1e-4 for limit in (psi0 - half, psi0 + half))
    assert schedule_violations(site, result.solution) == []
    assert schedule_violations(site, with_schedules(raw[:, :2], [[0.0, 0.3, 20.0, 0.0]]))  # looking east would


def test_the_pan_speed_stays_within_the_drivers_levels():
    site = square_site(min_pan_rate_deg_s=2.0, max_pan_rate_deg_s=3.0)
    path = straight_path(site)
    result = ScheduleDefenderNlp(site).solve(path, initial_placement(site, np.random.default_rng(0)))
    speed = math.degrees(4 * result.solution[0, 3] / result.solution[0, 4])
    assert 2.0 - 1e-6 <= speed <= 3.0 + 1e-6
    assert schedule_violations(site, result.solution) == []
    too_fast = result.solution.copy()
    too_fast[0, 4] /= 2.0
    assert any("pans at" in v for v in schedule_violations(site, too_fast))


def test_the_schedule_residual_vanishes_only_at_a_stationary_schedule():
    """After the joint NLP the schedule's KKT residual is small relative to J; a phase moved off the optimum is not."""
    site = square_site()
    path = straight_path(site)
    result = ScheduleDefenderNlp(site).solve(path, initial_placement(site, np.random.default_rng(0)))
    J = cumulative_hazard(path, result.solution, site)
    assert schedule_residual(path, result.solution, site) < 0.1 * J  # IPOPT stops on a kink, near the maximum
    moved = result.solution.copy()
    moved[0, 5] += 0.3
    assert schedule_residual(path, moved, site) > 2.0 * J


def test_the_joint_answer_beats_the_sites_sweep(case):
    """On the case study's straight path the defender answering with its schedules gets more J than with the site's
    sweeps at the same mounts, and every schedule keeps its limits."""
    site, path, d0 = case
    nlp = make_defender_nlp(site)
    result = nlp.solve(path, d0)
    fixed = with_schedules(result.solution[:, :2], site_schedules(site))
    assert result.hazard > cumulative_hazard(path, fixed, site)
    assert schedule_violations(site, result.solution) == []


def test_a_solution_files_schedules_recompute_without_segame(case):
    """The sensor records a solution file carries (psi0, half_sweep, period, phase), read by the independent model
    of segame_testing: the same P_d as the solver's for a placement with chosen schedules."""
    site, path, d0 = case
    placement = d0.copy()
    placement[directional_indices(site), 5] = np.linspace(0.3, 5.0, len(directional_indices(site)))
    doc = json.loads(json.dumps({"model": dataclasses.asdict(site.model), "sensors": sensor_records(site, placement)}))
    times = site.mission.step_times
    J = -sum(math.log1p(-float(step_probability(path[k, 0], path[k, 1], times[k], doc))) for k in range(len(path) - 1))
    assert J == pytest.approx(cumulative_hazard(path, placement, site), rel=1e-9)
    assert J != pytest.approx(cumulative_hazard(path, with_schedules(placement[:, :2], site_schedules(site)), site),
                              rel=1e-6)


def test_the_constants_take_the_placements_schedules(case):
    site, _, d0 = case
    from segame_planner.model import placement_constants

    c = placement_constants(sensor_constants(site), d0)
    index = directional_indices(site)
    assert np.array_equal(c.psi0[index], d0[index, 2]) and np.array_equal(c.phase[index], d0[index, 5])


def test_the_game_with_schedules_returns_them_everywhere_the_defender_answers(case, tmp_path):
    """A short solve of the case study with schedules: the returned and robust placements carry schedules within
    their limits, and the solution file's P_d recomputes from the JSON alone (segame_testing's model)."""
    from segame_planner.bilevel import solve_game
    from segame_planner.options import SolverOptions
    from segame_planner.solution_io import solution_to_dict

    site = case[0]
    sol = solve_game(site, SolverOptions(max_rounds=2, max_reinitializations=0, descent_rounds=0,
                                         unconverged_robust_rounds=0, robust_rounds=1))
    assert sol.positions.shape == (len(site.sensors), 6) and sol.robust.positions.shape == sol.positions.shape
    assert schedule_violations(site, sol.positions) == [] and schedule_violations(site, sol.robust.positions) == []
    doc = json.loads(json.dumps(solution_to_dict(sol), allow_nan=False))
    times, pts = doc["path"]["times"], np.asarray(doc["path"]["waypoints"], dtype=float)
    J = -sum(math.log1p(-float(step_probability(pts[k, 0], pts[k, 1], times[k], doc))) for k in range(len(pts) - 1))
    assert -math.expm1(-J) == pytest.approx(sol.detection_probability, rel=1e-9)


def test_the_plan_publishes_each_cameras_chosen_sweep_and_phase(case):
    """mounts_message of a placement with schedules: the PanSchedule each ptz_driver receives points the camera where
    the solver scored it at every step (the phase travels as the message's epoch), and the evaluate service's
    reading of those mounts (site_for_mounts) gives back the same J."""
    from segame_common.pan_schedule import PanSchedule
    from segame_common.time_conversions import seconds_from_time, time_from_seconds
    from segame_msgs.msg import AttackerPath
    from segame_planner.conversions import mounts_message, site_for_mounts
    from segame_planner.model import headings, placement_constants
    from std_msgs.msg import Header

    site, path, d0 = case
    epoch = 1_800_000_000.0
    placement = d0.copy()
    index = directional_indices(site)
    placement[index, 5] = np.linspace(0.4, 6.0, len(index))
    mounts = list(mounts_message(site, placement, epoch, Header(frame_id="map"), "p").mounts)
    times = site.mission.step_times[:-1]
    cos_h, sin_h = headings(placement_constants(sensor_constants(site), placement), times)
    for j in index:
        s = mounts[j].schedule
        sent = PanSchedule(s.psi0, s.half_sweep, s.period, seconds_from_time(s.epoch))
        psi = sent.angle(epoch + times)
        assert np.max(np.abs(np.cos(psi) - cos_h[j])) < 1e-6 and np.max(np.abs(np.sin(psi) - sin_h[j])) < 1e-6
        assert seconds_from_time(s.epoch) >= epoch
    launch = AttackerPath(launch_time=time_from_seconds(epoch + site.mission.launch_offset))
    described = site_for_mounts(site, mounts, launch, epoch)
    narrow = placement[:, :2]
    assert cumulative_hazard(path, narrow, described) == pytest.approx(cumulative_hazard(path, placement, site),
                                                                       rel=1e-6)


def test_the_joint_defender_ends_no_lower_than_the_fixed_sweeps_kept_to_the_limits():
    """A defender that chooses its sweeps may play the fixed-sweep game's placements with those sweeps projected onto
    the limits (GameSolver.fixed_schedule_starts); its robust placement, measured by the same global attacker, is at
    least as secure as each of them. On the tiny site the joint alternation's own placement is less secure (P_d
    0.096 against the projected fixed robust placement's 0.116), so a robust placement started from it alone fails."""
    from segame_planner.bilevel import GameSolver
    from segame_planner.model import detection_probability
    from segame_planner.options import SolverOptions
    from segame_testing.sites import tiny_site_dict

    doc = tiny_site_dict(steps=8)
    doc["schedules"] = {"optimise": True}
    solver = GameSolver(parse_site(doc), SolverOptions(max_rounds=2, max_reinitializations=0, descent_rounds=0,
                                                       robust_rounds=1))
    sol = solver.solve()
    starts = solver.fixed_schedule_starts()
    assert len(starts) == 2 and all(schedule_violations(solver.site, p) == [] for p, _ in starts)
    levels = [detection_probability(solver.global_attacker(p, a).hazard) for p, a in starts]
    assert sol.robust.detection_probability >= max(levels) - 1e-12
    assert schedule_violations(solver.site, sol.robust.positions) == []


def test_the_fixed_sweep_sub_solve_stops_with_the_solve_it_is_part_of(monkeypatch):
    """The fixed-sweep game (GameSolver.fixed_schedule_starts) runs within its parent's deadline and cancellation: a
    parent cancelled during the sub-solve's first round leaves it at that round, where on its own it plays on."""
    from segame_planner.bilevel import GameSolver
    from segame_planner.options import SolverOptions
    from segame_testing.sites import tiny_site_dict

    doc = tiny_site_dict(steps=8)
    doc["schedules"] = {"optimise": True}
    options = SolverOptions(max_rounds=3, max_reinitializations=0, descent_rounds=0, tolerance=1e-12,
                            unconverged_robust_rounds=0)
    parent = GameSolver(parse_site(doc), options)
    played = []
    original = GameSolver.play_round

    def play_round(self, *args, **kwargs):
        played.append(self is parent)
        if self is not parent:
            parent.cancelled = True  # as a newer request to the planner does, from another thread
        return original(self, *args, **kwargs)

    monkeypatch.setattr(GameSolver, "play_round", play_round)
    starts = parent.fixed_schedule_starts()
    assert played == [False] and len(starts) >= 1
    parent.cancelled = False
    played.clear()
    alone = GameSolver(dataclasses.replace(parent.site, schedules=dataclasses.replace(parent.site.schedules,
                                                                                      optimise=False)), options)
    alone.solve()
    assert len(played) > 1  # the tolerance is out of reach: only the stop ends the sub-solve after one round
