"""Cue-to-track: the policy's state machine, and a driver holding a moving drone on a simulated axis,
then rejoining its sweep."""

import math

import numpy as np
import pytest
from segame_common.pan_schedule import PanSchedule, wrap_angle
from segame_ptz.cue import ON_CONFIRM, Cue, CueConfig, CueRay, CueTrack, bearing
from segame_ptz.driver import MountFrame, PtzDriver
from segame_ptz.tracking import STOP, PanTracker
from segame_testing.rejoin import Rejoin
from test_driver_core import SimulatedAxis, calibrated

HFOV = math.radians(87.0)
PERIOD = 40.0
HELD = 2.0  # [s]


def track(tid=1, stamp=0.0, confirmed=True, camera="cam", position=(10.0, 10.0, 5.0), velocity=(0.0, 0.0, 0.0)):
    return CueTrack(tid, stamp, np.array(position), np.array(velocity), confirmed, camera)


def test_a_cue_starts_only_on_a_confirmed_track_naming_this_camera_and_ends_on_time():
    cue = Cue("cam", CueConfig(mode=ON_CONFIRM, max_time=5.0))
    cue.set_mount((0.0, 0.0, 4.0))
    cue.offer(track(confirmed=False), 0.0)
    cue.offer(track(camera="other"), 0.0)
    cue.offer(track(position=(math.nan, 1.0, 1.0)), 0.0)
    assert cue.refused == 1
    assert cue.reference(0.0, PERIOD) is None
    cue.offer(track(position=(0.0, 10.0, 5.0), velocity=(-1.0, 0.0, 0.0)), 1.0)
    bearing = cue.reference(1.0, PERIOD)
    assert bearing is not None
    travel = CueConfig().velocity_time * -math.expm1(-10.0 / CueConfig().velocity_time)  # in 10 s from its stamp
    assert bearing(np.array([0.0, 10.0])) == pytest.approx([math.pi / 2, math.atan2(10.0, -travel)])
    for t in np.arange(1.1, 6.0, 0.1):
        cue.offer(track(stamp=t), t)
        assert cue.reference(t, PERIOD) is not None
    assert cue.reference(6.0, PERIOD) is None and "are up" in cue.last_end
    cue.offer(track(stamp=6.1), 6.1)  # the same track is never cued twice
    cue.offer(track(tid=2, stamp=6.1), 6.1)  # nor another within a sweep period
    assert cue.reference(6.2, PERIOD) is None
    later = 6.0 + PERIOD + 0.1
    cue.offer(track(tid=2, stamp=later), later)
    assert cue.reference(later, PERIOD) is not None and cue.count == 2


def test_a_cue_ends_when_its_track_is_lost_or_ended_and_never_starts_when_off():
    cue = Cue("cam", CueConfig(mode=ON_CONFIRM, track_timeout=1.0))
    cue.set_mount((0.0, 0.0, 4.0))
    cue.offer(track(), 0.0)
    assert cue.reference(1.0, PERIOD) is not None
    assert cue.reference(1.05, PERIOD) is None and "unheard" in cue.last_end
    cue = Cue("cam", CueConfig(mode=ON_CONFIRM))
    cue.set_mount((0.0, 0.0, 4.0))
    cue.offer(track(), 0.0)
    assert cue.reference(0.0, PERIOD) is not None
    cue.track_ended(1, 0.5, PERIOD)
    assert cue.reference(0.5, PERIOD) is None and cue.last_end == "the track ended"
    off = Cue("cam", CueConfig())
    off.set_mount((0.0, 0.0, 4.0))
    off.offer(track(), 0.0)
    assert off.reference(0.0, PERIOD) is None
    with pytest.raises(ValueError, match="cue_mode"):
        CueConfig(mode="always")


def test_a_cue_ends_when_the_tracker_gives_its_track_to_another_camera():
    """Live (bench_tracker_live.py --cue): cam_west's detector lost the drone while cued, the tracker named
    cam_east, and both cameras left their sweeps for one track while cue_cameras is 1."""
    cue = Cue("cam", CueConfig(mode=ON_CONFIRM))
    cue.set_mount((0.0, 0.0, 4.0))
    cue.offer(track(), 0.0)
    assert cue.reference(0.0, PERIOD) is not None
    cue.offer(track(stamp=0.1, camera=""), 0.1)  # named nobody for a moment: the cue holds
    assert cue.reference(0.1, PERIOD) is not None
    cue.offer(track(stamp=0.2, camera="other"), 0.2)
    assert cue.reference(0.2, PERIOD) is None and "other" in cue.last_end
    cue.offer(track(stamp=0.3), 0.3)  # the same track is not cued again
    assert cue.reference(0.3, PERIOD) is None


def test_the_cue_follows_the_track_s_velocity_decaying_with_velocity_time():
    """p + v T (1 - exp(-dt / T)) ahead of the stamp, p + v dt before it (a state the tracker predicted to now)."""
    moving = track(stamp=2.0, position=(10.0, 0.0, 5.0), velocity=(0.0, 1.0, 0.0))
    mount = np.zeros(3)
    ahead = 1.0 - math.exp(-1.5)
    assert bearing(moving, mount, np.array([0.0, 3.5]), 1.0) == pytest.approx(
        [math.atan2(-2.0, 10.0), math.atan2(ahead, 10.0)])
    assert bearing(moving, mount, np.array([3.5])) == pytest.approx([math.atan2(1.5, 10.0)])
    cue = Cue("cam", CueConfig(mode=ON_CONFIRM, velocity_time=1.0))
    cue.set_mount(mount)
    cue.offer(moving, 2.0)
    assert cue.reference(2.0, PERIOD)(np.array([3.5])) == pytest.approx([math.atan2(ahead, 10.0)])
    with pytest.raises(ValueError, match="cue_velocity_time"):
        CueConfig(velocity_time=0.0)


def test_a_cue_given_to_another_camera_ends_though_the_next_message_names_none():
    """The tracker names the other camera, then no camera (the other one stopped seeing the track too) before this
    driver ticks: the cue ends all the same. Live seed 7 (docs/tracker.md) had both cameras cue track 1 at once."""
    cue = Cue("cam", CueConfig(mode=ON_CONFIRM))
    cue.set_mount((0.0, 0.0, 4.0))
    cue.offer(track(), 0.0)
    assert cue.reference(0.0, PERIOD) is not None
    cue.offer(track(stamp=0.1, camera="other"), 0.1)
    cue.offer(track(stamp=0.2, camera=""), 0.2)
    assert cue.reference(0.2, PERIOD) is None and "other" in cue.last_end
    later = 0.2 + PERIOD
    cue.offer(track(tid=2, stamp=later), later)  # the next cue starts clean: a message naming none holds it
    assert cue.reference(later, PERIOD) is not None
    cue.offer(track(tid=2, stamp=later + 0.1, camera=""), later + 0.1)
    assert cue.reference(later + 0.1, PERIOD) is not None


def test_a_cued_axis_closes_on_a_slow_drone_at_its_fast_levels():
    """A drone hovering 10 deg beside the still axis when the cue starts: the sweep's rule (levels no faster than
    1.25 times the target's speed) left a still target the slowest level (1.2 deg/s here, 8 s to close 10 deg); a
    cue may use every level."""
    axis = SimulatedAxis(start_deg=180.0)
    frame = MountFrame(home_heading=math.pi, clockwise=True)
    driver = PtzDriver(lambda: axis, calibrated(), frame, lambda level, msg: None)
    driver.set_schedule(PanSchedule(0.0, math.radians(60.0), PERIOD, 0.0))
    driver.cue = Cue("cam", CueConfig(mode=ON_CONFIRM))
    driver.cue.set_mount((0.0, 0.0, 0.0))
    drone = 4.0 * np.array([math.cos(math.radians(10.0)), math.sin(math.radians(10.0)), 0.0])
    reached = math.inf
    for k in range(int(8.0 * 20)):
        t = k / 20.0
        axis.advance(t)
        if k % 2 == 0:
            driver.cue.offer(CueTrack(1, t, drone, np.zeros(3), True, "cam"), t)
        driver.tick(t)
        if abs(wrap_angle(math.radians(10.0) - frame.to_map(axis.pan))) <= math.radians(1.0):
            reached = min(reached, t)
    assert reached <= 4.0, reached


def test_an_axis_ahead_of_a_slow_drone_stops_for_it_in_a_cue_not_on_a_sweep():
    """The axis panning at its slowest level (1.2 deg/s) 6 deg ahead of a target moving its way at 1.5 deg/s: on a
    sweep a Stop there is barred (levels pace a sweep: a Stop would only hunt), in a cue it is the only command that
    lets the drone catch up (live, the axis ran 5-7 deg ahead of a drone at the turn of its circle for 3 s)."""
    now, position = 5.0, 100.0

    def target(t: np.ndarray) -> np.ndarray:
        return position - 6.0 + 1.5 * (np.asarray(t) - now)

    chosen = {}
    for cue in (False, True):
        planner = PanTracker(calibrated())
        planner.sent(0.0, (1, 0))
        chosen[cue] = planner.choose(now, position, target, 0.05, cue=cue)
    assert chosen == {False: (1, 0), True: STOP}


def test_a_cue_follows_its_track_while_one_camera_alone_sees_it():
    """Live (bench_tracker_live.py --cue): the cued camera's detector lost the drone while the camera turned, the
    3-D track became the other camera's ray, and the cue ended a second later, 14-63 % of it on the drone."""
    cue = Cue("cam", CueConfig(mode=ON_CONFIRM, track_timeout=1.0))
    cue.set_mount((0.0, 0.0, 4.0))
    cue.offer(track(position=(10.0, 0.0, 4.0), velocity=(0.0, 1.0, 0.0)), 0.0)
    assert cue.reference(0.0, PERIOD) is not None
    # the other camera's ray, from (10, -10, 4) due north at 1.5 s: the drone on it nearest (10, 1.5, 4)
    other = CueRay(np.array([10.0, -10.0, 4.0]), math.pi / 2, 0.0)
    for t in np.arange(0.5, 3.0, 0.5):
        cue.offer(CueTrack(1, 1.5, np.zeros(3), np.zeros(3), True, "", other), t)
    bearing = cue.reference(2.5, PERIOD)
    assert bearing is not None, cue.last_end
    # held there: a ray says nothing of the drone's motion (the 3-D state's 1 m/s would have it at (10, 2.5) at 2.5 s)
    assert bearing(np.array([1.5, 2.5])) == pytest.approx([math.atan2(1.5, 10.0), math.atan2(1.5, 10.0)])
    # its own ray at 3 s, 30 deg left of the 3-D state's bearing: the drone 10.1 m out (that state's range) on it
    own = CueRay(np.array([0.0, 0.0, 4.0]), math.radians(30.0), 0.0)
    cue.offer(CueTrack(1, 3.0, np.zeros(3), np.zeros(3), True, "cam", own), 3.2)
    bearing = cue.reference(3.2, PERIOD)
    assert bearing is not None
    assert bearing(np.array([3.0, 4.0])) == pytest.approx([math.radians(30.0), math.radians(30.0)])
    assert float(np.linalg.norm(cue.active.position - cue.mount)) == pytest.approx(math.hypot(10.0, 3.0))
    cue.offer(CueTrack(2, 3.2, np.zeros(3), np.zeros(3), True, "cam", own), 3.2)  # a ray never starts a cue
    assert cue.active.track_id == 1 and cue.count == 1


def hold_and_rejoin(speed: float, cue_start=2.0, cue_time=8.0, rate=20.0, settle=10.0):
    """A drone 25 m out flying across the view at `speed`; the cue begins at `cue_start`. Returns the
    fraction of the cue's samples with the drone in the frame's central third, how long after the
    cue's end the pan is back within 1 deg of psi(t) (and stays so for HELD s: passing through the
    schedule on the way is not being on it), and the RMS error [deg] over `settle` s from then."""
    axis = SimulatedAxis(start_deg=180.0)
    frame = MountFrame(home_heading=math.pi, clockwise=True)
    schedule = PanSchedule(0.0, math.radians(60.0), PERIOD, 0.0)  # 6 deg/s, within the axis' 7.3
    driver = PtzDriver(lambda: axis, calibrated(), frame, lambda level, msg: None)
    driver.set_schedule(schedule)
    driver.cue = Cue("cam", CueConfig(mode=ON_CONFIRM, max_time=cue_time))
    driver.cue.set_mount((0.0, 0.0, 4.0))
    p0 = 25.0 * np.array([math.cos(math.radians(20)), math.sin(math.radians(20)), 0.0]) + [0, 0, 12.0]
    v = speed * np.array([-math.sin(math.radians(20)), math.cos(math.radians(20)), 0.0])
    central, rejoin = [], Rejoin(held=HELD)
    end = cue_start + cue_time
    for k in range(int((end + PERIOD + settle) * rate)):
        t = k / rate
        axis.advance(t)
        position = p0 + v * (t - cue_start)
        if k % 2 == 0 and t >= cue_start:  # /segame/tracks at 10 Hz
            driver.cue.offer(CueTrack(1, t, position, v, True, "cam"), t)
        driver.tick(t)
        pan = frame.to_map(axis.pan)
        if cue_start + 0.5 <= t < end:
            central.append(abs(wrap_angle(math.atan2(position[1], position[0]) - pan)) <= HFOV / 6)
        elif t >= end:
            rejoin.add(t, abs(wrap_angle(pan - float(schedule.angle(t)))))
            if t >= rejoin.back_at + settle:
                break
    return float(np.mean(central)), rejoin.back_at - end, rejoin.rms_degrees()


def test_a_cued_driver_holds_the_drone_centred_then_rejoins_the_sweep_within_a_period():
    central, back_after, rms = hold_and_rejoin(2.5)
    assert central >= 0.9, central
    assert back_after <= PERIOD, back_after
    assert rms <= 1.0, rms


def test_a_cue_waits_for_the_axis_to_pan_the_drone_s_way_at_most_start_wait():
    """Live, most of a cue's frames off the drone came in its first 1.3 s: the cue started while the sweep carried the
    axis away from the drone, and the reversal's latency and coast came first. A pending cue starts when the axis pans
    the drone's way (or stands), the drone is within `start_within`, or after `start_wait`."""
    cfg = CueConfig(mode=ON_CONFIRM, start_wait=3.0, start_within=3.0)
    drone = 10.0 * np.array([math.cos(math.radians(10.0)), math.sin(math.radians(10.0)), 0.0])
    away, toward, near = (0.0, -0.03), (0.0, 0.03), (math.radians(8.0), -0.03)  # (map angle [rad], rate [rad/s])
    starts = {}
    for name, axis in (("away", away), ("toward", toward), ("near", near), ("unknown", None)):
        cue = Cue("cam", cfg)
        cue.set_mount((0.0, 0.0, 0.0))
        for t in np.arange(0.0, 5.0, 0.1):
            cue.offer(CueTrack(1, t, drone, np.zeros(3), True, "cam"), t)
            if cue.reference(t, PERIOD, axis) is not None:
                starts[name] = (round(t, 1), cue.started)
                break
    assert starts == {"away": (3.0, 3.0), "toward": (0.0, 0.0), "near": (0.0, 0.0), "unknown": (0.0, 0.0)}
    with pytest.raises(ValueError, match="cue_start_wait"):
        CueConfig(start_wait=-1.0)


def test_a_waiting_cue_is_dropped_when_its_track_goes_to_another_camera_or_unheard():
    cue = Cue("cam", CueConfig(mode=ON_CONFIRM, start_wait=3.0, track_timeout=1.0))
    cue.set_mount((0.0, 0.0, 0.0))
    away = (math.radians(-20.0), -0.03)
    cue.offer(track(position=(10.0, 0.0, 0.0)), 0.0)
    assert cue.reference(0.0, PERIOD, away) is None and cue.pending is not None
    cue.offer(track(stamp=0.5, camera="other", position=(10.0, 0.0, 0.0)), 0.5)
    assert cue.pending is None and cue.reference(3.5, PERIOD, away) is None
    cue.offer(track(tid=2, position=(10.0, 0.0, 0.0)), 4.0)
    assert cue.reference(4.0, PERIOD, away) is None
    assert cue.reference(5.5, PERIOD, (0.0, 0.0)) is None and cue.pending is None  # unheard 1.5 s: not started
    assert cue.count == 0


def test_the_driver_starts_a_cue_when_its_sweep_pans_toward_the_drone():
    """Through the driver: the axis's map-frame rate handed to the cue has the sweep's sign (a clockwise camera's
    degrees run against the map's angle)."""
    frame = MountFrame(home_heading=math.pi, clockwise=True)
    schedule = PanSchedule(0.0, math.radians(60.0), PERIOD, 0.0)
    waited = {}
    for side in (-1.0, 1.0):
        axis = SimulatedAxis(start_deg=180.0)
        driver = PtzDriver(lambda axis=axis: axis, calibrated(), frame, lambda level, msg: None)
        driver.set_schedule(schedule)
        driver.cue = Cue("cam", CueConfig(mode=ON_CONFIRM, start_wait=2.0, start_within=3.0))
        driver.cue.set_mount((0.0, 0.0, 0.0))
        for k in range(int(12.0 * 20)):
            t = k / 20.0
            axis.advance(t)
            if t >= 6.0 and k % 2 == 0:  # the sweep at speed; the drone 20 deg beside psi(t) on one side
                sweep = float(schedule.angle(t))
                direction = math.copysign(1.0, float(schedule.rate(t)))
                b = sweep + side * direction * math.radians(20.0)
                driver.cue.offer(CueTrack(1, t, 10.0 * np.array([math.cos(b), math.sin(b), 0.0]), np.zeros(3), True,
                                          "cam"), t)
            driver.tick(t)
            if driver.cue.active is not None:
                waited[side] = round(driver.cue.started - driver.cue.pending_since, 2)
                break
    assert waited == {1.0: 0.0, -1.0: 2.0}
