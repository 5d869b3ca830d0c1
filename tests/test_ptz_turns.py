"""The sweep's turning points on cameras whose coast after a Stop is long and stops quickly (issue 34's 9 and 25
counts/deg rows): each camera calibrated first, then driven, all on a simulated clock against the fake cameras'
own kinematics (segame_sim.fakes.pan_model), so no verdict depends on the host's load. The true pan is the
model's, never what the driver reads."""

import math

import numpy as np
import pytest
from segame_common.pan_schedule import PanSchedule
from segame_ptz.calibration import Pacing, calibrate
from segame_ptz.driver import MountFrame, PtzDriver
from segame_sim.fakes.pan_model import PanModel, PanModelConfig

EPOCH = 1_000.0  # [s] the simulated clock's schedule epoch
SPEED, HALF_SWEEP = 8.0, 50.0  # [deg/s], [deg]: the fastest sweep of the floors
RATE = 20.0  # [Hz] the driver's control rate
EXTREME_FLOOR = 1.0  # [deg] every turning point this near the planned extreme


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
    return calibrate(ModelCamera(axis(name, clock, 177.5)), "cam", [1, 2, 3, 4, 5], up_to_speed=1.25 * SPEED,
                     pacing=Pacing(clock.sleep, clock), log=lambda _: None)


def sweep(name: str, seconds: float):
    """(turning points of the true pan [deg], planned extremes [deg], Stops after the first 10 s, turns)."""
    cal = calibrated(name)
    frame = MountFrame(home_heading=math.radians(270.0), clockwise=True)
    schedule = PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(HALF_SWEEP),
                           period=4 * HALF_SWEEP / SPEED, epoch=EPOCH)
    centre = float(frame.to_camera(schedule.psi0, cal.pan_range / 2))
    clock = Clock(EPOCH)
    camera = ModelCamera(axis(name, clock, centre))
    driver = PtzDriver(lambda: camera, cal, frame, log=lambda level, msg: None)
    driver.set_schedule(schedule)
    pans = []
    for _ in range(int(seconds * RATE)):
        driver.tick(clock.t)
        pans.append(camera.model.state()[0])
        clock.t += 1.0 / RATE
    pan = np.array(pans[int(10 * RATE):])  # after the slew onto the sweep
    moving = np.sign(np.diff(pan))
    moving = moving[moving != 0]
    flips = np.flatnonzero(np.diff(moving) != 0)
    kept = pan[np.concatenate(([0], np.flatnonzero(np.diff(pan) != 0) + 1))]  # the pan at each change
    turns = kept[flips + 1]
    stops = [t for t in camera.stops if t >= EPOCH + 10.0]
    return turns, np.array([centre - HALF_SWEEP, centre + HALF_SWEEP]), stops, cal


@pytest.mark.parametrize("name", list(CAMERAS))
def test_every_turn_reaches_its_planned_extreme_without_hunting(name):
    """62 simulated seconds at 8 deg/s (4 turns after the first 10 s): every turning point of the true pan within
    1 deg of the planned extreme, and one Stop per turn (a turn needs one; a tracker that hunts sends several)."""
    turns, extremes, stops, _ = sweep(name, 62.0)
    missed = np.min(np.abs(turns[:, None] - extremes[None, :]), axis=1)
    print(f"{name}: extremes missed by {np.round(missed, 2)} deg, {len(stops)} Stops over {len(turns)} turns")
    assert len(turns) >= 4
    assert np.max(missed) <= EXTREME_FLOOR, np.round(missed, 2)
    assert len(stops) <= len(turns) + 1, (len(stops), len(turns))


@pytest.mark.parametrize("name", list(CAMERAS))
def test_calibration_times_the_coast_to_its_end(name):
    """The coast creeps its last few percent below one count; its end, where the axis takes the next command, is
    still measured within 5 % (on the 9 c/deg camera, 0.54-0.74 s against 0.9 s when the creep hid it)."""
    coast = CAMERAS[name][3]
    cal = calibrated(name)
    assert cal.coast_decay > 0.0  # the shape: a brake that creeps, not a (1 - s)^k decay
    np.testing.assert_allclose(cal.coast_duration, coast, rtol=0.05)
