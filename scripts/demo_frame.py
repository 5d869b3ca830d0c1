#!/usr/bin/env python3
"""One frame of the simulated facility as a camera of the plan sees it, with the renderer's truth box drawn.

  python scripts/demo_frame.py [--site airfield] [--sensor ptzcam01] [--out out/sim_frame.png]

The camera stands at its site mount (the sensor's initial position, or the middle of its building's
wall nearest the sweep centre) at its mount height, looking at its sweep centre psi0; the drone hovers
8 m in front of it at 3 m. Written at 1280x720 through the same renderer the `sim` node serves.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import cv2
import numpy as np
from segame_planner.site import bundled_site, load_site
from segame_sim.render.frame import Exposure, render_frame
from segame_sim.render.pinhole import PinholeCamera
from segame_sim.world.objects import Drone
from segame_sim.world.site import load_world


def mount_point(site, sensor) -> np.ndarray:
    """The middle of the building edge whose outward normal is nearest the sweep centre."""
    if sensor.initial_position is not None:
        return np.asarray(sensor.initial_position)
    building = next(b for b in site.buildings if b.id == sensor.building)
    v = np.asarray(building.vertices)
    best, point = -2.0, v[0]
    for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):
        normal = np.array([b[1] - a[1], a[0] - b[0]]) / np.linalg.norm(b - a)
        score = normal @ np.array([math.cos(sensor.psi0), math.sin(sensor.psi0)])
        if score > best:
            best, point = score, 0.5 * (a + b) + 0.05 * normal
    return point


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--site", default="airfield")
    ap.add_argument("--sensor", default="ptzcam01")
    ap.add_argument("--out", default="out/sim_frame.png")
    args = ap.parse_args()
    path = bundled_site(args.site) if not Path(args.site).exists() else Path(args.site)
    site, world = load_site(path), load_world(path)
    sensor = next(s for s in site.sensors if s.id == args.sensor)
    xy = mount_point(site, sensor)
    cam = PinholeCamera(1280, 720, math.radians(87.0), (float(xy[0]), float(xy[1]), sensor.mount_height),
                        sensor.psi0 + 0.1, 0.0)
    drone = Drone(np.array([xy[0] + 8.0 * math.cos(sensor.psi0), xy[1] + 8.0 * math.sin(sensor.psi0), 3.0]))
    img, truth = render_frame(cam, 12.0, list(world.buildings), drone, world.clutter(0),
                              Exposure(1.0 / 60.0, math.radians(6.0)))
    half = max(4.0, 0.75 * truth.size)
    cv2.rectangle(img, (int(truth.u - half), int(truth.v - half)), (int(truth.u + half), int(truth.v + half)),
                  (0, 0, 255), 1)
    cv2.putText(img, f"truth: {truth.status}, {truth.size:.1f} px, {truth.range:.1f} m",
                (int(truth.u - half), int(truth.v - half) - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 255), 1,
                cv2.LINE_AA)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(args.out, img)
    print(f"{args.out}: {args.sensor} at ({xy[0]:.1f}, {xy[1]:.1f}, {sensor.mount_height:.1f}) m, drone "
          f"{truth.status} at ({truth.u:.1f}, {truth.v:.1f}) px, {truth.size:.1f} px across, {truth.range:.1f} m")


if __name__ == "__main__":
    main()
