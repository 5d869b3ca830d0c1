#!/usr/bin/env python3
"""PTZ tracking benchmark: pan tracking error over a simulated sweep, and phase error between cameras.

  scripts/bench_ptz.py [--minutes 5] [--latency 0.05] [--rate 20]

The driver's real logic (segame_ptz.driver.PtzDriver with its tracker) runs against the fake
camera's kinematic pan model (segame_sim.pan_model: speed tiers, 1.09 s overshoot coast after
Stop, command latency, 355 deg limits) on a simulated clock, so 5 minutes take seconds. Two
cameras with different mounts follow one schedule epoch; their phase error is the difference
of their tracking errors, also expressed as a time offset at the sweep's pan rate.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from segame_common.pan_schedule import PanSchedule
from segame_ptz.calibration import reolink_default
from segame_ptz.driver import MountFrame, PtzDriver
from segame_sim.pan_model import PanModel, PanModelConfig


class SimClock:
    def __init__(self, t0: float) -> None:
        self.t = t0

    def __call__(self) -> float:
        return self.t


class ModelCamera:
    """PanCamera over a PanModel in-process: the same kinematics the fake cameras serve over HTTP."""

    levels = tuple(range(1, 65))

    def __init__(self, model: PanModel, counts_per_degree: float) -> None:
        self.model, self.cpd = model, counts_per_degree

    def connect(self) -> None: ...

    def close(self) -> None: ...

    def move(self, direction: int, level: int) -> None:
        self.model.command(direction, level)

    def stop(self) -> None:
        self.model.command(0, 1)

    def position(self) -> float:
        return float(self.model.counts())


def run(minutes: float, latency: float, rate: float, overshoot: bool, levels: list[int]) -> dict:
    epoch = 1_800_000_000.0
    clock = SimClock(epoch)
    schedule = PanSchedule(psi0=math.radians(90.0), half_sweep=math.radians(45.0), period=36.0, epoch=epoch)
    cameras = []
    # Two cameras on one epoch: different mounts and start pans, and camera 2's axis really runs 5 % faster
    # and with 30 ms more latency than its calibration says (calibration drift), so the phase error is not 0.
    for home, start_offset, speed_factor, extra_latency in ((math.radians(270.0), 0.0, 1.0, 0.0),
                                                           (math.radians(200.0), 40.0, 1.05, 0.03)):
        cal = reolink_default("bench")
        idx = [cal.levels.index(lv) for lv in levels]
        cal.levels = list(levels)
        cal.speeds = [cal.speeds[i] for i in idx]
        cal.overshoot = [cal.overshoot[i] if overshoot else 0.0 for i in idx]
        cal.latency = latency
        frame = MountFrame(home_heading=home, clockwise=True)
        start = float(frame.to_camera(schedule.psi0, 177.5)) + start_offset
        model = PanModel(PanModelConfig(counts_per_degree=cal.counts_per_degree, latency=latency + extra_latency,
                                        overshoot=overshoot, start_pan=start,
                                        fixed_level=levels[0] if len(levels) == 1 else None,
                                        speed_factor=speed_factor), clock=clock)
        driver = PtzDriver(lambda m=model, c=cal: ModelCamera(m, c.counts_per_degree), cal, frame,
                           log=lambda lvl, msg: None)
        driver.set_schedule(schedule)
        cameras.append((driver, model, frame))
    errors = [[], []]
    dt = 1.0 / rate
    steps = int(minutes * 60 * rate)
    for _ in range(steps):
        for i, (driver, model, frame) in enumerate(cameras):
            driver.tick(clock.t)
            truth = frame.to_map(model.pan_degrees())  # the axis itself, not the driver's reading
            errors[i].append(math.degrees((truth - float(schedule.angle(clock.t)) + math.pi) % (2 * math.pi) - math.pi))
        clock.t += dt
    e = np.array(errors)[:, int(10 * rate):]  # skip the first 10 s (initial slew onto the schedule)
    phase = e[0] - e[1]
    pan_rate_deg = math.degrees(4 * abs(schedule.half_sweep) / schedule.period)
    return {"rms": [float(np.sqrt(np.mean(x * x))) for x in e], "max": [float(np.max(np.abs(x))) for x in e],
            "phase_rms": float(np.sqrt(np.mean(phase * phase))), "phase_max": float(np.max(np.abs(phase))),
            "pan_rate": pan_rate_deg}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=5.0)
    ap.add_argument("--latency", type=float, default=0.05)
    ap.add_argument("--rate", type=float, default=20.0, help="control rate [Hz]")
    args = ap.parse_args()
    print(f"schedule: psi0 90 deg, half-sweep 45 deg, period 36 s (pan rate {4 * 45 / 36:.1f} deg/s); "
          f"{args.minutes} simulated minutes, latency {args.latency * 1e3:.0f} ms, control {args.rate:.0f} Hz")
    for label, overshoot, levels in (("overshoot on, levels 1-5 (Reolink HTTP)", True, [1, 2, 3, 4, 5]),
                                      ("overshoot on, level 4 only (ONVIF: speed ignored)", True, [4]),
                                      ("overshoot off, levels 1-5", False, [1, 2, 3, 4, 5])):
        r = run(args.minutes, args.latency, args.rate, overshoot, levels)
        print(f"{label}:")
        for i in range(2):
            print(f"  camera {i + 1}: tracking error RMS {r['rms'][i]:.2f} deg, max {r['max'][i]:.2f} deg")
        print(f"  phase error between the cameras: RMS {r['phase_rms']:.2f} deg, max {r['phase_max']:.2f} deg "
              f"(= {r['phase_rms'] / r['pan_rate']:.3f} s RMS at {r['pan_rate']:.1f} deg/s)")


if __name__ == "__main__":
    main()
