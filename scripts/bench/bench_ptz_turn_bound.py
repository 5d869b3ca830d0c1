#!/usr/bin/env python3
"""What one turn of a sweep can achieve on a camera, by brute force: a bound for bench_ptz's floors.

  scripts/bench/bench_ptz_turn_bound.py [--rows 0,3,5,6] [--speed 8] [--cap 1.25,2] [--extreme 1]

Independent of the tracker: the camera is the fake's kinematics (segame_sim.fakes.pan_model's coast
shapes, a row of bench_ptz's MATRIX), the plan a triangle turning at speed V at t = 0. The class of
manoeuvres searched, every one of them on a grid: on the sweep, then a ramp at the fastest (or slowest)
level to an error e_s, the Stop taking effect at t_s at level v1 (the coast then runs from v1 for the
camera's coast time, in its shape), then the fastest level back until the error is 0, then on the sweep.
Latency does not matter here (every command can be sent ahead). Levels are the camera's up to `cap`
times V (1.25: what bench_ptz calibrates). Printed per row: the least max error with the extreme within
1 deg, and the least integral of e^2 with max <= 2 deg and extreme <= 1 deg, as an RMS over a half
period (the turn's error alone, none between turns: a lower estimate of what the sweep can reach in
this class, not of every manoeuvre).
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from bench_ptz import MATRIX, Quirks, schedule_at
from segame_sim.fakes.pan_model import coast_fraction

EXTREME_FLOOR, MAX_FLOOR = 1.0, 2.0  # [deg] issue 34's floors


def turn_grid(quirks: Quirks, speed: float, cap: float, step: float) -> np.ndarray:
    """Rows (max |e|, |extreme error|, integral of e^2, v1, t_s, e_s) over the grid of manoeuvres."""
    levels = np.array([k * quirks.speed_per_level for k in range(1, 65)])
    levels = levels[: int(np.argmax(levels >= cap * speed)) + 1] if (levels >= cap * speed).any() else levels
    coast = quirks.coast_time
    tau = np.arange(0.0, coast + 1e-9, step / 2)
    fraction = np.array([coast_fraction(quirks.coast_shape, s) for s in tau / coast])
    gain = (levels.max() - speed) if levels.max() > speed else 0.0  # error gained per second at the fastest level
    lose = speed - levels.min()
    errors = np.arange(-3.0, 3.0 + 1e-9, step)
    rows = []
    for v1 in levels:
        for t_s in np.arange(-2.5, 0.5, step):
            t = t_s + tau
            plan = -speed * np.abs(t)
            g = v1 * coast * fraction - (plan - plan[0])  # error during the coast, less e_s
            peak = plan[0] + v1 * coast * fraction[-1]  # the camera's extreme, less e_s (planned extreme: 0)
            e_s = errors
            worst = np.maximum(np.abs(e_s), np.maximum(e_s + g.max(), -(e_s + g.min())))
            coast_int = e_s * e_s * coast + 2 * e_s * np.sum(g) * step / 2 + np.sum(g * g) * step / 2
            rate = np.where(e_s > 0, gain, lose)
            ramp = np.where(rate > 0, np.abs(e_s) ** 3 / (3 * np.maximum(rate, 1e-9)), np.where(e_s == 0, 0.0, np.inf))
            e_end = e_s + g[-1]
            t_end = t_s + coast
            if t_end >= 0:  # the plan is falling: back at the fastest level if above it, the slowest if below
                back = np.abs(e_end) ** 3 / (3 * np.where(e_end > 0, levels.max() - speed, speed - levels.min()))
            else:  # the axis turned before the plan did: this class has no second reversal
                back = np.full_like(e_s, np.inf)
            total = ramp + coast_int + back
            ok = np.isfinite(total)
            rows.append(np.column_stack((worst, np.abs(e_s + peak), total, np.full_like(e_s, v1),
                                         np.full_like(e_s, t_s), e_s))[ok])
    return np.concatenate(rows)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rows", default="0,3,5,6", help="bench_ptz MATRIX rows, from 0")
    ap.add_argument("--speed", type=float, default=8.0, help="sweep speed [deg/s]")
    ap.add_argument("--cap", default="1.25,2", help="levels up to these multiples of the speed")
    ap.add_argument("--step", type=float, default=0.01, help="grid step [s] and [deg]")
    ap.add_argument("--extreme", type=float, default=EXTREME_FLOOR,
                    help="[deg] the extreme's limit (issue 34's floor 1; less: the margin a tracker keeps)")
    args = ap.parse_args()
    half_period = schedule_at(args.speed).period / 2.0
    print(f"one turn at {args.speed:.0f} deg/s, half period {half_period:.1f} s, grid {args.step}\n")
    limit = f"{args.extreme:g}"
    print(f"| camera | levels up to | least max (extreme <= {limit}) | its extreme error | least RMS (max <= 2, "
          f"extreme <= {limit}) "
          "| its max / extreme |")
    print("|---|---|---|---|---|---|")
    for k in (int(r) for r in args.rows.split(",")):
        quirks = MATRIX[k]
        for cap in (float(c) for c in args.cap.split(",")):
            grid = turn_grid(quirks, args.speed, cap, args.step)
            reach = grid[grid[:, 1] <= args.extreme]
            best = reach[np.argmin(reach[:, 0])] if len(reach) else None
            floors = reach[reach[:, 0] <= MAX_FLOOR]
            cheap = floors[np.argmin(floors[:, 2])] if len(floors) else None
            least = f"{best[0]:.2f} deg" if best is not None else "none"
            rms = (f"{math.sqrt(cheap[2] / half_period):.2f} deg | {cheap[0]:.2f} / {cheap[1]:.2f} deg"
                   if cheap is not None else "unreachable | -")
            print(f"| {quirks.name} | {cap:g} x | {least} | {best[1]:.2f} deg | {rms} |" if best is not None else
                  f"| {quirks.name} | {cap:g} x | none | - | {rms} |", flush=True)


if __name__ == "__main__":
    main()
