"""A camera's intrinsics file and the ray geometry the detector measures bearings with.

The file (YAML; one schema, `IntrinsicsFile`; fields in docs/detector.md):

    width: 1280                 # [px] image size the numbers below belong to
    height: 720
    hfov_by_zoom: [1.5184]      # horizontal field of view [rad] at each zoom level (index = level)
    principal_point: [639.5, 359.5]   # optional (cx, cy) [px]; default the middle of the pixel grid
    distortion: [0, 0, 0, 0, 0] # optional OpenCV (k1, k2, p1, p2, k3); default none
    tilt: 0.0                   # optional optical-axis elevation [rad], up positive

Pixel (i, j) is centred at (u, v) = (i, j) (OpenCV's convention). Camera frame as OpenCV's: x right,
y down, z forward. A camera with map-frame pan `yaw` [rad, CCW from +x, REP 103] and `tilt` looks along
(cos yaw cos tilt, sin yaw cos tilt, sin tilt). A stream at another resolution (a sub stream, or a
camera that changed it) is the same optics: the focal length and principal point scale with the width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator
from segame_common.bounded_load import load_yaml, read_bounded
from segame_common.validation import validate

MAX_INTRINSICS_BYTES = 64 * 1024
Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]


class IntrinsicsFile(BaseModel):
    model_config = ConfigDict(extra="forbid")

    width: Annotated[int, Field(strict=True, ge=16, le=8192)]
    height: Annotated[int, Field(strict=True, ge=16, le=8192)]
    hfov_by_zoom: Annotated[list[Annotated[float, Field(strict=True, gt=0.01, lt=3.0)]],
                            Field(min_length=1, max_length=64)]
    principal_point: tuple[Finite, Finite] | None = None
    distortion: Annotated[list[Annotated[float, Field(strict=True, ge=-10.0, le=10.0)]],
                          Field(min_length=5, max_length=5)] = [0.0] * 5
    tilt: Annotated[float, Field(strict=True, ge=-1.5, le=1.5)] = 0.0

    @field_validator("principal_point")
    @classmethod
    def _on_the_sensor(cls, value: tuple[float, float] | None, info: ValidationInfo) -> tuple[float, float] | None:
        """An optical axis off the image by more than its own size is a typing error, not a lens."""
        width, height = info.data.get("width"), info.data.get("height")
        if value is not None and width and height:
            if not (-width <= value[0] <= 2 * width and -height <= value[1] <= 2 * height):
                raise ValueError(f"({value[0]:g}, {value[1]:g}) px is not within one image size of the "
                                 f"{width}x{height} image")
        return value


def load_intrinsics(path: str | Path) -> IntrinsicsFile:
    """The intrinsics file; LoadError or SchemaError (one line naming the field) otherwise."""
    raw = read_bounded(path, "intrinsics", MAX_INTRINSICS_BYTES)
    return validate(IntrinsicsFile, load_yaml(raw, "intrinsics", MAX_INTRINSICS_BYTES), "intrinsics")


@dataclass(frozen=True)
class CameraGeometry:
    """Pinhole model of one stream of one camera at one zoom level."""

    width: int  # [px]
    height: int  # [px]
    focal: float  # fx = fy [px]
    cx: float  # [px]
    cy: float  # [px]
    tilt: float = 0.0  # [rad]
    distortion: tuple[float, ...] = (0.0,) * 5

    @classmethod
    def from_file(cls, spec: IntrinsicsFile, zoom: int = 0) -> CameraGeometry:
        if not 0 <= zoom < len(spec.hfov_by_zoom):
            raise ValueError(f"zoom: level {zoom} is not in the intrinsics file (0..{len(spec.hfov_by_zoom) - 1})")
        cx, cy = spec.principal_point or (0.5 * (spec.width - 1), 0.5 * (spec.height - 1))
        focal = 0.5 * spec.width / math.tan(0.5 * spec.hfov_by_zoom[zoom])
        return cls(spec.width, spec.height, focal, cx, cy, spec.tilt, tuple(spec.distortion))

    def scaled_to(self, width: int, height: int) -> CameraGeometry:
        """The same optics at another stream resolution."""
        if (width, height) == (self.width, self.height):
            return self
        s = width / self.width
        return CameraGeometry(width, height, self.focal * s, (self.cx + 0.5) * s - 0.5,
                              (self.cy + 0.5) * (height / self.height) - 0.5, self.tilt, self.distortion)

    @property
    def view(self) -> float:
        """[rad^2] horizontal times vertical field of view (the pinhole's, lens distortion aside)."""
        return 4.0 * math.atan(0.5 * self.width / self.focal) * math.atan(0.5 * self.height / self.focal)

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.focal, 0.0, self.cx], [0.0, self.focal, self.cy], [0.0, 0.0, 1.0]])

    def rotation(self, yaw: float) -> np.ndarray:
        """Rows: the camera's x (right), y (down), z (forward) axes in the map frame."""
        cy, sy, ct, st = math.cos(yaw), math.sin(yaw), math.cos(self.tilt), math.sin(self.tilt)
        forward = np.array([cy * ct, sy * ct, st])
        right = np.array([sy, -cy, 0.0])
        return np.stack([right, np.cross(forward, right), forward])

    def homography(self, yaw_from: float, yaw_to: float) -> np.ndarray:
        """Pixel in the frame taken at pan `yaw_from` -> pixel of the same direction at `yaw_to`: K R1 R0^T K^-1."""
        k = self.matrix
        return k @ self.rotation(yaw_to) @ self.rotation(yaw_from).T @ np.linalg.inv(k)

    def normalised(self, uv: np.ndarray) -> np.ndarray:
        """Pixels (n, 2) -> ideal normalised image coordinates (n, 2), lens distortion removed."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        if any(self.distortion):
            pts = cv2.undistortPoints(uv.reshape(-1, 1, 2), self.matrix, np.asarray(self.distortion))
            return pts.reshape(-1, 2)
        return np.column_stack([(uv[:, 0] - self.cx) / self.focal, (uv[:, 1] - self.cy) / self.focal])

    def distorted(self, xy: np.ndarray) -> np.ndarray:
        """Ideal normalised image coordinates (n, 2) -> pixels (n, 2), through the lens distortion."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        if len(self.distortion) > 5:  # the rational or thin-prism models: OpenCV's own
            points = np.column_stack([xy, np.ones(len(xy))])
            uv, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), self.matrix, np.asarray(self.distortion))
            return uv.reshape(-1, 2)
        # OpenCV's (k1, k2, p1, p2, k3) model written out: cv2.projectPoints also works out its Jacobians, 15 times
        # the cost on the warp's grid of a few thousand nodes, every frame
        k1, k2, p1, p2, k3 = (tuple(self.distortion) + (0.0,) * 5)[:5]
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        return np.column_stack([xd * self.focal + self.cx, yd * self.focal + self.cy])

    def pixels(self, bearing: np.ndarray, elevation: np.ndarray, yaw: float) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (n, 2) of map-frame directions (bearing_elevation's inverse, through the lens) and whether each
        is in front of the camera (n,)."""
        b, e = np.asarray(bearing, np.float64), np.asarray(elevation, np.float64)
        rays = np.column_stack([np.cos(e) * np.cos(b), np.cos(e) * np.sin(b), np.sin(e)]) @ self.rotation(yaw).T
        ahead = rays[:, 2] > 1e-6
        xy = rays[:, :2] / np.where(ahead, rays[:, 2], 1.0)[:, None]
        if any(self.distortion):
            return self.distorted(xy), ahead
        return xy * self.focal + np.array([self.cx, self.cy]), ahead

    def bearing_elevation(self, uv: np.ndarray, yaw: float) -> tuple[np.ndarray, np.ndarray]:
        """Map-frame bearing (CCW from +x) and elevation [rad] of the rays through pixels (n, 2)."""
        xy = self.normalised(uv)
        rays = np.column_stack([xy, np.ones(len(xy))]) @ self.rotation(yaw)
        return np.arctan2(rays[:, 1], rays[:, 0]), np.arctan2(rays[:, 2], np.hypot(rays[:, 0], rays[:, 1]))
