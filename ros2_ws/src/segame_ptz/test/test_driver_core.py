"""The driver core without ROS or HTTP: frames, backoff, and closed-loop tracking of a simulated axis.

The axis below is written here from the camera's behaviour (constant speed per level, a command
latency, a coast after Stop, hard end stops), with numbers unlike the driver's nominal figures
except where the calibration given to the driver says so: the test reads where the axis really is.
"""

import functools
import math

import numpy as np
import pytest
from segame_common.pan_schedule import PanSchedule, wrap_angle
from segame_ptz.calibration import Calibration
from segame_ptz.camera import CameraError
from segame_ptz.driver import MountFrame, PtzDriver

COUNTS_PER_DEG = 13.0
SPEEDS = (1.2, 2.4, 4.1, 5.7, 7.3)  # [deg/s] at levels 1-5
LATENCY, COAST = 0.12, 0.8  # [s]
# [deg] true pan minus planned, and each turning point against the planned extreme (a field crew's floor)
RMS_BOUND, MAX_BOUND, EXTREME_BOUND = 1.0, 3.0, 1.0


class SimulatedAxis:
    """Pan axis in camera degrees (clockwise), advanced by the test's clock."""

    levels = (1, 2, 3, 4, 5)

    def __init__(self, start_deg: float = 180.0, reversal_coasts: bool = False) -> None:
        self.reversal_coasts = reversal_coasts  # a reversal while moving coasts like a Stop (else turns at once)
        self.t, self.pan, self.velocity = 0.0, start_deg, 0.0
        self.pending: list[tuple[float, float, bool]] = []  # (time, velocity, is_stop)
        self.coast_until = -1.0
        self.fail = False
        self.position_fails = False  # read-back lost while commands still reach the camera
        self.halts = 0

    def advance(self, t: float) -> None:
        for at, v, is_stop in sorted((p for p in self.pending if p[0] <= t), key=lambda p: p[0]):  # in order sent
            self._move_to(at)
            turning = self.reversal_coasts and v * self.velocity < 0.0
            if (is_stop or turning) and self.velocity != 0.0 and self.coast_until <= at:
                self.coast_until, self.after = at + COAST, v
            elif self.coast_until > at:
                self.after = v
            else:
                self.velocity = v
        self.pending = [p for p in self.pending if p[0] > t]
        self._move_to(t)

    def _move_to(self, t: float) -> None:
        if self.coast_until > self.t and self.coast_until <= t:
            self._travel(self.coast_until)
            self.velocity, self.coast_until = self.after, -1.0
        self._travel(t)

    def _travel(self, t: float) -> None:
        self.pan = min(max(self.pan + self.velocity * (t - self.t), 0.0), 355.0)
        if self.pan in (0.0, 355.0):  # an end stop halts the axis
            self.velocity = 0.0
        self.t = t

    def connect(self) -> None:
        if self.fail:
            raise CameraError("connection refused")

    def close(self) -> None:
        pass

    def move(self, direction: int, level: int) -> None:
        self.pending.append((self.t + LATENCY, direction * SPEEDS[self.levels.index(level)], False))

    def stop(self) -> None:
        self.pending.append((self.t + LATENCY, 0.0, True))

    def halt(self) -> None:
        self.halts += 1
        self.stop()

    def position(self) -> float:
        if self.fail or self.position_fails:
            raise CameraError("timeout")
        return self.pan * COUNTS_PER_DEG


def calibrated() -> Calibration:
    return Calibration("cam", COUNTS_PER_DEG, [1, 2, 3, 4, 5], list(SPEEDS), [COAST * v for v in SPEEDS], LATENCY)


def test_mount_frame_round_trip_and_direction():
    frame = MountFrame(home_heading=math.radians(270.0), clockwise=True)
    assert frame.to_map(90.0) == pytest.approx(math.radians(180.0) - 2 * math.pi)  # 90 deg right of -y is -x
    for deg in (10.0, 45.5, 180.0, 344.0):  # within 180 deg of the centre: one branch only
        assert float(frame.to_camera(frame.to_map(deg), 180.0)) == pytest.approx(deg)
    ccw = MountFrame(home_heading=0.0, clockwise=False)
    assert ccw.to_map(30.0) == pytest.approx(math.radians(30.0))


def run_driver(axis: SimulatedAxis, schedule: PanSchedule, frame: MountFrame, seconds: float, rate: float = 20.0):
    logs = []
    driver = PtzDriver(lambda: axis, calibrated(), frame, lambda level, msg: logs.append((level, msg)))
    driver.set_schedule(schedule)
    truth = []
    for k in range(int(seconds * rate)):
        t = k / rate
        axis.advance(t)
        driver.tick(t)
        truth.append((t, axis.pan))
    return driver, np.array(truth), logs


def turning_points(pan: np.ndarray) -> np.ndarray:
    """Where the axis changes direction [deg] (the extreme pan between two opposite moves)."""
    direction, turns, extreme = 0, [], None
    for before, after in zip(pan[:-1], pan[1:], strict=True):
        step = np.sign(after - before)
        if step != 0 and step != direction:
            if direction != 0:
                turns.append(extreme)
            direction = step
        extreme = after
    return np.array(turns)


@pytest.mark.parametrize("reversal_coasts", [False, True])
@pytest.mark.parametrize("speed", [3.0, 6.5])  # [deg/s] between two levels; near the fastest
def test_tracking_follows_the_whole_sweep_in_truth(reversal_coasts, speed):
    """On an axis with other numbers than the driver's defaults: RMS, max, and the sweep's extremes reached."""
    frame = MountFrame(home_heading=math.radians(270.0), clockwise=True)
    half, seconds, settle = 25.0, 50.0, 15.0  # [deg], [s]: both planned extremes fall after the settling time
    schedule = PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(half), period=4 * half / speed, epoch=0.0)
    driver, truth, _ = run_driver(SimulatedAxis(start_deg=180.0, reversal_coasts=reversal_coasts), schedule, frame,
                                  seconds=seconds)
    settled = truth[truth[:, 0] > settle]
    # the axis counts clockwise from home, home looks along map heading 270 deg: heading = 270 deg - pan
    error = np.degrees([wrap_angle(math.radians(270.0 - pan) - float(schedule.angle(t))) for t, pan in settled])
    rms = float(np.sqrt(np.mean(error ** 2)))
    turns = turning_points(settled[:, 1])
    extreme_error = np.min(np.abs(turns[:, None] - np.array([180.0 - half, 180.0 + half])[None, :]), axis=1)
    print(f"true RMS {rms:.3f} deg, max {np.max(np.abs(error)):.3f} deg, extremes within "
          f"{np.max(extreme_error):.3f} deg over {len(turns)} turns")
    assert rms < RMS_BOUND, f"true RMS {rms:.2f} deg"
    assert np.max(np.abs(error)) < MAX_BOUND
    assert len(turns) >= 2 * (seconds - settle) / schedule.period - 1 and len(turns) >= 2
    assert np.max(extreme_error) < EXTREME_BOUND, extreme_error
    assert driver.stall.resends == 0  # an axis that does what it is told is never sent a command twice


def test_lost_link_is_reported_and_retried_with_backoff():
    frame = MountFrame(home_heading=0.0, clockwise=True)
    axis = SimulatedAxis()
    axis.fail = True
    schedule = PanSchedule(psi0=math.radians(-180.0), half_sweep=0.3, period=20.0, epoch=0.0)
    driver, _, logs = run_driver(axis, schedule, frame, seconds=3.0)
    assert any(level == "warn" and "link down" in msg for level, msg in logs)
    retry_at = driver._retry_at
    first, later = driver.state(retry_at - 1.5), driver.state(retry_at - 0.5)
    assert not first.measured_valid
    assert "retrying in 1.5 s" in first.detail and "retrying in 0.5 s" in later.detail  # it counts down


def test_a_plan_faster_than_the_camera_is_flagged():
    logs = []
    driver = PtzDriver(lambda: SimulatedAxis(), calibrated(), MountFrame(0.0), lambda level, msg: logs.append(msg))
    fastest = math.radians(max(SPEEDS))
    driver.set_schedule(PanSchedule(psi0=-math.pi, half_sweep=0.5, period=4 * 0.5 / (0.9 * fastest), epoch=0.0))
    assert not driver.state().too_fast
    driver.set_schedule(PanSchedule(psi0=-math.pi, half_sweep=0.5, period=4 * 0.5 / (1.1 * fastest), epoch=0.0))
    assert driver.state().too_fast and any("faster than the camera's fastest" in m for m in logs)


def test_a_link_lost_while_panning_sends_stop_first():
    """Read-back fails mid-sweep: the driver stops the camera before backing off, so it cannot run on."""
    frame = MountFrame(home_heading=math.radians(270.0), clockwise=True)
    schedule = PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(30.0), period=30.0, epoch=0.0)
    axis = SimulatedAxis(start_deg=180.0)
    logs = []
    driver = PtzDriver(lambda: axis, calibrated(), frame, lambda level, msg: logs.append((level, msg)))
    driver.set_schedule(schedule)
    rate = 20.0
    for k in range(int(10 * rate)):
        t = k / rate
        if k == int(5 * rate):  # mid-sweep
            axis.position_fails = True
            moving_at_loss = axis.velocity != 0.0
        axis.advance(t)
        driver.tick(t)
    assert moving_at_loss and axis.halts >= 1 and axis.velocity == 0.0
    assert any("Stop sent" in msg for _, msg in logs)


@pytest.mark.parametrize("counts_per_degree,speeds,expected", [
    (COUNTS_PER_DEG, SPEEDS, "confirmed"),
    (20.0, SPEEDS, "mismatch"),  # the nominal RLC-823A counts on a 13 counts/deg camera: angles 35% short
    (COUNTS_PER_DEG, tuple(1.25 * v for v in SPEEDS), "mismatch"),  # a speed table 25% too fast
])
def test_calibration_check_tells_a_wrong_picture_within_ten_seconds(counts_per_degree, speeds, expected):
    cal = Calibration("cam", counts_per_degree, [1, 2, 3, 4, 5], list(speeds), [COAST * v for v in speeds], LATENCY)
    frame = MountFrame(home_heading=math.radians(270.0), clockwise=True)
    driver = PtzDriver(lambda: SimulatedAxis(start_deg=180.0), cal, frame, lambda level, msg: None)
    driver.set_schedule(PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(40.0), period=24.0, epoch=0.0))
    axis = driver._factory()
    driver._factory = lambda: axis
    seconds = 10.0 if expected == "mismatch" else 30.0  # a wrong picture shows within 10 s; a right one takes longer
    for k in range(int(seconds * 20)):
        axis.advance(k / 20.0)
        driver.tick(k / 20.0)
    assert driver.check.status == expected, (driver.check.speed_ratio, driver.check.evidence.ratios)
    if expected == "confirmed":
        assert driver.check.speed_ratio == pytest.approx(1.0, abs=0.05)
    # the pan's own uncertainty covers what it gets wrong: small on a true picture, large on a wrong one
    st = driver.state()
    true = frame.to_map(axis.pan)
    error = abs((st.measured - true + math.pi) % (2 * math.pi) - math.pi)
    assert error <= 3.0 * st.measured_sigma, (math.degrees(error), math.degrees(st.measured_sigma))
    if expected == "confirmed":
        assert math.degrees(st.measured_sigma) < 1.0


def test_nominal_figures_are_flagged_at_once():
    driver = PtzDriver(lambda: SimulatedAxis(), calibrated(), MountFrame(0.0), lambda level, msg: None,
                       nominal_calibration=True)
    assert driver.check.status == "nominal" and "ptz_calibrate" in driver.check.message()


class LinearAxis(SimulatedAxis):
    """64 speed levels at 1.3 deg/s per level (a unit whose table is not the RLC-823A's)."""

    levels = tuple(range(1, 65))

    def move(self, direction: int, level: int) -> None:
        self.pending.append((self.t + LATENCY, direction * 1.3 * level, False))


def test_calibration_measures_levels_until_the_plan_speed_is_covered():
    from segame_ptz.calibration import Pacing, calibrate

    axis = LinearAxis(start_deg=100.0)

    def sleep(dt: float) -> None:
        axis.advance(axis.t + dt)

    cal = calibrate(axis, "cam", [1, 2, 3], run_seconds=2.0, up_to_speed=9.0,
                    pacing=Pacing(sleep, lambda: axis.t), log=lambda _: None)
    assert cal.levels == [1, 2, 3, 4, 5, 6, 7]  # 7 x 1.3 = 9.1 deg/s is the first at or above 9
    assert cal.speeds == pytest.approx([1.3 * lv for lv in cal.levels], rel=0.02)
    assert cal.counts_per_degree == pytest.approx(COUNTS_PER_DEG, rel=1e-3)
    assert cal.coast_time(6) == pytest.approx(COAST, abs=0.1)


class BlockingAxis(SimulatedAxis):
    """An axis whose login hangs until the test lets it go, and which records every command in order."""

    def __init__(self) -> None:
        super().__init__(start_deg=180.0)
        import threading

        self.in_connect, self.release = threading.Event(), threading.Event()
        self.commands: list[str] = []

    def connect(self) -> None:
        self.in_connect.set()
        self.release.wait(5.0)

    def move(self, direction: int, level: int) -> None:
        self.commands.append("move")
        super().move(direction, level)

    def stop(self) -> None:
        self.commands.append("stop")
        super().stop()


def test_a_stop_during_a_connect_is_the_last_command():
    """close() called while a control tick is inside connect(): the tick's move must not follow the Stop."""
    import threading
    import time

    axis = BlockingAxis()
    driver = PtzDriver(lambda: axis, calibrated(), MountFrame(math.radians(270.0)), lambda level, msg: None)
    driver.set_schedule(PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(30.0), period=30.0, epoch=0.0))
    tick = threading.Thread(target=driver.tick, args=(7.0,))  # mid-sweep: the tracker would pan
    tick.start()
    assert axis.in_connect.wait(5.0)
    closing = threading.Thread(target=driver.close)
    closing.start()
    time.sleep(0.2)  # close() is waiting for the tick
    axis.release.set()
    tick.join(5.0)
    closing.join(5.0)
    driver.tick(7.05)  # a tick after close sends nothing
    assert axis.commands and axis.commands[-1] == "stop", axis.commands


class LossyStopAxis(SimulatedAxis):
    """An axis whose first `lost` Stops time out (the request dies on the way: the camera never gets it)."""

    def __init__(self, lost: int) -> None:
        super().__init__(start_deg=180.0)
        self.lost = lost

    def halt(self) -> None:
        if self.lost > 0:
            self.lost -= 1
            raise CameraError("PtzCtrl: no complete answer within 0.4 s")
        super().halt()


@pytest.mark.parametrize("lost", [1, 3])
def test_a_stop_that_times_out_at_close_is_sent_again(lost):
    """close() while the camera pans, its first Stops lost: the driver sends Stop again within its deadline, so
    the axis (read here, not through the driver) comes to rest; one missed Stop would leave it panning."""
    axis = LossyStopAxis(lost)
    driver = PtzDriver(lambda: axis, calibrated(), MountFrame(math.radians(270.0)), lambda level, msg: None,
                       stop_deadline=1.0)
    driver.set_schedule(PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(30.0), period=30.0, epoch=0.0))
    for k in range(60):  # 3 s into the sweep: panning
        axis.advance(k / 20.0)
        driver.tick(k / 20.0)
    assert axis.velocity != 0.0
    driver.close()
    axis.advance(10.0)  # long after any coast
    assert axis.halts == 1 and axis.velocity == 0.0


@pytest.mark.parametrize("lost", [1, 3])
def test_a_stop_lost_when_the_link_drops_is_sent_again(lost):
    """The position read-back fails mid-sweep (the link drops) and the first Stops time out too: the driver sends
    Stop again within its deadline before backing off, so the axis (read here) comes to rest; a single try
    would leave it panning into its end stop."""
    axis = LossyStopAxis(lost)
    logs = []
    driver = PtzDriver(lambda: axis, calibrated(), MountFrame(math.radians(270.0)),
                       lambda level, msg: logs.append(msg), stop_deadline=1.0)
    driver.set_schedule(PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(30.0), period=30.0, epoch=0.0))
    for k in range(60):  # 3 s into the sweep: panning
        axis.advance(k / 20.0)
        driver.tick(k / 20.0)
    assert axis.velocity != 0.0
    axis.position_fails = True
    driver.tick(3.0)
    axis.advance(10.0)  # long after any coast, before any retry of the link
    assert axis.halts == 1 and axis.velocity == 0.0, logs
    assert any(f"Stop sent on the current session at try {lost + 1}" in m for m in logs), logs


def test_close_gives_up_on_a_dead_camera_within_its_deadline():
    import time

    axis = LossyStopAxis(lost=10 ** 6)
    driver = PtzDriver(lambda: axis, calibrated(), MountFrame(math.radians(270.0)), lambda level, msg: None,
                       stop_deadline=0.3)
    driver.set_schedule(PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(30.0), period=30.0, epoch=0.0))
    driver.tick(0.0)
    t0 = time.monotonic()
    driver.close()
    # tried more than once, then gave up (a million tries 0.05 s apart would take 14 h)
    assert time.monotonic() - t0 < 3.0 and axis.lost < 10 ** 6 - 1


class DecayingCoastAxis(LinearAxis):
    """A unit whose coast slows linearly to rest over LONG_COAST (half the distance of running on at speed),
    integrated in 1 ms steps: 1.3 deg/s per level, 64 levels, a 230 ms latency."""

    LONG_COAST, LATENCY = 0.85, 0.23

    def move(self, direction: int, level: int) -> None:
        self.pending.append((self.t + self.LATENCY, direction * 1.3 * level, False))

    def stop(self) -> None:
        self.pending.append((self.t + self.LATENCY, 0.0, True))

    def advance(self, t: float) -> None:
        for at, v, is_stop in sorted((p for p in self.pending if p[0] <= t), key=lambda p: p[0]):
            self._move_to(at)
            turning = v * self.velocity < 0.0
            if (is_stop or turning) and self.velocity != 0.0 and self.coast_until <= at:
                self.coast_until, self.after, self.coast_from = at + self.LONG_COAST, v, self.velocity
            elif self.coast_until > at:
                self.after = v
            else:
                self.velocity = v
        self.pending = [p for p in self.pending if p[0] > t]
        self._move_to(t)

    def _move_to(self, t: float) -> None:
        while self.coast_until > self.t and self.t < t:
            step = min(0.001, t - self.t, self.coast_until - self.t)
            s = (self.t + 0.5 * step - (self.coast_until - self.LONG_COAST)) / self.LONG_COAST
            self.velocity = self.coast_from * (1.0 - s)
            self._travel(self.t + step)
            if self.t >= self.coast_until - 1e-12:
                self.velocity, self.coast_until = self.after, -1.0
        self._travel(t)


def measured(axis: SimulatedAxis, up_to_speed: float = 8.0, levels: tuple[int, ...] = (1, 2, 3)) -> Calibration:
    from segame_ptz.calibration import Pacing, calibrate

    def sleep(dt: float) -> None:
        axis.advance(axis.t + dt)

    return calibrate(axis, "cam", list(levels), run_seconds=2.0, up_to_speed=up_to_speed,
                     pacing=Pacing(sleep, lambda: axis.t), log=lambda _: None)


@functools.cache
def decaying_coast_calibration() -> Calibration:
    """What calibration measures on the decaying-coast unit (levels until 8 deg/s), once for the tests that use it."""
    return measured(DecayingCoastAxis(start_deg=100.0))


def sweep_on(axis: DecayingCoastAxis, cal: Calibration, schedule: PanSchedule, seconds: float):
    """The driver, calibrated with `cal`, on `axis` for `seconds` at 20 Hz: (driver, (t, true pan) rows, Stop times)."""
    frame = MountFrame(home_heading=math.radians(270.0), clockwise=True)
    driver = PtzDriver(lambda: axis, cal, frame, lambda level, msg: None)
    driver.set_schedule(schedule)
    stops = []
    original_stop = axis.stop
    axis.stop = lambda: (stops.append(axis.t), original_stop())
    truth = []
    for k in range(int(seconds * 20)):
        t = k / 20.0
        axis.advance(t)
        driver.tick(t)
        truth.append((t, axis.pan))
    return driver, np.array(truth), stops


def test_calibration_measures_the_coast_shape_and_duration():
    """A linear decay over 0.85 s: exponent 1 and 0.85 s measured, not just the distance; a unit that runs on at
    speed (the test's SimulatedAxis, 0.8 s): exponent 0."""
    cal = decaying_coast_calibration()
    assert cal.coast_exponent == pytest.approx(1.0, abs=0.3)
    assert np.median(cal.coast_duration) == pytest.approx(DecayingCoastAxis.LONG_COAST, abs=0.1)
    assert cal.latency == pytest.approx(DecayingCoastAxis.LATENCY, abs=0.02)
    hold = measured(LinearAxis(start_deg=100.0))
    assert hold.coast_exponent < 0.3 and np.median(hold.coast_duration) == pytest.approx(COAST, abs=0.1)


def test_the_tracker_predicts_the_measured_coast():
    """On the decaying-coast unit, calibrated: every sweep's extremes within 1 deg of the plan, max error 2 deg,
    and about one Stop per turn (no hunting). The axis starts where the sweep does, so both planned extremes
    (the turns at 5.8 and 17.5 s) are judged from 3 s on."""
    schedule = PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(35.0), period=4 * 35.0 / 6.0, epoch=0.0)
    driver, truth, stops = sweep_on(DecayingCoastAxis(start_deg=180.0), decaying_coast_calibration(), schedule, 20.0)
    settled = truth[truth[:, 0] >= 3.0]
    error = np.degrees([wrap_angle(math.radians(270.0 - pan) - float(schedule.angle(t))) for t, pan in settled])
    turns = turning_points(settled[:, 1])
    extreme_error = np.min(np.abs(turns[:, None] - np.array([145.0, 215.0])[None, :]), axis=1)
    late_stops = [t for t in stops if t >= 3.0]
    print(f"max {np.max(np.abs(error)):.2f} deg, extremes {extreme_error} deg, {len(late_stops)} Stops "
          f"over {len(turns)} turns, check {driver.check.status} {driver.check.speed_ratio:.3f}")
    assert len(turns) == 2 and np.min(turns) < 180.0 < np.max(turns)  # both ends
    assert np.max(np.abs(error)) <= 2.0 and np.max(extreme_error) <= 1.0, (np.max(np.abs(error)), extreme_error)
    assert len(late_stops) <= 2 * len(turns) + 1
    assert driver.check.status == "confirmed"


def test_a_sweep_between_two_levels_is_held_without_stops():
    """A 2 deg/s sweep on the decaying-coast unit lies between its levels 1 and 2 (1.3, 2.6 deg/s): the speed is
    held by changing level. A Stop there, or a reversal taken back during its coast (sent as a Stop too), slows
    the axis as well and scores alike, but each is a coast the camera may not repeat: none mid-sweep."""
    schedule = PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(35.0), period=4 * 35.0 / 2.0, epoch=0.0)
    driver, truth, stops = sweep_on(DecayingCoastAxis(start_deg=180.0), decaying_coast_calibration(), schedule, 14.0)
    error = np.degrees([wrap_angle(math.radians(270.0 - pan) - float(schedule.angle(t))) for t, pan in truth[40:]])
    print(f"{len(stops)} Stops in 14 s mid-sweep; RMS {np.sqrt(np.mean(error ** 2)):.2f} deg")
    assert np.sqrt(np.mean(error ** 2)) < 0.5
    assert not stops, f"Stops at {np.round(stops, 2)} s, mid-sweep (the first turn is at 17.5 s)"


class OnvifLikeAxis(DecayingCoastAxis):
    """ONVIF on a Reolink: one speed (5.9 deg/s whatever is asked), the position in the generic space
    x = 2 pan / 355 - 1, given to six decimals."""

    levels = (1,)

    def move(self, direction: int, level: int) -> None:
        self.pending.append((self.t + self.LATENCY, direction * 5.9, False))

    def position(self) -> float:
        if self.fail or self.position_fails:
            raise CameraError("timeout")
        return round(2.0 * self.pan / 355.0 - 1.0, 6)


def test_onvif_pan_sigma_is_the_reading_step_and_the_check_gives_a_verdict():
    """One speed: the tracker pans and stops in turn, and the check still gets windows (it stayed UNCHECKED);
    the pan's sigma is a fraction of a degree (it took one generic-space unit, 178 deg, as the reading step)."""
    cal = measured(OnvifLikeAxis(start_deg=100.0), levels=(1,))
    assert cal.levels == [1] and cal.counts_per_degree == pytest.approx(2.0 / 355.0, rel=1e-3)
    axis = OnvifLikeAxis(start_deg=180.0)
    frame = MountFrame(home_heading=math.radians(270.0), clockwise=True)
    driver = PtzDriver(lambda: axis, cal, frame, lambda level, msg: None)
    driver.set_schedule(PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(40.0), period=32.0, epoch=0.0))
    statuses = []
    for k in range(int(60 * 20)):
        axis.advance(k / 20.0)
        driver.tick(k / 20.0)
        if k >= 30 * 20:
            statuses.append(driver.check.status)
    st = driver.state()
    error = abs(wrap_angle(st.measured - frame.to_map(axis.pan)))
    windows = len(driver.check.evidence.ratios)
    print(f"check {driver.check.status} {driver.check.speed_ratio:.3f} over {windows} windows,"
          f" sigma {math.degrees(st.measured_sigma):.3f} deg, error {math.degrees(error):.3f} deg")
    assert set(statuses) == {"confirmed"}, sorted(set(statuses))
    assert math.degrees(st.measured_sigma) < 1.0 and error <= 3.0 * st.measured_sigma


def test_an_uncalibrated_onvif_pan_sigma_is_the_generic_spaces_not_a_guessed_scale():
    """No calibration file on ONVIF: the generic space [-1, 1] spans the pan range by definition, so 205 deg from
    the zero the 1-sigma is a fraction of a degree (a guessed 25 % scale error gave 51 deg); a Reolink on its
    nominal 20 counts/deg keeps the wide sigma its guessed scale deserves."""
    from segame_ptz.calibration import onvif_default, reolink_default
    from segame_ptz.calibration_check import NOMINAL, CalibrationCheck

    onvif, reolink = CalibrationCheck(onvif_default("cam"), nominal=True), CalibrationCheck(
        reolink_default("cam"), nominal=True)
    assert onvif.status == NOMINAL == reolink.status
    # the pan read back 205 deg from the zero while still: how far off can a spec-scaled generic space be?
    off = 205.0 * abs(355.0 / 354.0 - 1.0)  # the range a degree off the spec's 355 deg
    assert off <= 3.0 * onvif.pan_sigma(205.0, 0.0, 0.0) < 2.0
    assert reolink.pan_sigma(205.0, 0.0, 0.0) > 0.2 * 205.0 / 3.0  # 16 against 20 counts/deg is 20 % off


class SlowReadAxis(SimulatedAxis):
    """An axis whose position read takes `exchange` [s] of the test's clock, the camera reading itself at the
    exchange's middle (a loaded link): the reading is the pan of that instant, not of when it is published."""

    def __init__(self, clock: list[float], exchange: float) -> None:
        super().__init__(start_deg=180.0)
        self.clock, self.exchange = clock, exchange
        self.read_at: list[float] = []
        self.read_pan: list[float] = []

    def position(self) -> float:
        self.clock[0] += 0.5 * self.exchange
        self.advance(self.clock[0])
        self.read_at.append(self.clock[0])
        self.read_pan.append(self.pan)
        counts = super().position()
        self.clock[0] += 0.5 * self.exchange
        self.advance(self.clock[0])
        return counts


def test_the_state_is_given_at_the_instant_its_pan_was_read():
    """PtzState's stamp is the reading's instant: the state at the reading holds the pan the axis had then and the
    schedule's angle then, whenever it is asked for afterwards (the detector places frames by that stamp)."""
    clock = [0.0]
    axis = SlowReadAxis(clock, exchange=0.08)
    frame = MountFrame(home_heading=math.radians(270.0), clockwise=True)
    driver = PtzDriver(lambda: axis, calibrated(), frame, lambda level, msg: None, clock=lambda: clock[0])
    schedule = PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(30.0), period=20.0, epoch=0.0)
    driver.set_schedule(schedule)
    for k in range(200):
        clock[0] = max(clock[0], k / 20.0)
        driver.tick(clock[0])
    clock[0] += 0.17  # published later: the axis moves on meanwhile
    axis.advance(clock[0])
    st = driver.state(clock[0], at_reading=True)
    read = axis.read_at[-1]
    assert st.measured_at == pytest.approx(read, abs=1e-12)
    assert abs(math.degrees(wrap_angle(st.measured - frame.to_map(axis.read_pan[-1])))) < 1e-9
    assert abs(axis.pan - axis.read_pan[-1]) > 0.1  # the axis moved on between the reading and the publication
    assert abs(math.degrees(wrap_angle(st.commanded - schedule.angle(read)))) < 1e-9
    assert abs(math.degrees(wrap_angle(driver.state(clock[0]).commanded - schedule.angle(clock[0])))) < 1e-9


class LateStopAxis(SimulatedAxis):
    """An axis whose first Stop sent after `late_from` [s] is executed `delay` [s] late (a slow link that answers
    out of order): it lands after the move sent next and leaves the axis stopped."""

    def __init__(self, late_from: float, delay: float) -> None:
        super().__init__(start_deg=180.0)
        self.late_from, self.delay = late_from, delay
        self.late_stop_at: float | None = None  # [s] when that Stop acts

    def stop(self) -> None:
        if self.late_stop_at is None and self.t >= self.late_from:
            self.late_stop_at = self.t + LATENCY + self.delay
            self.pending.append((self.late_stop_at, 0.0, True))
            return
        super().stop()


def longest_still(truth: np.ndarray) -> float:
    """The longest time [s] the axis' pan did not change between two samples."""
    longest = run = 0.0
    for (t0, p0), (t1, p1) in zip(truth[:-1], truth[1:], strict=True):
        run = run + (t1 - t0) if p1 == p0 else 0.0
        longest = max(longest, run)
    return longest


def test_a_move_overtaken_by_a_late_stop_is_sent_again():
    """A Stop executed after the move that followed it stops the axis while the driver believes the move is in
    force. At the sweep's speed the tracker holds its fastest level, so its choice does not change and nothing
    would be sent again: the still readings make it send the move again, once, and count it."""
    frame = MountFrame(home_heading=math.radians(270.0), clockwise=True)
    half = 40.0  # [deg]: a leg of 11 s at the fastest level
    schedule = PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(half), period=4 * half / SPEEDS[-1],
                           epoch=0.0)
    axis = LateStopAxis(late_from=12.0, delay=1.5)  # the Stop at the turn at 15.5 s lands after the reversal
    driver, truth, logs = run_driver(axis, schedule, frame, seconds=24.0)
    assert axis.late_stop_at is not None
    after = truth[truth[:, 0] >= axis.late_stop_at]
    before = truth[(truth[:, 0] > 5.0) & (truth[:, 0] < axis.late_stop_at)]
    assert longest_still(before) < 1.0  # the sweep's own turns: a Stop's coast, then the other way
    assert longest_still(after) < 2.0, f"the axis sat still {longest_still(after):.1f} s after the late Stop"
    assert driver.stall.resends == 1
    assert any("sending the command again" in msg for _, msg in logs)
