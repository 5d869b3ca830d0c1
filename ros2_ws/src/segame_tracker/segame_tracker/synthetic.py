"""Synthetic sightings of a known trajectory, for the tracker's tests and benchmark (no ROS).

Each camera sits at its mount and pans by its schedule (paper eq. 3, segame_common.pan_schedule) or
holds a heading; it draws frames at `fps` from its own phase and reports the drone in a frame when the
drone is inside its horizontal and vertical field of view and within `max_range`, with probability
`p_detect`, after `acquire_time` of continuous view (the detector's confirmation delay), under one
detector track id per continuous view. The reported angles are the true ones plus Gaussian noise of
exactly the stated 1-sigmas, so a consistent tracker's errors match its covariance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import angles, wrap
from .tracker import Sighting

RLC823A_HFOV = math.radians(87.0)  # the RLC-823A's widest horizontal field of view (docs/ptz.md)
RLC823A_VFOV = math.radians(49.0)  # at 16:9
FRAME_WIDTH = 640  # [px] the detector's frames
CENTROID_SIGMA_PX = 0.7  # [px] conservative beside what the detector's rays state (its centroid_sigma, 0.09 px)
CALIBRATED_PAN_SIGMA = math.radians(0.45)  # docs/ptz.md: a calibrated driver's pan 1-sigma 144 deg from zero


def focal_px(hfov: float = RLC823A_HFOV, width: int = FRAME_WIDTH) -> float:
    return 0.5 * width / math.tan(0.5 * hfov)


def detector_sigmas(pan_sigma: float = CALIBRATED_PAN_SIGMA) -> tuple[float, float]:
    """(bearing, elevation) 1-sigma [rad] as the detector states them: centroid, and the pan's own."""
    centroid = CENTROID_SIGMA_PX / focal_px()
    return math.hypot(centroid, pan_sigma), centroid


@dataclass(frozen=True)
class SweepCamera:
    camera_id: str
    position: tuple[float, float, float]  # [m]
    psi0: float  # [rad] sweep centre (or the fixed heading when half_sweep = 0)
    half_sweep: float = 0.0  # [rad]
    period: float = 1.0  # [s]
    epoch: float = 0.0  # [s]
    hfov: float = RLC823A_HFOV
    vfov: float = RLC823A_VFOV
    max_range: float = 35.0  # [m]
    fps: float = 15.0
    phase: float = 0.0  # [s] time of its first frame

    def pan(self, t):
        tt = np.asarray(t) - self.epoch
        return self.psi0 + (2.0 * self.half_sweep / math.pi) * np.arcsin(np.sin(2.0 * math.pi * tt / self.period))

    def sees(self, t: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Whether the points (n, 3) at times t (n,) are inside this camera's view."""
        ang = angles(points, np.asarray(self.position))
        dist = np.linalg.norm(points - np.asarray(self.position), axis=1)
        return ((np.abs(wrap(ang[:, 0] - self.pan(t))) <= 0.5 * self.hfov) & (np.abs(ang[:, 1]) <= 0.5 * self.vfov)
                & (dist <= self.max_range))


@dataclass(frozen=True)
class Observed:
    sighting: Sighting
    truth: np.ndarray  # [m] the drone's true position at the sighting's time


def constant_velocity_truth(rng: np.random.Generator, start: np.ndarray, velocity: np.ndarray, duration: float,
                            q: float, dt: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """Times (n,) and states (n, 6) of the constant-velocity model with white acceleration of spectral
    density q [m^2/s^3], sampled exactly (the discrete noise of each step has the model's Q)."""
    from .kalman import process_noise, transition

    n = int(round(duration / dt)) + 1
    f, chol = transition(dt), np.linalg.cholesky(process_noise(dt, q)) if q > 0 else np.zeros((6, 6))
    states = np.empty((n, 6))
    states[0] = np.concatenate((start, velocity))
    noise = rng.standard_normal((n, 6)) @ chol.T
    for k in range(1, n):
        states[k] = f @ states[k - 1] + noise[k]
    return dt * np.arange(n), states


def observe(cameras: list[SweepCamera], times: np.ndarray, positions: np.ndarray, rng: np.random.Generator,
            plan_id: str, sigmas: tuple[float, float] | None = None, p_detect: float = 0.9,
            acquire_time: float = 1.0, track_gap: float = 0.5, t0: float = 0.0) -> list[Observed]:
    """Every camera's sightings of the drone flying `positions` (n, 3) at `times` (n,) [s], time order."""
    sb, se = sigmas or detector_sigmas()
    out: list[Observed] = []
    for cam in cameras:
        frames = np.arange(times[0] + cam.phase, times[-1], 1.0 / cam.fps)
        pts = np.stack([np.interp(frames, times, positions[:, i]) for i in range(3)], axis=1)
        seen = cam.sees(frames, pts)
        ang = angles(pts, np.asarray(cam.position))
        track, since, last = 0, -math.inf, -math.inf
        for k in np.flatnonzero(seen):
            t = frames[k]
            if t - last > track_gap:
                track, since = track + 1, t
            last = t
            if t - since < acquire_time or rng.random() > p_detect:
                continue
            b = float(wrap(ang[k, 0] + sb * rng.standard_normal()))
            e = float(ang[k, 1] + se * rng.standard_normal())
            out.append(Observed(Sighting(t0 + t, cam.camera_id, plan_id, b, e, sb, se, track), pts[k]))
    out.sort(key=lambda o: o.sighting.t)
    return out
