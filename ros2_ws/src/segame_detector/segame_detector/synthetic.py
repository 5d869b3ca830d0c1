"""A panning camera inside a sharp panorama, for the detector's stress tests and its benchmark.

The world is an equirectangular panorama (azimuth CCW from +x, elevation up) of sharp texture: blocks with
window grids below the horizon and a field of small dark dots everywhere (each dot a target-sized object that
stands out of its surroundings). A frame is the panorama seen by a pinhole camera at a pan, with an optional lens
distortion (OpenCV's model, undone with OpenCV's own undistortPoints, not the detector's code) and a mount that
vibrates in yaw and tilt. Its pan log can be given the wrong sign or an offset, as a misconfigured driver would.
Everything is drawn with numpy and OpenCV in milliseconds a frame, so tests can flood the detector cheaply.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import numpy as np

PANO_ELEVATION = math.radians(35.0)  # [rad] the panorama spans +- this


@dataclass(frozen=True)
class PanoramaClip:
    width: int = 640  # [px]
    height: int = 360
    hfov: float = math.radians(87.0)  # [rad]
    fps: float = 15.0
    duration: float = 2.0  # [s]
    yaw0: float = 1.5  # [rad] map frame (clear of the panorama's seam at azimuth 0)
    pan_rate: float = math.radians(5.0)  # [rad/s] the camera's true rate
    vibration: float = math.radians(0.03)  # [rad] 1-sigma per frame of the mount's yaw and tilt jitter
    distortion: tuple[float, ...] = (0.0,) * 5  # OpenCV (k1, k2, p1, p2, k3) of the lens
    dots: int = 20_000  # small dark objects on the panorama
    log_sign: float = 1.0  # the pan log's rate over the true one (-1: the wrong sign)
    log_offset: float = 0.0  # [s] the pan log's clock minus the frames' (a wrong --video-start)
    noise: float = 2.0  # [grey levels] sensor noise, 1-sigma
    seed: int = 0

    @property
    def focal(self) -> float:
        return 0.5 * self.width / math.tan(0.5 * self.hfov)

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.focal, 0.0, 0.5 * (self.width - 1)], [0.0, self.focal, 0.5 * (self.height - 1)],
                         [0.0, 0.0, 1.0]])

    def true_yaw(self, t: float) -> float:
        return self.yaw0 + self.pan_rate * t

    def logged_yaw(self, t: float) -> float:
        """The pan log's reading at t on its own clock."""
        return self.yaw0 + self.log_sign * self.pan_rate * (t - self.log_offset)


@dataclass(frozen=True)
class PanoramaFrame:
    index: int
    time: float  # [s] capture time (the frames' clock)
    image: np.ndarray  # (H, W, 3) uint8 BGR
    yaw: float  # [rad] the camera's true pan, vibration included


def panorama(clip: PanoramaClip) -> np.ndarray:
    """The world's grey levels, float32, at twice the camera's angular resolution."""
    rng = np.random.default_rng([clip.seed, 7])
    per_rad = 2.0 * clip.focal
    w, h = int(2 * math.pi * per_rad), int(2 * PANO_ELEVATION * per_rad)
    pano = np.full((h, w), 170.0, np.float32)
    horizon = h // 2
    pano[horizon:] = 110.0
    for _ in range(140):  # blocks with window grids, standing on the horizon
        bw, bh = int(rng.integers(40, 260)), int(rng.integers(30, 200))
        x = int(rng.integers(0, w - bw))
        top = horizon - bh
        pano[top:horizon + 20, x:x + bw] = float(rng.uniform(60, 140))
        step = int(rng.integers(8, 16))
        pano[top + 4:horizon - 4:step, x + 3:x + bw - 3] = float(rng.uniform(20, 230))
        pano[top + 4:horizon - 4, x + 3:x + bw - 3:step] = float(rng.uniform(20, 230))
    ys, xs = rng.integers(4, h - 8, clip.dots), rng.integers(0, w - 8, clip.dots)
    sizes = rng.integers(4, 9, clip.dots)  # 2-4.5 px in the camera
    for y, x, s in zip(ys, xs, sizes, strict=True):
        pano[y:y + s, x:x + s] = 25.0
    # a camera pixel integrates the light over its area: sampled without this, a dot's grey levels would swing with
    # its sub-pixel phase as the camera turns (aliasing no lens shows)
    return cv2.GaussianBlur(pano, (0, 0), 1.0)


def frames(clip: PanoramaClip) -> Iterator[PanoramaFrame]:
    """The clip's frames, each with the camera's true pan."""
    rng = np.random.default_rng([clip.seed, 8])
    pano = panorama(clip)
    per_rad = pano.shape[1] / (2 * math.pi)
    uu, vv = np.meshgrid(np.arange(clip.width, dtype=np.float64), np.arange(clip.height, dtype=np.float64))
    pixels = np.column_stack([uu.ravel(), vv.ravel()]).reshape(-1, 1, 2)
    ideal = cv2.undistortPoints(pixels, clip.matrix, np.asarray(clip.distortion, np.float64)).reshape(-1, 2)
    rays = np.column_stack([ideal, np.ones(len(ideal))])  # camera frame: x right, y down, z forward
    for k in range(int(round(clip.duration * clip.fps))):
        t = k / clip.fps
        yaw = clip.true_yaw(t) + rng.normal(0.0, clip.vibration)
        tilt = rng.normal(0.0, clip.vibration)
        world = rays @ _camera_axes(yaw, tilt)  # rows of the axes: camera -> map
        azimuth = np.arctan2(world[:, 1], world[:, 0])
        elevation = np.arctan2(world[:, 2], np.hypot(world[:, 0], world[:, 1]))
        map_x = (np.mod(azimuth, 2 * math.pi) * per_rad).astype(np.float32).reshape(clip.height, clip.width)
        map_y = ((PANO_ELEVATION - elevation) * per_rad).astype(np.float32).reshape(clip.height, clip.width)
        grey = cv2.remap(pano, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        grey += rng.normal(0.0, clip.noise, grey.shape).astype(np.float32)
        image = cv2.cvtColor(np.clip(grey, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
        yield PanoramaFrame(k, t, image, yaw)


def _camera_axes(yaw: float, tilt: float) -> np.ndarray:
    """Rows: the camera's right, down and forward axes in the map frame (z up), looking along yaw at tilt."""
    forward = np.array([math.cos(yaw) * math.cos(tilt), math.sin(yaw) * math.cos(tilt), math.sin(tilt)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    down = np.cross(forward, right)
    return np.stack([right, down, forward])
