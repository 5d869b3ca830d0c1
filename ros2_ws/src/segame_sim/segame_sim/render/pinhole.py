"""Pinhole camera on a pan axis, in the map frame (REP 103: x east, y north, z up; yaw CCW from +x).

Camera frame as OpenCV's: x right, y down, z forward. A camera at `position` [m] with pan `yaw`
[rad] and `tilt` [rad, up positive] looks along (cos yaw cos tilt, sin yaw cos tilt, sin tilt).
The horizontal field of view and the image size fix the focal length: fx = (W / 2) / tan(hfov / 2),
square pixels, principal point at the image centre (a real camera's comes from its calibration).
Pixel (i, j) is centred at (u, v) = (i, j), as in OpenCV's drawing and calibration conventions.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

NEAR = 0.05  # [m] points closer than this in front of the lens are not imaged


@dataclass(frozen=True)
class PinholeCamera:
    width: int  # [px]
    height: int  # [px]
    hfov: float  # horizontal field of view [rad]
    position: tuple[float, float, float]  # [m], map frame
    yaw: float = 0.0  # pan [rad], map frame, CCW
    tilt: float = 0.0  # [rad], up positive

    @property
    def focal(self) -> float:
        """fx = fy [px]."""
        return 0.5 * self.width / math.tan(0.5 * self.hfov)

    @property
    def centre(self) -> tuple[float, float]:
        """Principal point (cx, cy) [px]: the middle of the pixel grid."""
        return 0.5 * (self.width - 1), 0.5 * (self.height - 1)

    def rotation(self) -> np.ndarray:
        """R whose rows are the camera's x (right), y (down), z (forward) axes in the map frame (read-only)."""
        return _rotation(self.yaw, self.tilt)

    def with_pose(self, yaw: float, tilt: float | None = None) -> PinholeCamera:
        return PinholeCamera(self.width, self.height, self.hfov, self.position, yaw,
                             self.tilt if tilt is None else tilt)

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """Map-frame points (..., 3) -> camera-frame points (..., 3) [m]."""
        return (np.asarray(points, dtype=float) - np.asarray(self.position)) @ self.rotation().T

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (..., 2) and depth (...) [m] of map-frame points; depth <= NEAR means not imaged."""
        c = self.to_camera(points)
        depth = c[..., 2]
        safe = np.where(depth > NEAR, depth, np.nan)
        cx, cy = self.centre
        uv = np.stack([cx + self.focal * c[..., 0] / safe, cy + self.focal * c[..., 1] / safe], axis=-1)
        return uv, depth

    def bearing_elevation(self, u: float, v: float) -> tuple[float, float]:
        """Map-frame bearing (CCW from +x) and elevation [rad] of the ray through pixel (u, v)."""
        cx, cy = self.centre
        ray = np.array([(u - cx) / self.focal, (v - cy) / self.focal, 1.0]) @ self.rotation()
        return math.atan2(ray[1], ray[0]), math.atan2(ray[2], math.hypot(ray[0], ray[1]))


@functools.lru_cache(maxsize=64)
def _rotation(yaw: float, tilt: float) -> np.ndarray:
    """One per pose: a frame projects every part of the scene through the same R."""
    cy, sy, ct, st = math.cos(yaw), math.sin(yaw), math.cos(tilt), math.sin(tilt)
    forward = np.array([cy * ct, sy * ct, st])
    right = np.array([sy, -cy, 0.0])
    down = np.cross(forward, right)
    r = np.stack([right, down, forward])
    r.flags.writeable = False
    return r
