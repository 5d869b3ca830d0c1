"""A serving camera told the next flight (a seed, a truth log) or moved to another plan's mount draws what a
camera started afresh with those draws, and a copy of the drone (the truth process', a camera process') starts
the next flight from the path's first point, as a fresh one: the trial flies its flights in one running facility
on this."""

import csv
import math

import numpy as np
from segame_sim.fakes.pan_model import PanModel, PanModelConfig
from segame_sim.fakes.video import CameraVideo, VideoConfig
from segame_sim.plan_cameras import CameraSetup, SimCamera
from segame_sim.world.drone_copy import DroneCopy
from segame_sim.world.flight import Flight, FlightLimits, TimedPath
from segame_sim.world.objects import Drone, Prism
from segame_sim.world.site import World

WORLD = World((Prism(np.array([[10.0, -5.0], [14.0, -5.0], [14.0, 5.0], [10.0, 5.0]]), 8.0),), (-50, 50, -50, 50),
              {}, "0" * 64)
NOW = 1_700_000_123.25  # [s] the fake clock every frame is drawn at


def video(seed: int, mount=(0.0, 0.0, 4.0), log=None) -> CameraVideo:
    model = PanModel(PanModelConfig(counts_per_degree=20.0, start_pan=5.0), clock=lambda: NOW)
    drone = Drone(np.array([30.0, 1.0, 4.0]), 0.0)
    return CameraVideo(VideoConfig(mount=mount, home_heading=0.1, width=160, height=90, fps=10.0, seed=seed), WORLD,
                       model, lambda t: drone, log)


def test_a_new_flight_draws_as_a_fresh_camera_of_its_seed_and_logs_to_its_own_file(tmp_path):
    first, second = tmp_path / "first.csv", tmp_path / "second.csv"
    running = video(1, log=first)
    before = running._tick_frame(1)[0]
    running.frame(0, 0)  # one row in the first flight's log
    running.new_flight(7, second)
    after = running._tick_frame(2)[0]
    fresh = video(7)._tick_frame(2)[0]
    assert np.array_equal(after, fresh)
    assert not np.array_equal(video(1)._tick_frame(2)[0], after)  # the seed changed what is drawn
    assert np.array_equal(before, video(1)._tick_frame(1)[0])
    running.frame(3, 5)
    rows = [list(csv.reader(p.open())) for p in (first, second)]
    assert [r[:2] for r in rows[0][1:]] == [["0", "0"]] and [r[:2] for r in rows[1][1:]] == [["3", "5"]]
    assert rows[0][0] == rows[1][0]  # each file has its header


def test_a_moved_camera_draws_as_one_installed_there_with_its_home():
    running = video(3)
    running._tick_frame(1)
    running.move((2.0, -1.0, 4.0))
    assert np.array_equal(running._tick_frame(2)[0], video(3, mount=(2.0, -1.0, 4.0))._tick_frame(2)[0])
    assert not np.array_equal(running._tick_frame(3)[0], video(3)._tick_frame(3)[0])


def test_a_camera_moves_only_to_a_sweep_its_pan_range_reaches_from_its_home():
    setup = CameraSetup("d1", (0.0, 0.0, 4.0), psi0=0.0, half_sweep=math.radians(30.0), width=64, height=36)
    camera = SimCamera(setup, WORLD, ("admin", "pw"), lambda t: None)
    try:
        home = setup.home_heading  # 40 deg: pans 10..70 reach the sweep
        assert camera.move((1.0, 2.0, 4.0), math.radians(-100.0), math.radians(20.0)) == ""
        assert camera.setup.home_heading == home and camera.setup.mount == (1.0, 2.0, 4.0)
        assert camera.state.video.config.mount == (1.0, 2.0, 4.0)
        why = camera.move((5.0, 5.0, 4.0), math.radians(50.0), math.radians(20.0))  # pans 350..30: across the stop
        assert "outside 0..355" in why, why
        assert camera.setup.mount == (1.0, 2.0, 4.0) and camera.setup.home_heading == home
    finally:
        camera.stop()


def test_a_drone_copy_starts_the_next_flight_from_its_path_as_a_fresh_flight():
    """As the truth process' and each camera process' copy do."""
    path = TimedPath(np.array([100.0, 110.0]), np.array([[0.0, 0.0, 3.0], [10.0, 0.0, 3.0]]))
    drone = DroneCopy(FlightLimits(), Flight(path, FlightLimits()))
    drone.flight.state(105.0)
    limits = FlightLimits(wind=(0.5, -0.25), seed=9)
    nxt = TimedPath(np.array([200.0, 210.0]), np.array([[-5.0, 4.0, 3.0], [5.0, 4.0, 3.0]]))
    drone.new_flight(limits)
    assert drone.flight is None
    drone.tell(nxt, 150.0)
    fresh = Flight(nxt, limits)
    for t in (199.0, 203.5, 212.0):
        np.testing.assert_allclose(drone.flight.state(t)[0], fresh.state(t)[0], atol=1e-12)


def test_a_drone_drawn_from_launch_is_in_no_frame_before_its_launch_and_holds_its_start_otherwise():
    """A trial's drone takes off at its launch: before it, no camera draws it (a drone held in view would be learnt
    into the background and leave its ghost where it starts); by default it holds the path's first point."""
    path = TimedPath(np.array([100.0, 110.0]), np.array([[0.0, 0.0, 3.0], [10.0, 0.0, 3.0]]))
    held = DroneCopy(FlightLimits(), Flight(path, FlightLimits()))
    np.testing.assert_allclose(held.drone_at(90.0).position, [0.0, 0.0, 3.0])
    limits = FlightLimits(drawn_from_launch=True)
    drawn = DroneCopy(limits, Flight(path, limits))
    assert drawn.drone_at(99.99) is None
    np.testing.assert_allclose(drawn.drone_at(100.0).position, [0.0, 0.0, 3.0], atol=1e-9)
    nxt = TimedPath(np.array([200.0, 210.0]), np.array([[-5.0, 4.0, 3.0], [5.0, 4.0, 3.0]]))
    drawn.new_flight(limits)
    drawn.tell(nxt, 150.0)  # the next flight's path, told before its launch
    assert drawn.drone_at(199.0) is None
    assert drawn.drone_at(205.0) is not None
    drawn.tell(TimedPath(np.array([206.0, 216.0]), np.array([[0.0, 4.0, 3.0], [9.0, 4.0, 3.0]])), 206.0)
    assert drawn.drone_at(207.0) is not None  # a new plan mid-flight: the drone flies on, in view
