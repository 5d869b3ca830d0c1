import math

import numpy as np
import pytest
from segame_sim.world.flight import STEPS_KEPT, Flight, FlightLimits, TimedPath, read_path_csv, straight_path


def test_the_vehicle_keeps_its_speed_and_acceleration_limits_and_reaches_the_goal():
    path = straight_path((0.0, 0.0), (30.0, 0.0), horizon=10.0, launch=100.0, altitude=5.0)  # asks for 3 m/s
    flight = Flight(path, FlightLimits(max_speed=1.0, max_accel=2.0))
    ts = np.arange(95.0, 140.0, 0.05)
    states = [flight.state(t) for t in ts]
    speeds = np.array([np.linalg.norm(v) for _, v in states])
    accels = np.abs(np.diff(speeds)) / 0.05
    assert speeds.max() <= 1.0 + 1e-9
    assert accels.max() <= 2.0 + 1e-6
    assert np.allclose(states[0][0], [0.0, 0.0, 5.0])  # holds the start before launch
    p, _ = flight.state(140.0)
    assert np.linalg.norm(p - [30.0, 0.0, 5.0]) < 0.05  # 30 m at 1 m/s: there by 131 s


def test_the_same_flight_whichever_instants_are_asked():
    path = TimedPath(np.array([0.0, 4.0, 9.0]), np.array([[0, 0, 3], [3, 1, 3], [4, 5, 4.0]]))
    limits = FlightLimits(wind=(1.0, -0.5), gust=0.8, seed=3)
    dense, sparse = Flight(path, limits), Flight(path, limits)
    for t in np.arange(0.0, 12.0, 0.013):
        dense.state(t)
    for t in (0.0, 12.0):
        b = sparse.state(t)
    a = dense.state(12.0)
    assert np.allclose(a[0], b[0]) and np.allclose(a[1], b[1])


def test_the_same_flight_whenever_it_is_first_asked():
    """The sim starts whenever it starts, before the launch or after it (a loaded machine, a restart); the
    drone's flight is a function of the path and time alone."""
    path = TimedPath(np.array([100.0, 104.0, 109.0]), np.array([[0, 0, 3], [3, 1, 3], [4, 5, 4.0]]))
    early, late, after = Flight(path), Flight(path), Flight(path)
    early.state(91.2345)
    late.state(99.9871)
    after.state(103.4567)
    for t in np.arange(103.5, 112.0, 0.0371):
        a, b, c = early.state(t), late.state(t), after.state(t)
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]), t
        assert np.array_equal(a[0], c[0]) and np.array_equal(a[1], c[1]), t


def test_wind_pushes_the_vehicle_off_a_hover_and_the_loop_holds_it_near():
    hover = TimedPath(np.array([0.0]), np.array([[0.0, 0.0, 2.0]]))
    flight = Flight(hover, FlightLimits(wind=(3.0, 0.0), drag=0.6))
    flight.state(0.0)  # the clock starts at the first question
    p, _ = flight.state(30.0)
    assert 0.1 < p[0] < 3.0 and abs(p[1]) < 1e-9  # pushed downwind, held within metres


def test_path_csv_errors_name_the_row(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("t_s,x_m,y_m\n0,1,2\n1,x,3\n")
    with pytest.raises(ValueError, match="p.csv:3"):
        read_path_csv(f, 0.0, 2.0)
    f.write_text("t,x,y\n")
    with pytest.raises(ValueError, match="t_s, x_m, y_m"):
        read_path_csv(f, 0.0, 2.0)
    with pytest.raises(ValueError, match="No such file"):
        read_path_csv(tmp_path / "none.csv", 0.0, 2.0)
    f.write_text("t_s,x_m,y_m,z_m\n0,0,0,\n2,2,0,3\n")
    path = read_path_csv(f, 10.0, 2.0)
    assert path.points[0, 2] == 2.0 and path.times[1] == 12.0 and math.isclose(path.points[1, 2], 3.0)


def test_a_new_path_at_an_instant_flies_one_trajectory_however_late_it_is_told():
    """Two Flights told the same new path at the same instant, one before it integrated that far and one 3 s
    after (it integrates the switch again), fly the same trajectory; a third told nothing flies another."""
    first = TimedPath(np.array([0.0, 10.0]), np.array([[0, 0, 3], [10, 0, 3.0]]))
    second = TimedPath(np.array([4.0, 14.0]), np.array([[4, 0, 3], [4, 10, 3.0]]))
    limits = FlightLimits(max_speed=2.0, wind=(0.5, 0.2), gust=0.5, seed=1)
    early, late, unchanged = Flight(first, limits), Flight(first, limits), Flight(first, limits)
    early.state(3.0)
    early.set_path(second, at=4.003)
    for t in np.arange(0.0, 7.0, 0.05):
        late.state(t)
        unchanged.state(t)
    late.set_path(second, at=4.003)
    for t in (5.0, 7.0, 12.0):
        a, b = early.state(t), late.state(t)
        assert np.allclose(a[0], b[0], atol=1e-12) and np.allclose(a[1], b[1], atol=1e-12), t
    assert np.linalg.norm(unchanged.state(12.0)[0] - early.state(12.0)[0]) > 3.0
    assert np.allclose(early.state(4.0)[0], unchanged.state(4.0)[0])  # the same up to the switch


def test_many_setpoints_fold_into_the_path_flown():
    """A setpoint stream (a switch every 20 ms for 30 s) keeps only the switches the kept states need."""
    path = TimedPath(np.array([0.0]), np.array([[0.0, 0.0, 3.0]]))
    flight = Flight(path, FlightLimits(max_speed=2.0))
    for t in np.arange(0.0, 30.0, 0.02):
        flight.state(t)
        flight.set_path(TimedPath(np.array([t]), np.array([[t / 10.0, 0.0, 3.0]])), at=t)
    assert len(flight._switch_steps) <= STEPS_KEPT // 2 + 1
    assert abs(flight.state(30.5)[0][0] - 2.98) < 0.1
