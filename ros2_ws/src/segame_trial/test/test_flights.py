import json
import math

import numpy as np
import pytest
import yaml
from segame_planner.site import load_site
from segame_testing.sites import short_trial_site_dict
from segame_trial.flights import (
    Pair,
    flight_plan,
    flight_prediction,
    flight_window,
    read_flight_plan,
    sweep_period,
    write_json,
)
from segame_trial.trial import predicted_detection


@pytest.fixture
def site(tmp_path):
    path = tmp_path / "short_trial.yaml"
    path.write_text(yaml.safe_dump(short_trial_site_dict()))
    return load_site(path)


def straight(site) -> Pair:
    m = site.mission
    s = np.linspace(0.0, 1.0, m.steps + 1)[:, None]
    return Pair(m.start + s * (m.goal - m.start), np.array([[20.0, 13.0]]))


def test_whole_window_at_phase_zero_is_the_models_own_prediction(site):
    """One camera, every step flown, the planned phase: the flight's prediction is predicted_detection's."""
    pair = straight(site)
    assert flight_window(site, pair) == (0, site.mission.steps)
    assert math.isclose(flight_prediction(site, pair, (0, site.mission.steps), 0.0),
                        predicted_detection(site, pair.path, pair.positions), rel_tol=1e-12)


def test_a_whole_period_of_phase_is_no_phase_and_a_shorter_window_predicts_less(site):
    pair = straight(site)
    full = (0, site.mission.steps)
    p = [flight_prediction(site, pair, full, phase) for phase in (0.0, 0.3, 1.0)]
    assert math.isclose(p[0], p[2], rel_tol=1e-9) and not math.isclose(p[0], p[1], rel_tol=1e-3)
    assert flight_prediction(site, pair, (2, 6), 0.3) < p[1]


def test_window_keeps_only_the_steps_near_a_camera_when_it_sees_none(site):
    m = site.mission
    far_west = np.column_stack([np.linspace(-100.0, 30.0, m.steps + 1), np.full(m.steps + 1, 7.0)])
    # camera at (20, 13), range 10 m + 5 m margin: |x - 20| <= 13.7 m at y = 7 -> x >= 6.3 m, waypoint 7 of 8
    # (x = 13.75) is the first inside; one step before it is kept, so the drone waits out of reach. Neither waypoint
    # in reach lies in the arc the camera sees (46 and 59 deg off its sweep centre, south; it sees 10 + 15 + 10)
    assert flight_window(site, Pair(far_west, np.array([[20.0, 13.0]]))) == (6, 8)


def test_window_keeps_only_the_steps_a_camera_can_see_and_loses_none_of_the_models_p_d(site):
    m = site.mission
    across = np.column_stack([np.linspace(0.0, 40.0, m.steps + 1), np.full(m.steps + 1, 7.0)])  # 5 m a step
    pair = Pair(across, np.array([[20.0, 13.0]]))
    # by hand: the camera at (20, 13) sweeps south +- 10 deg with a 30 deg view, seen up to 10 + 15 + ANGLE_MARGIN
    # (10) = 35 deg off south; x = 20 lies 6 m south of it (0 deg), x = 15 and 25 lie 39.8 deg off; in reach (15 m)
    # are x = 10..30, waypoints 2..6
    assert flight_window(site, pair) == (3, 5)
    for phase in (0.0, 0.3, 0.7):
        assert math.isclose(flight_prediction(site, pair, (3, 5), phase), flight_prediction(site, pair, (1, 7), phase),
                            rel_tol=1e-3)


def test_plan_epoch_puts_the_windows_first_step_at_launch_and_moves_back_by_the_phase(site, tmp_path):
    pair = straight(site)
    plan = flight_plan(site, pair, (2, 6), "p1", launch=1000.0, sweep_phase=0.25, altitude=3.0)
    assert plan.waypoints[0] == tuple(pair.path[2]) and len(plan.waypoints) == 5
    assert plan.times == [0.0, 1.0, 2.0, 3.0, 4.0]
    # step 2 is at t = launch_offset + 2 dt after the plan's epoch, then a quarter period earlier
    assert math.isclose(plan.epoch, 1000.0 - 2.0 - 0.25 * sweep_period(site))
    path = write_json(tmp_path / "plan.json", plan)
    assert read_flight_plan(path) == plan


def test_a_bad_plan_file_is_refused_naming_its_field(site, tmp_path):
    plan = flight_plan(site, straight(site), (0, 8), "p1", launch=1000.0, sweep_phase=0.0, altitude=3.0)
    doc = json.loads(plan.model_dump_json())
    for change, field in (({"times": doc["times"][::-1]}, "times"), ({"times": doc["times"][:3]}, "times"),
                          ({"epoch": -1.0}, "epoch"), ({"extra": 1}, "extra")):
        path = tmp_path / "bad.json"
        path.write_text(json.dumps({**doc, **change}))
        with pytest.raises(ValueError, match=rf"bad\.json\.?{field}"):
            read_flight_plan(path)


def pans_reached(home: float, psi0: float, half: float) -> np.ndarray:
    """[deg] the clockwise pans of a sweep's headings from `home`, sampled, unwrapped along the sweep."""
    return np.unwrap(np.radians((np.degrees(home) - np.linspace(psi0 - half, psi0 + half, 721)) % 360.0),
                     period=2 * math.pi) * 180.0 / math.pi


def test_camera_homes_put_every_placements_sweep_inside_the_pan_stops():
    from segame_planner.cli import resolve_site
    from segame_trial.flights import PAN_END_STOP, camera_homes, camera_indices

    site = load_site(resolve_site("case_study"))
    m = len(site.sensors)
    degrees = np.radians

    def placement(psi0_deg: float, half_deg: float) -> np.ndarray:
        return np.column_stack([np.zeros((m, 2)), np.full(m, degrees(psi0_deg)), np.full(m, degrees(half_deg)),
                                np.full(m, 20.0), np.zeros(m)])

    # the first placement's own home (its sweep + 10 deg) puts the second's across the stop: pans 320..380
    placements = [placement(0.0, 30.0), placement(50.0, 30.0)]
    homes = camera_homes(site, placements)
    assert sorted(homes) == sorted(site.sensors[j].id for j in camera_indices(site))
    for home in homes.values():
        assert abs(math.degrees(home) - 40.0) > 1.0  # not the first placement's own home
        for psi0, half in ((0.0, 30.0), (50.0, 30.0)):
            pans = pans_reached(home, degrees(psi0), degrees(half))
            assert pans.min() >= 0.0 and pans.max() <= PAN_END_STOP, (math.degrees(home), pans.min(), pans.max())
    # one that serves both is the first's own home; sweeps covering the circle between them get none
    assert all(abs(math.degrees(h) - 40.0) < 1e-9 for h in camera_homes(site, [placement(0.0, 30.0),
                                                                            placement(-60.0, 20.0)]).values())
    assert camera_homes(site, [placement(0.0, 100.0), placement(180.0, 100.0)]) == {}


def test_the_sim_serves_only_the_cameras_a_flown_path_comes_within_range_of():
    from segame_planner.cli import resolve_site
    from segame_trial.flights import simulated_cameras

    site = load_site(resolve_site("case_study"))  # d1..d5 directional, range 30 m, reach with the margin 35 m
    assert [s.range for s in site.sensors[:5]] == [30.0] * 5
    path = np.column_stack([np.linspace(0.0, 100.0, 101), np.zeros(101)])  # along y = 0
    positions = np.array([[50.0, 10.0], [50.0, 60.0], [50.0, 34.0], [50.0, 36.0], [150.0, 0.0]]
                         + [[0.0, 0.0]] * (len(site.sensors) - 5))
    # by hand: d1 10 m off the path, d3 34 m (inside 35), d2 60 m and d4 36 m beyond; d5 50 m past the path's end,
    # and further past the window's, which ends one waypoint after the last one near a camera (x = 84: d1 reaches
    # x = 50 + sqrt(35^2 - 10^2) = 83.5)
    assert simulated_cameras(site, [Pair(path, positions)]) == ["d1", "d3"]
    beside_d4 = Pair(path + [0.0, 2.0], positions)  # 34 m from d4, and d2 58 m
    assert simulated_cameras(site, [Pair(path, positions), beside_d4]) == ["d1", "d3", "d4"]
    far = Pair(path + [0.0, -500.0], positions)  # near none: every camera, as the window is the whole path
    assert simulated_cameras(site, [far]) == ["d1", "d2", "d3", "d4", "d5"]
