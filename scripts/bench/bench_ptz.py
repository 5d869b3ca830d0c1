#!/usr/bin/env python3
"""PTZ tracking benchmark: true pan against the plan on cameras whose numbers are not the driver's.

  scripts/bench/bench_ptz.py [--minutes 5] [--rate 20] [--quick]

The driver's real logic (segame_ptz.driver.PtzDriver with its tracker) runs against the fake
camera's kinematic pan model (segame_sim.fakes.pan_model) on a simulated clock, so 5 minutes take
seconds. Each camera is first calibrated by `segame_ptz.calibration.calibrate` (what
`ptz_calibrate` runs) against the same axis, so the driver only knows what calibration measured.
The cameras differ from the driver's nominal RLC-823A figures (20 counts/deg, 1.5-7.8 deg/s on
levels 1-5, 50 ms latency, 1.09 s coast) in counts per degree, speed per level, latency and coast.
Error is the axis' true pan (read from the model, not through the driver, five times a control tick)
minus the plan, both in the map frame; "extremes" is how far each turning point of the axis lies from
the planned extreme.
The last rows are two cameras on one epoch (phase error between them) and a camera driven on the
nominal figures without calibration (what the driver believes against the truth, and its verdict).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np
from segame_common.pan_schedule import PanSchedule
from segame_ptz.calibration import DEFAULT_UP_TO_SPEED, Pacing, calibrate, reolink_default
from segame_ptz.driver import MountFrame, PtzDriver
from segame_ptz.tracking import PanTracker
from segame_sim.fakes.pan_model import PanModel, PanModelConfig

EPOCH = 1_800_000_000.0
SAMPLES_PER_TICK = 5  # the true pan is scored this many times a control tick: an error peak between ticks counts
# outside --matrix: calibrated up to this many times the sweep's speed (a level above the sweep's)
RETURN_SPEED = 1.25


class SimClock:
    def __init__(self, t0: float) -> None:
        self.t = t0

    def __call__(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        self.t += dt


class ModelCamera:
    """PanCamera over a PanModel in-process: the kinematics the fake cameras serve over HTTP."""

    def __init__(self, model: PanModel, levels: tuple[int, ...], moves_at: int | None = None) -> None:
        self.model, self.levels = model, levels
        self.moves_at = moves_at  # ONVIF on Reolink: every move at this HTTP level, whatever was asked
        self.commands = 0  # moves and stops sent (each is one HTTP request to a real camera)
        self.stops = 0
        self.stop_times: list[float] = []  # [s] when each Stop was sent

    def connect(self) -> None: ...

    def close(self) -> None: ...

    def move(self, direction: int, level: int) -> None:
        self.commands += 1
        self.model.command(direction, self.moves_at or level)

    def stop(self) -> None:
        self.commands += 1
        self.stops += 1
        self.stop_times.append(self.model.clock())
        self.model.command(0, 1)

    halt = stop

    def position(self) -> float:
        return float(self.model.counts())


@dataclass(frozen=True)
class Quirks:
    name: str
    counts_per_degree: float  # [counts/deg]
    speed_per_level: float | None  # [deg/s per level]; None = the RLC-823A table
    latency: float  # [s]
    coast_time: float  # [s]
    onvif: bool = False  # one speed (ONVIF on Reolink ignores the velocity): HTTP level 4
    coast_on_reversal: bool = True  # False: only a Stop coasts, a reversal turns at once
    coast_shape: str = "hold"  # hold | linear | fast (segame_sim.fakes.pan_model)

    def axis(self, clock: SimClock, start_pan: float, speed_factor: float = 1.0) -> PanModel:
        return PanModel(PanModelConfig(counts_per_degree=self.counts_per_degree, latency=self.latency,
                                       coast_time=self.coast_time, start_pan=start_pan,
                                       speed_per_level=self.speed_per_level, speed_factor=speed_factor,
                                       coast_on_reversal=self.coast_on_reversal, coast_shape=self.coast_shape),
                        clock=clock)

    @property
    def levels(self) -> tuple[int, ...]:
        return (1,) if self.onvif else tuple(range(1, 65))

    def camera(self, model: PanModel) -> ModelCamera:
        return ModelCamera(model, self.levels, 4 if self.onvif else None)


CAMERAS = (
    Quirks("project fake (driver's nominal figures)", 20.0, None, 0.05, 1.09),
    Quirks("16 counts/deg, 1.55 deg/s per level, 80 ms, 0.3 s coast", 16.0, 1.55, 0.08, 0.3),
    Quirks("13 counts/deg, 1.2 deg/s per level, 120 ms, 0.7 s coast", 13.0, 1.2, 0.12, 0.7),
    Quirks("13 counts/deg, 1.2 deg/s per level, 120 ms, 0.7 s coast after a Stop only", 13.0, 1.2, 0.12, 0.7,
           coast_on_reversal=False),
    Quirks("ONVIF, 16 counts/deg, 1.55 deg/s per level, 80 ms, 0.3 s coast", 16.0, 1.55, 0.08, 0.3, onvif=True),
    Quirks("ONVIF, project fake", 20.0, None, 0.05, 1.09, onvif=True),
)


# issue 34's range: 8-25 counts/deg, 40-250 ms, 0.1-1.0 s coasts of either shape (corners and between), numbers
# the driver's defaults do not share
MATRIX = (
    Quirks("8 c/deg, 1.1 deg/s/level, 250 ms, 1.0 s linear", 8.0, 1.1, 0.25, 1.0, coast_shape="linear"),
    Quirks("8 c/deg, 1.4 deg/s/level, 40 ms, 0.1 s fast", 8.0, 1.4, 0.04, 0.1, coast_shape="fast"),
    Quirks("25 c/deg, 1.6 deg/s/level, 250 ms, 0.1 s linear", 25.0, 1.6, 0.25, 0.1, coast_shape="linear"),
    Quirks("25 c/deg, 1.2 deg/s/level, 40 ms, 1.0 s fast", 25.0, 1.2, 0.04, 1.0, coast_shape="fast"),
    Quirks("12.5 c/deg, 1.3 deg/s/level, 120 ms, 0.45 s fast", 12.5, 1.3, 0.12, 0.45, coast_shape="fast"),
    Quirks("9 c/deg, 1.3 deg/s/level, 200 ms, 0.9 s fast", 9.0, 1.3, 0.2, 0.9, coast_shape="fast"),
    Quirks("9 c/deg, 1.3 deg/s/level, 200 ms, 0.9 s linear", 9.0, 1.3, 0.2, 0.9, coast_shape="linear"),
    Quirks("22 c/deg, 1.5 deg/s/level, 50 ms, 0.15 s linear", 22.0, 1.5, 0.05, 0.15, coast_shape="linear"),
    Quirks("10 c/deg, 1.25 deg/s/level, 150 ms, 0.7 s at speed then halt", 10.0, 1.25, 0.15, 0.7),
)
ONVIF_MATRIX = (
    Quirks("ONVIF, one speed 6.2 deg/s, 100 ms, 0.5 s linear", 14.0, 1.55, 0.1, 0.5, onvif=True,
           coast_shape="linear"),
    Quirks("ONVIF, one speed 5.2 deg/s, 200 ms, 0.8 s fast", 11.0, 1.3, 0.2, 0.8, onvif=True, coast_shape="fast"),
)


def matrix(frame: MountFrame, minutes: float, rate: float, rows: str = "", speeds: tuple[float, ...] = (),
           tracker: dict | None = None, timed_stops: bool = True, calibrate_to: float = 0.0,
           up_to_speed: float = DEFAULT_UP_TO_SPEED) -> None:
    """Issue 34's cameras: each calibrated first (levels up to `up_to_speed` [deg/s], ptz_calibrate's default, or
    to `calibrate_to` times the sweep's speed), then swept at 2, 5 and 8 deg/s (ONVIF at 5); `rows` (camera
    numbers, counted from 0 in MATRIX then ONVIF_MATRIX, "0,5") and `speeds` narrow it."""
    cameras = MATRIX + ONVIF_MATRIX
    chosen = [cameras[int(k)] for k in rows.split(",")] if rows else cameras
    print("| camera | sweep | RMS | max | extremes: worst | Stops / turns | most Stops at one turn | calibration check "
          "| coast fitted | floors |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for quirks in chosen:
        for speed in [v for v in ((5.0,) if quirks.onvif else (2.0, 5.0, 8.0)) if not speeds or v in speeds]:
            cal = calibrated(quirks, speed * calibrate_to if calibrate_to else up_to_speed)
            trace, driver = follow(quirks, schedule_at(speed), frame, minutes, rate, cal, tracker=tracker,
                                   timed_stops=timed_stops)
            cal = driver.cal
            worst = np.max(np.abs(trace.errors))
            shape = f"exp(-{cal.coast_decay:.2f} s)" if cal.coast_decay > 0 else f"(1-s)^{cal.coast_exponent:.2f}"
            extreme = max(trace.turns) if trace.turns else math.nan
            floors = (1.5, math.inf, math.inf) if quirks.onvif else (0.5, 2.0, 1.0)  # RMS, max, extremes
            met = rms(trace.errors) <= floors[0] and worst <= floors[1] and extreme <= floors[2]  # NaN: missed
            print(f"| {quirks.name} | {speed:.0f} deg/s | {rms(trace.errors):.2f} | {worst:.2f} | "
                  f"{extreme:.2f} | {trace.stops} / {len(trace.turns)} | {trace.stops_per_turn} | "
                  f"{driver.check.status} "
                  f"({driver.check.speed_ratio:.3f}) | {shape} over "
                  f"{min(cal.coast_duration):.2f}-{max(cal.coast_duration):.2f} s | {'met' if met else 'MISSED'} |",
                  flush=True)


def calibrated(quirks: Quirks, up_to_speed: float):
    """What ptz_calibrate measures on this camera (its own axis, on the simulated clock)."""
    clock = SimClock(0.0)
    camera = quirks.camera(quirks.axis(clock, 177.5))
    levels = [1] if quirks.onvif else [1, 2, 3, 4, 5]
    return calibrate(camera, "bench", levels, up_to_speed=up_to_speed, pacing=Pacing(clock.sleep, clock),
                     log=lambda _: None)


@dataclass
class Trace:
    errors: list[float]  # [deg] true pan minus plan, map frame
    turns: list[float]  # [deg] |turning point - nearest planned extreme|
    commands_per_minute: float = 0.0
    stops: int = 0  # Stops sent after the first 10 s
    stops_per_turn: int = 0  # the most Stops sent after the first 10 s nearest one planned turning point


def follow(quirks: Quirks, schedule: PanSchedule, frame: MountFrame, minutes: float, rate: float,
           cal=None, speed_factor: float = 1.0, start_offset: float = 0.0,
           tracker: dict | None = None, timed_stops: bool = True) -> tuple[Trace, PtzDriver]:
    cal = cal or calibrated(quirks, math.degrees(schedule.speed) * RETURN_SPEED)
    clock = SimClock(EPOCH)
    centre = float(frame.to_camera(schedule.psi0, cal.pan_range / 2))
    model = quirks.axis(clock, centre + start_offset, speed_factor)
    camera = quirks.camera(model)
    driver = PtzDriver(lambda: camera, cal, frame, log=lambda lvl, msg: None)
    driver.tracker = PanTracker(cal, **(tracker or {}))
    driver.control_period = 1.0 / rate if timed_stops else None  # the node's one-shot Stop timer (driver.stop_at)
    driver.set_schedule(schedule)
    extremes = np.array([centre - math.degrees(abs(schedule.half_sweep)),
                         centre + math.degrees(abs(schedule.half_sweep))])
    trace = Trace([], [])
    direction, turn = 0, None
    for step in range(int(minutes * 60 * rate)):
        if step == 10 * rate:
            stops_before = camera.stops
        tick = EPOCH + step / rate
        clock.t = tick
        driver.tick(tick)
        timed = driver.stop_at if driver.stop_at is not None and driver.stop_at < tick + 1.0 / rate else None
        for k in range(SAMPLES_PER_TICK):
            at = tick + k / (rate * SAMPLES_PER_TICK)
            if timed is not None and timed <= at:  # the node's one-shot timer, at its instant
                clock.t, timed = max(tick, timed), None
                driver.timed_stop(clock.t)
            clock.t = at
            if step >= 10 * rate:  # after the first 10 s (the slew onto the schedule)
                direction, turn = score(trace, model.state(), float(schedule.angle(at)), frame, extremes,
                                        direction, turn)
        if timed is not None:
            clock.t = timed
            driver.timed_stop(timed)
    clock.t = EPOCH + int(minutes * 60 * rate) / rate
    trace.commands_per_minute = camera.commands / minutes
    trace.stops = camera.stops - stops_before
    trace.stops_per_turn = most_stops_per_turn(schedule, [t for t in camera.stop_times if t >= EPOCH + 10.0])
    return trace, driver


def score(trace: Trace, state: tuple[float, float], planned: float, frame: MountFrame, extremes: np.ndarray,
          direction: int, turn: float | None) -> tuple[int, float | None]:
    """One sample of the true pan (camera degrees, its velocity) against the plan (map frame): its error, and the
    turning point when the axis has reversed; returns the direction and the furthest pan of the leg so far."""
    pan, velocity = state
    trace.errors.append(math.degrees((frame.to_map(pan) - planned + math.pi) % (2 * math.pi) - math.pi))
    if velocity != 0.0 and np.sign(velocity) != direction:
        if direction != 0 and turn is not None:
            trace.turns.append(float(np.min(np.abs(extremes - turn))))
        return int(np.sign(velocity)), pan
    if direction != 0:
        return direction, max(turn, pan) if direction > 0 else min(turn, pan)
    return direction, turn


def most_stops_per_turn(schedule: PanSchedule, stops: list[float]) -> int:
    """Each Stop counted at the planned turning point nearest it (psi(t) turns a quarter period after the epoch,
    then every half period); the most any turning point got. A turn needs one; a hunting tracker sends many."""
    if not stops:
        return 0
    half = schedule.period / 2.0
    nearest = np.round((np.asarray(stops) - schedule.epoch - schedule.period / 4.0) / half)
    return int(np.max(np.unique(nearest, return_counts=True)[1]))


def rms(x) -> float:
    x = np.asarray(x)
    return float(np.sqrt(np.mean(x * x)))


def schedule_at(rate_deg_s: float, half_sweep_deg: float = 50.0) -> PanSchedule:
    return PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(half_sweep_deg),
                       period=4 * half_sweep_deg / rate_deg_s, epoch=EPOCH)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=5.0, help="simulated minutes per row")
    ap.add_argument("--rate", type=float, default=20.0, help="control rate [Hz]")
    ap.add_argument("--quick", action="store_true", help="one camera, one sweep (the smoke test's run)")
    ap.add_argument("--matrix", action="store_true", help="issue 34's cameras only (8-25 counts/deg, 40-250 ms, "
                    "0.1-1.0 s coasts of either shape)")
    ap.add_argument("--rows", default="", help="with --matrix: these cameras only, by number from 0 (\"0,3\")")
    ap.add_argument("--speeds", default="", help="with --matrix: these sweep speeds only [deg/s] (\"2,8\")")
    ap.add_argument("--turn-scoring", choices=("auto", "instant", "extreme", "both"), default="auto",
                    help="with --matrix: how the tracker scores the schedule's turning points (segame_ptz.tracking)")
    ap.add_argument("--turn-plans", choices=("auto", "on", "off"), default="auto",  # auto: the tracker's default
                    help="with --matrix: the tracker's three-command turn plans (PanTracker(turn_plans=...))")
    ap.add_argument("--extreme-tolerance", type=float, default=None,
                    help="with --matrix: [deg] a turn's extreme this near the planned one costs nothing")
    ap.add_argument("--extreme-weight", type=float, default=None,
                    help="with --matrix: [1/deg^2 x deg^2] what an extreme beyond the tolerance costs, squared")
    ap.add_argument("--error-cap", type=float, default=None,
                    help="with --matrix: [deg] an error beyond this costs the tracker more (PanTracker(error_cap=...))")
    ap.add_argument("--error-cap-weight", type=float, default=None, help="with --matrix: how much more")
    ap.add_argument("--timed-stops", choices=("on", "off"), default="on",
                    help="with --matrix: the turn's Stop sent at its instant between two ticks (the node's one-shot "
                         "timer), or only at a tick")
    ap.add_argument("--up-to-speed", type=float, default=DEFAULT_UP_TO_SPEED,
                    help="with --matrix: [deg/s] each camera calibrated up to this speed (ptz_calibrate --up-to-speed)")
    ap.add_argument("--calibrate-to", type=float, default=0.0,
                    help="with --matrix: in place of --up-to-speed, up to this many times the sweep's speed")
    args = ap.parse_args()
    frame = MountFrame(home_heading=math.radians(270.0), clockwise=True)
    if args.matrix:
        levels = f"{args.calibrate_to:g} x the sweep's speed" if args.calibrate_to else f"{args.up_to_speed:g} deg/s"
        print(f"100 deg sweeps, {args.minutes} simulated minutes per row, control {args.rate:.0f} Hz, levels "
              f"calibrated up to {levels}; true pan minus plan [deg] after the first 10 s\n")
        tracker = {"turn_scoring": args.turn_scoring}
        if args.turn_plans != "auto":
            tracker["turn_plans"] = args.turn_plans == "on"
        if args.extreme_tolerance is not None:
            tracker["extreme_tolerance"] = args.extreme_tolerance
        if args.extreme_weight is not None:
            tracker["extreme_weight"] = args.extreme_weight
        if args.error_cap is not None:
            tracker["error_cap"] = args.error_cap
        if args.error_cap_weight is not None:
            tracker["error_cap_weight"] = args.error_cap_weight
        matrix(frame, args.minutes, args.rate, args.rows, tuple(float(v) for v in args.speeds.split(",") if v), tracker,
               args.timed_stops == "on", args.calibrate_to, args.up_to_speed)
        return
    print(f"100 deg sweeps (half-sweep 50 deg), {args.minutes} simulated minutes per row, control {args.rate:.0f} Hz;"
          " true pan minus plan [deg] after the first 10 s\n")
    print("| camera | sweep | RMS | max | extremes: worst / mean | levels calibrated | commands per minute |")
    print("|---|---|---|---|---|---|---|")
    for quirks in CAMERAS[1:2] if args.quick else CAMERAS:
        for speed in (8.0,) if args.quick else (2.0, 5.0, 8.0):
            trace, driver = follow(quirks, schedule_at(speed), frame, args.minutes, args.rate)
            beyond = " (faster than the camera: warned)" if driver.state().too_fast else ""
            worst, mean = (max(trace.turns), np.mean(trace.turns)) if trace.turns else (math.nan, math.nan)
            print(f"| {quirks.name} | {speed:.0f} deg/s{beyond} | {rms(trace.errors):.2f} | "
                  f"{np.max(np.abs(trace.errors)):.2f} | {worst:.2f} / {mean:.2f} "
                  f"({len(trace.turns)} turns) | {len(driver.cal.levels)} (fastest {max(driver.cal.speeds):.2f} "
                  f"deg/s) | {trace.commands_per_minute:.0f} |")
    sched = schedule_at(5.0)
    quirks = CAMERAS[1]
    cal = calibrated(quirks, 6.25)
    a, _ = follow(quirks, sched, frame, args.minutes, args.rate, cal)
    # camera 2 on the same epoch: another unit whose axis runs 5 % faster than the calibration says
    b, _ = follow(quirks, sched, MountFrame(math.radians(200.0)), args.minutes, args.rate, cal, 1.05, 5.0)
    phase = np.array(a.errors) - np.array(b.errors)
    print(f"\ntwo cameras on one epoch ({quirks.name}, the second 5 % faster than its calibration, starting 5 deg "
          f"off): phase error RMS {rms(phase):.2f} deg = {rms(phase) / 5.0:.3f} s at 5 deg/s, "
          f"max {np.max(np.abs(phase)):.2f} deg")
    nominal = reolink_default("bench")
    trace, driver = follow(quirks, sched, frame, args.minutes, args.rate, nominal)
    state = driver.state()
    print(f"uncalibrated ({quirks.name}, the driver on nominal figures): true error RMS {rms(trace.errors):.1f} deg, "
          f"the driver's own error {math.degrees(abs(state.error)):.1f} deg at the end; verdict "
          f"{driver.check.status} (speed ratio {driver.check.evidence.median:.2f})")


if __name__ == "__main__":
    main()
