"""The sweep's turning points on cameras whose coast after a Stop is long and stops quickly (issue 34's 9 and 25
counts/deg rows): each camera calibrated first, then driven, all on a simulated clock against the fake cameras'
own kinematics (segame_sim.fakes.pan_model), so no verdict depends on the host's load. The true pan is the
model's, never what the driver reads."""

import math

import numpy as np
import pytest
from segame_common.pan_schedule import PanSchedule
from segame_ptz.calibration import DEFAULT_UP_TO_SPEED, Pacing, calibrate
from segame_ptz.driver import MountFrame, PtzDriver
from segame_sim.fakes.pan_model import PanModel, PanModelConfig

EPOCH = 1_000.0  # [s] the simulated clock's schedule epoch
SPEED, HALF_SWEEP = 8.0, 50.0  # [deg/s], [deg]: the fastest sweep of the floors
RATE = 20.0  # [Hz] the driver's control rate
SUBSTEPS = 10  # true pan samples per tick
EXTREME_FLOOR = 1.0  # [deg] every turning point this near the planned extreme
RMS_FLOOR, MAX_FLOOR = 0.5, 2.0  # [deg] the true pan against the plan after the first 10 s


class Clock:
    def __init__(self, t: float) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        self.t += dt


class ModelCamera:
    """The PanCamera interface over the fake's pan model, in process; counts every Stop with its time."""

    levels = tuple(range(1, 65))

    def __init__(self, model: PanModel) -> None:
        self.model, self.stops = model, []

    def connect(self) -> None: ...

    def close(self) -> None: ...

    def move(self, direction: int, level: int) -> None:
        self.model.command(direction, level)

    def stop(self) -> None:
        self.stops.append(self.model.clock())
        self.model.command(0, 1)

    halt = stop

    def position(self) -> float:
        return float(self.model.counts())


CAMERAS = {  # counts/deg, deg/s per level, latency [s], coast [s]: both coasts exp(-4 s), halting at their end
    "9 c/deg, 200 ms, 0.9 s": (9.0, 1.3, 0.2, 0.9),
    "25 c/deg, 40 ms, 1.0 s": (25.0, 1.2, 0.04, 1.0),
}


def axis(name: str, clock: Clock, start: float) -> PanModel:
    counts, per_level, latency, coast = CAMERAS[name]
    return PanModel(PanModelConfig(counts_per_degree=counts, speed_per_level=per_level, latency=latency,
                                   coast_time=coast, coast_shape="fast", start_pan=start), clock=clock)


def calibrated(name: str):
    clock = Clock(0.0)
    return calibrate(ModelCamera(axis(name, clock, 177.5)), "cam", [1, 2, 3, 4, 5], up_to_speed=DEFAULT_UP_TO_SPEED,
                     pacing=Pacing(clock.sleep, clock), log=lambda _: None)


def sweep(name: str, seconds: float, timed_stops: bool = False, period: float = 4 * HALF_SWEEP / SPEED):
    """(turning points of the true pan [deg], planned extremes [deg], Stops after the first 10 s, calibration, the
    true pan minus the plan [deg] after the first 10 s);
    with `timed_stops` the driver's Stop timed between two ticks is sent at its instant, as the node's one-shot
    timer sends it. The true pan is sampled at ten times the tick rate, so a turn between two ticks is seen."""
    cal = calibrated(name)
    frame = MountFrame(home_heading=math.radians(270.0), clockwise=True)
    schedule = PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(HALF_SWEEP), period=period, epoch=EPOCH)
    centre = float(frame.to_camera(schedule.psi0, cal.pan_range / 2))
    clock = Clock(EPOCH)
    camera = ModelCamera(axis(name, clock, centre))
    driver = PtzDriver(lambda: camera, cal, frame, log=lambda level, msg: None)
    driver.control_period = 1.0 / RATE if timed_stops else None
    driver.set_schedule(schedule)
    pans, errors = [], []
    for k in range(int(seconds * RATE)):
        tick = EPOCH + k / RATE
        clock.t = tick
        driver.tick(tick)
        stop_at = driver.stop_at
        for step in range(SUBSTEPS):
            clock.t = tick + step / (RATE * SUBSTEPS)
            if stop_at is not None and clock.t >= stop_at:
                clock.t, stop_at = stop_at, None
                driver.timed_stop(clock.t)
            pans.append(camera.model.state()[0])
            if clock.t >= EPOCH + 10.0:
                wrapped = frame.to_map(pans[-1]) - schedule.angle(clock.t) + math.pi
                errors.append(math.degrees(wrapped % (2 * math.pi) - math.pi))
    clock.t = EPOCH + int(seconds * RATE) / RATE
    pan = np.array(pans[int(10 * RATE * SUBSTEPS):])  # after the slew onto the sweep
    moving = np.sign(np.diff(pan))
    moving = moving[moving != 0]
    flips = np.flatnonzero(np.diff(moving) != 0)
    kept = pan[np.concatenate(([0], np.flatnonzero(np.diff(pan) != 0) + 1))]  # the pan at each change
    turns = kept[flips + 1]
    stops = [t for t in camera.stops if t >= EPOCH + 10.0]
    return turns, np.array([centre - HALF_SWEEP, centre + HALF_SWEEP]), stops, cal, np.array(errors)


@pytest.mark.parametrize("timed", [True, False], ids=["timed", "at_ticks"])
@pytest.mark.parametrize("name", list(CAMERAS))
def test_every_turn_reaches_its_planned_extreme_without_hunting(name, timed):
    """62 simulated seconds at 8 deg/s (4 turns after the first 10 s): every turning point of the true pan within
    1 deg of the planned extreme with the turn's Stop timed between ticks (as the node sends it), within 1 deg and
    one tick's travel more with Stops at ticks only (a node whose timer comes late sends it at the next tick), and
    one Stop per turn (a turn needs one; a tracker that hunts sends several). With the timed Stop, the issue's
    floors on the whole sweep: true RMS <= 0.5 deg, max <= 2 deg (on levels calibrated to ptz_calibrate's default;
    without the tracker's error cap the 25 c/deg camera's max is 2.24 deg)."""
    turns, extremes, stops, _, errors = sweep(name, 62.0, timed_stops=timed)
    missed = np.min(np.abs(turns[:, None] - extremes[None, :]), axis=1)
    rms, worst = float(np.sqrt(np.mean(errors ** 2))), float(np.max(np.abs(errors)))
    print(f"{name}: extremes missed by {np.round(missed, 2)} deg, {len(stops)} Stops over {len(turns)} turns, "
          f"RMS {rms:.2f} max {worst:.2f} deg")
    assert len(turns) >= 4
    if timed:
        assert rms <= RMS_FLOOR and worst <= MAX_FLOOR, (round(rms, 3), round(worst, 3))
    assert np.max(missed) <= EXTREME_FLOOR + (0.0 if timed else SPEED / RATE), np.round(missed, 2)
    assert len(stops) <= len(turns) + 1, (len(stops), len(turns))


@pytest.mark.parametrize("name", list(CAMERAS))
def test_calibration_times_the_coast_to_its_end(name):
    """The coast creeps its last few percent below one count; its end, where the axis takes the next command, is
    still measured within 5 % (on the 9 c/deg camera, 0.54-0.74 s against 0.9 s when the creep hid it)."""
    coast = CAMERAS[name][3]
    cal = calibrated(name)
    assert cal.coast_decay > 0.0  # the shape: a brake that creeps, not a (1 - s)^k decay
    np.testing.assert_allclose(cal.coast_duration, coast, rtol=0.05)


def test_the_turns_stop_is_sent_between_ticks_at_its_planned_instant():
    """On the 25 c/deg camera (its 1.0 s coast stops quickly: the tracker aims each extreme near one place, the
    edge of its tolerance beyond the planned one) a Stop sent only at a tick places the extremes as the turns fall in
    the tick, over most of one tick's travel (8 deg/s / 20 Hz = 0.4 deg; 0.64 deg here); the Stop timed between two
    ticks lands every extreme within a third of it of every other (0.11 deg here: the turn plans, started from the
    levels beside the sweep's speed, aim the turns up to 0.1 deg apart themselves). (On the 9 c/deg camera the
    tracker aims some turns 0.18 deg further, so its extremes are no test of the timing.)"""
    name, third_tick = "25 c/deg, 40 ms, 1.0 s", SPEED / RATE / 3.0
    for timed, within in ((True, True), (False, False)):
        # each turn 0.7 tick later in the tick than the one before (so every phase is met): 0.035 s a half period
        turns, extremes, stops, _, _ = sweep(name, 62.0, timed_stops=timed, period=4 * HALF_SWEEP / SPEED + 0.07)
        missed = np.min(np.abs(turns[:, None] - extremes[None, :]), axis=1)
        print(f"timed Stops {timed}: extremes missed by {np.round(missed, 3)} deg, {len(stops)} Stops")
        assert len(turns) >= 4 and len(stops) <= len(turns) + 1
        assert (np.ptp(missed) < third_tick) == within, (timed, np.round(missed, 3))


def driver_with_a_timed_stop():
    """(driver, commands sent, clock) on the 25 c/deg camera, ticked at 20 Hz until a tick has timed a Stop."""
    name = "25 c/deg, 40 ms, 1.0 s"
    cal = calibrated(name)
    frame = MountFrame(home_heading=math.radians(270.0), clockwise=True)
    schedule = PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(HALF_SWEEP),
                           period=4 * HALF_SWEEP / SPEED, epoch=EPOCH)
    clock = Clock(EPOCH)
    camera = ModelCamera(axis(name, clock, float(frame.to_camera(schedule.psi0, cal.pan_range / 2))))
    sent, move, stop = [], camera.move, camera.stop
    camera.move = lambda direction, level: (sent.append((direction, level)), move(direction, level))
    camera.stop = camera.halt = lambda: (sent.append((0, 0)), stop())
    driver = PtzDriver(lambda: camera, cal, frame, log=lambda level, msg: None)
    driver.control_period = 1.0 / RATE
    driver.set_schedule(schedule)
    while driver.stop_at is None and clock.t < EPOCH + 30.0:
        clock.t += 1.0 / RATE
        driver.tick(clock.t)
    assert driver.stop_at is not None  # a turn's Stop was timed between two ticks
    return driver, sent, clock


def test_a_stop_pending_at_close_is_never_sent_after_closes_stop():
    """close() while a Stop is timed between two ticks: close's Stop is the last command, the pending one is
    dropped (the node's one-shot timer may still fire after close)."""
    driver, sent, _ = driver_with_a_timed_stop()
    driver.close()
    count = len(sent)
    driver.timed_stop(driver.stop_at)
    assert sent[-1] == (0, 0) and len(sent) == count


def test_a_timed_stop_goes_before_the_next_decision_whenever_the_tick_comes():
    """A control loop that runs late has its next tick ready before the Stop's timer fires: that tick must not take
    the Stop back. A tick before the Stop's instant sends nothing and leaves it pending; one after it sends the Stop
    first (counted late), then decides."""
    driver, sent, clock = driver_with_a_timed_stop()
    count, at = len(sent), driver.stop_at
    driver.tick(at - 1e-3)
    assert len(sent) == count and driver.stop_at == at and driver.timed_stops == 0
    clock.t = at + 0.02
    driver.tick(clock.t)
    assert sent[count] == (0, 0) and driver.late_timed_stops == 1 and driver.timed_stops == 0
