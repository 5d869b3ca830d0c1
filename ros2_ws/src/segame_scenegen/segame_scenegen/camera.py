"""Pinhole camera that pans (yaw about the map's z axis) at a fixed tilt, with OpenCV lens distortion.

Frames: map x, y horizontal, z up; yaw psi counter-clockwise from +x. Camera frame as OpenCV's: z along
the optical axis, x to the right of the image, y down it. Pixel centres are at integer (u, v).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Camera:
    width: int
    height: int
    focal_px: float  # [px] f = (width / 2) / tan(hfov / 2), the undistorted pinhole's
    cx: float  # [px]
    cy: float  # [px]
    tilt: float  # [rad] optical axis above the horizontal
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)  # k1 k2 p1 p2 k3

    @staticmethod
    def from_hfov(width: int, height: int, hfov: float, tilt: float = 0.0,
                  principal_offset: tuple[float, float] = (0.0, 0.0),
                  distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)) -> Camera:
        focal = 0.5 * width / math.tan(0.5 * hfov)
        return Camera(width, height, focal, 0.5 * (width - 1) + principal_offset[0],
                      0.5 * (height - 1) + principal_offset[1], tilt, tuple(float(d) for d in distortion))

    def axes(self, yaw: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Map-frame unit vectors of the image's right, down and forward (optical axis) directions."""
        ct, st, cp, sp = math.cos(self.tilt), math.sin(self.tilt), math.cos(yaw), math.sin(yaw)
        forward = np.array([ct * cp, ct * sp, st])
        right = np.array([sp, -cp, 0.0])
        down = np.array([st * cp, st * sp, -ct])
        return right, down, forward

    def distort(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """OpenCV's model on normalised image coordinates (x = X/Z, y = Y/Z)."""
        k1, k2, p1, p2, k3 = self.distortion
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        return xd, yd

    def undistort(self, xd: np.ndarray, yd: np.ndarray, iterations: int = 30) -> tuple[np.ndarray, np.ndarray]:
        """Inverse of distort by fixed-point iteration (converges for the mild barrel lenses drawn here)."""
        x, y = xd.copy(), yd.copy()
        if not any(self.distortion):
            return x, y
        for _ in range(iterations):
            xe, ye = self.distort(x, y)
            x = x + (xd - xe)
            y = y + (yd - ye)
        return x, y

    def project(self, points: np.ndarray, yaw: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixels (u, v) of map-frame points relative to the camera centre, and their depth along the axis."""
        right, down, forward = self.axes(yaw)
        p = np.atleast_2d(points)
        z = p @ forward
        zs = np.where(z > 1e-6, z, 1e-6)
        xd, yd = self.distort((p @ right) / zs, (p @ down) / zs)
        return self.cx + self.focal_px * xd, self.cy + self.focal_px * yd, z

    def pixel_directions(self) -> tuple[np.ndarray, np.ndarray]:
        """Azimuth (relative to the yaw; + is left, counter-clockwise) and elevation of every pixel's ray."""
        u, v = np.meshgrid(np.arange(self.width, dtype=np.float64), np.arange(self.height, dtype=np.float64))
        x, y = self.undistort((u - self.cx) / self.focal_px, (v - self.cy) / self.focal_px)
        right, down, forward = self.axes(0.0)
        wx = x * right[0] + y * down[0] + forward[0]
        wy = x * right[1] + y * down[1] + forward[1]
        wz = x * right[2] + y * down[2] + forward[2]
        return np.arctan2(wy, wx), np.arctan2(wz, np.hypot(wx, wy))
