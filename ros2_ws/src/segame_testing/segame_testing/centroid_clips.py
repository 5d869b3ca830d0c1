"""The reported centroid of a drone against its projection, by the drone's span: the rendered clips and the
judge shared by the detector's unit test (segame_detector/test/test_centroid_sigma.py) and
bench_centroid_sigma.py, which measures and fits DetectorConfig's ray sigma (docs/detector.md)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import stats
from segame_detector.detector import Detector, DetectorConfig
from segame_detector.intrinsics import CameraGeometry
from segame_sim.render.clips import ClipSpec, PassSpec, render_clip

AREA = (0.0, 100.0, 0.0, 100.0)  # [m] the clutter's area; no buildings: the drone against sky and ground


def hover_clip(range_m: float, seed: int, width: int = 640, height: int = 360, duration: float = 3.0) -> ClipSpec:
    """A slow-sweeping camera and the drone crossing its view at `range_m` [m], at a seeded bearing, height,
    speed (0.2-2 m/s, so its image moves by up to a few px per frame and blurs) and heading."""
    rng = np.random.default_rng([seed, 36])
    psi0 = math.radians(90.0)
    drone = PassSpec(bearing=psi0 + float(rng.uniform(-0.2, 0.2)), range=range_m,
                     altitude=4.0 + range_m * float(rng.uniform(-0.1, 0.25)), speed=float(rng.uniform(0.2, 2.0)),
                     crossing=float(rng.choice([1, -1]) * rng.uniform(0.8, 2.3)), t_mid=0.5 * duration)
    return ClipSpec(width=width, height=height, duration=duration, psi0=psi0, half_sweep=math.radians(30.0),
                    pan_rate=math.radians(float(rng.uniform(1.5, 6.0))), sweep_phase=float(rng.uniform(0.0, 10.0)),
                    seed=seed, drone=drone)


def skyline_clip(range_m: float, seed: int, width: int = 320, height: int = 180, duration: float = 3.0) -> ClipSpec:
    """hover_clip's drone on the horizon: at the camera's height with the camera level, so its image straddles the
    sky and the ground, as on bench_tracker_live.py's two_cameras site (30 deg across, a 2 deg/s sweep of +-10 deg,
    the drone at up to 0.6 m/s)."""
    spec = hover_clip(range_m, seed, width, height, duration)
    drone = dataclasses.replace(spec.drone, altitude=spec.mount[2], speed=min(spec.drone.speed, 0.6))
    return dataclasses.replace(spec, hfov=math.radians(30.0), tilt=0.0, half_sweep=math.radians(10.0),
                               pan_rate=math.radians(2.0), drone=drone)


def geometry(spec: ClipSpec) -> CameraGeometry:
    return CameraGeometry(spec.width, spec.height, 0.5 * spec.width / math.tan(0.5 * spec.hfov),
                          0.5 * (spec.width - 1), 0.5 * (spec.height - 1), spec.tilt)


def centroid_errors(spec: ClipSpec, config: DetectorConfig | None = None) -> np.ndarray:
    """(n, 7): du, dv [px] (the sighting's centroid less the drone's projection), its blob box's width and height
    [px], the drone's true span [px], and the sighting's stated bearing and elevation sigmas times the focal length
    [px], of each sighting on the drone (centroid within max(3 px, true span) of its projection), the detector fed
    the camera's true pan (known exactly: the stated sigmas are the image's alone)."""
    g = geometry(spec)
    detector = Detector(g, config or DetectorConfig())
    rows = []
    for frame in render_clip(spec, [], AREA):
        truth = frame.truth
        for s in detector.process(frame.image, frame.time, frame.yaw).sightings:
            if truth.status == "in_view" and math.hypot(s.u - truth.u, s.v - truth.v) <= max(3.0, truth.size):
                rows.append((s.u - truth.u, s.v - truth.v, s.box[2], s.box[3], truth.size,
                             s.bearing_sigma * g.focal, s.elevation_sigma * g.focal))
    return np.array(rows).reshape(-1, 7)


def nis_band(samples: int, dof: int = 1, level: float = 0.95) -> tuple[float, float]:
    """The two-sided `level` band of the mean of `samples` normalised squared errors of `dof` each."""
    return (float(stats.chi2.ppf(0.5 * (1 - level), samples * dof)) / samples,
            float(stats.chi2.ppf(0.5 * (1 + level), samples * dof)) / samples)
