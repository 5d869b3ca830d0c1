#!/usr/bin/env python3
"""How long truth would have the drone in view in each flight of a trial, with no facility: the flight's plan (its
window, sweep phase, launch) flown exactly, every camera exactly on its schedule, and each frame judged by the
sim's own truth (segame_sim's `drone_truth`: the pinhole camera, line of sight past the buildings, the drone's
span in pixels) at a steady frame rate. It tells which scenarios and frame sizes give flights that the floor
"in view at >= 4 px for >= 2 s" counts, before a trial is flown, and what a live trial's truth (the frames the
sim drew) lost against it.

  python scripts/bench/in_view_forecast.py case_study [--solution DIR/solution.json] [--flights 10] [--seed 0]
      [--width 640 --height 360 --fps 10] [--hfov DEG] [--trial DIR]

Without --solution the site is solved first (`segame solve`, as `segame trial` does).

Per scenario: each flight's longest stretch in view at >= 4 px in one camera (segame_trial.frames.
longest_in_view, the floor's measure), and how many flights reach IN_VIEW_SECONDS. With --trial, each recorded
flight's live figure (records.jsonl: `stretch_in_view`) beside its forecast.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np


def flight_frames(site, buildings, pair, window, draw, width: int, height: int, fps: float, hfov: float,
                  altitude: float):
    """{camera id: [TruthFrame]} of one flight as a steady sim would draw them (ideal pans and flight)."""
    from segame_planner.model import headings, placement_constants, sensor_constants
    from segame_sim.render.frame import drone_truth
    from segame_sim.render.pinhole import PinholeCamera
    from segame_sim.world.objects import Drone, wall_mount
    from segame_trial.flights import camera_indices, flight_seconds, sweep_period
    from segame_trial.frames import TruthFrame

    first, last = window
    m = site.mission
    seconds = flight_seconds(site, window)
    t = np.arange(0.0, seconds, 1.0 / fps)  # [s] after launch
    model_t = m.launch_offset + first * m.dt + draw.sweep_phase * sweep_period(site) + t
    consts = placement_constants(sensor_constants(site), pair.positions)
    cos_h, sin_h = headings(consts, model_t)
    steps = m.dt * np.arange(last - first + 1)
    way = pair.path[first:last + 1]
    xy = np.stack([np.interp(t, steps, way[:, 0]), np.interp(t, steps, way[:, 1])], axis=1)
    out = {}
    for j in camera_indices(site):
        mount = (*map(float, pair.positions[j]), float(site.sensors[j].mount_height))
        wall = wall_mount(buildings, mount)
        frames = []
        for k, tk in enumerate(t):
            yaw = math.atan2(sin_h[j, k], cos_h[j, k])
            cam = PinholeCamera(width, height, hfov, mount, yaw, 0.0)
            truth = drone_truth(cam, Drone(np.array([xy[k, 0], xy[k, 1], altitude])), buildings, wall)
            frames.append(TruthFrame(float(tk), yaw, truth.status, float(truth.size)))
        out[site.sensors[j].id] = frames
    return out


def main() -> int:
    from segame_planner.cli import resolve_site
    from segame_planner.site import load_site
    from segame_sim.world.site import load_world
    from segame_trial.flights import flight_window, scenario_pairs
    from segame_trial.frames import longest_in_view
    from segame_trial.scoring import IN_VIEW_SECONDS
    from segame_trial.trial import SCENARIOS, draw_flight, scenario_name
    from segame_trial.trial_cli import camera_fov, camera_height, trial_wind

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("site")
    ap.add_argument("--solution", help="the trial's solution.json (segame solve --out; default: solved now)")
    ap.add_argument("--flights", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=360)
    ap.add_argument("--fps", type=float, default=10.0)
    ap.add_argument("--hfov", type=float, help="[deg] (default: the trial's, the site's directional fov)")
    ap.add_argument("--trial", help="a trial folder: its records' live stretch beside the forecast")
    ap.add_argument("--scenario", action="append", default=[], help="only this scenario (repeatable)")
    args = ap.parse_args()
    site = load_site(resolve_site(args.site))
    buildings = list(load_world(resolve_site(args.site)).buildings)
    solution = args.solution
    if solution is None:
        import tempfile

        from segame_trial.trial_cli import ensure_solution

        solution = ensure_solution(resolve_site(args.site), Path(tempfile.mkdtemp(prefix="in_view_forecast-")))
    pairs = scenario_pairs(site, solution)
    hfov = math.radians(args.hfov) if args.hfov else camera_fov(site)
    live = {}
    if args.trial:
        for line in (Path(args.trial) / "records.jsonl").read_text().splitlines():
            r = json.loads(line)
            live[(r["scenario"], r["flight"])] = r.get("stretch_in_view")
    print(f"{site.name}: {args.width}x{args.height} at {args.fps:g} fps, hfov {math.degrees(hfov):.1f} deg; "
          f"longest stretch in view at >= 4 px per flight [s] (camera)")
    total = reached = 0
    for s, (a, d) in enumerate(SCENARIOS):
        name = scenario_name(a, d)
        if args.scenario and name not in args.scenario:
            continue
        window = flight_window(site, pairs[name])
        cells = []
        for f in range(args.flights):
            draw = draw_flight(args.seed, s, f, trial_wind(site))
            frames = flight_frames(site, buildings, pairs[name], window, draw, args.width, args.height, args.fps, hfov,
                                   camera_height(site))
            best = max(frames, key=lambda c: longest_in_view(frames[c]))
            stretch = longest_in_view(frames[best])
            total += 1
            reached += stretch >= IN_VIEW_SECONDS
            cell = f"{stretch:.1f} ({best})"
            if (name, f) in live:
                got = live[(name, f)]
                cell += f" live {'-' if got is None else f'{got:.1f}'}"
            cells.append(cell)
        print(f"{name}: " + ", ".join(cells))
    print(f"flights in view at >= 4 px for >= {IN_VIEW_SECONDS:g} s in one stretch: {reached} of {total}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
