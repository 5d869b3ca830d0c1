#!/usr/bin/env python3
"""CPU time the PTZ driver spends per control tick, most of it choosing the command.

  scripts/bench/bench_ptz_cpu.py [--rows 5] [--speed 8] [--seconds 60] [--up-to-speed 16 | --calibrate-to 1.25]

The driver (segame_ptz.driver.PtzDriver with its tracker) runs on bench_ptz's simulated clock against a matrix
camera's kinematics, calibrated first; each tick's CPU time (time.process_time, this process only) is taken
around PtzDriver.tick. Printed: mean and 95th percentile per tick, and the share of one core this is at the
control rate. CPU time, not wall time, but a loaded host still slows it (caches, frequency): give the load.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from bench_ptz import EPOCH, MATRIX, SimClock, calibrated, schedule_at
from segame_ptz.calibration import DEFAULT_UP_TO_SPEED
from segame_ptz.driver import MountFrame, PtzDriver


def tick_costs(row: int, speed: float, seconds: float, rate: float, up_to_speed: float) -> tuple[np.ndarray, int]:
    """(CPU time of each tick after the first second [s], levels calibrated)."""
    quirks = MATRIX[row]
    schedule = schedule_at(speed)
    cal = calibrated(quirks, up_to_speed)
    frame = MountFrame(home_heading=math.radians(270.0), clockwise=True)
    clock = SimClock(EPOCH)
    model = quirks.axis(clock, float(frame.to_camera(schedule.psi0, cal.pan_range / 2)))
    camera = quirks.camera(model)
    driver = PtzDriver(lambda: camera, cal, frame, log=lambda lvl, msg: None)
    driver.set_schedule(schedule)
    costs = []
    for _ in range(int(seconds * rate)):
        before = time.process_time()
        driver.tick(clock.t)
        costs.append(time.process_time() - before)
        clock.t += 1.0 / rate
    return np.array(costs[int(rate):]), len(cal.levels)  # the first second: connecting


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rows", default="5", help="bench_ptz MATRIX rows, from 0")
    ap.add_argument("--speed", type=float, default=8.0, help="sweep speed [deg/s]")
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per row")
    ap.add_argument("--rate", type=float, default=20.0, help="control rate [Hz]")
    ap.add_argument("--up-to-speed", type=float, default=DEFAULT_UP_TO_SPEED,
                    help="[deg/s] levels calibrated up to this speed (ptz_calibrate --up-to-speed)")
    ap.add_argument("--calibrate-to", type=float, default=0.0,
                    help="in place of --up-to-speed, up to this many times the sweep's speed")
    args = ap.parse_args()
    up_to_speed = args.speed * args.calibrate_to if args.calibrate_to else args.up_to_speed
    with open("/proc/loadavg") as f:
        print(f"load {f.read().split()[0]}; {args.seconds:.0f} simulated s per row at {args.rate:.0f} Hz\n")
    print("| camera | levels | CPU per tick: mean / p95 | share of a core at the rate |")
    print("|---|---|---|---|")
    for row in (int(r) for r in args.rows.split(",")):
        costs, levels = tick_costs(row, args.speed, args.seconds, args.rate, up_to_speed)
        print(f"| {MATRIX[row].name} | {levels} | {1e3 * costs.mean():.2f} / {1e3 * np.percentile(costs, 95):.2f} ms "
              f"| {100 * costs.mean() * args.rate:.0f} % |", flush=True)


if __name__ == "__main__":
    main()
