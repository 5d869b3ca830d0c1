"""Ego-motion of a panning camera between two frames: the rotation homography of the known pan,
refined by image registration where the image has texture.

The pan from PtzState is good to a fraction of a degree in its increments but not exactly at the frame's
capture instant (stream latency, interpolation). A camera on a fixed mount only rotates, so the scene
moves by H = K R(yaw1) R(yaw0)^T K^-1 whatever its depth; one unknown remains, the yaw increment. It
is refined by trying increments around the reported one on a quarter-resolution gradient image, over
the pixels with texture (edges of buildings, trees, horizon), and keeping the best (a parabola through
the three lowest costs). Where too little of the image has texture (open sky), the reported increment
stands: registration on featureless sky is what goes wrong by pixels.

Measured on rendered clips whose pan is exact (tests' PASS scene, 640x360, H.264): the refined
increment is off by 0.18 deg RMS (0.40 max), about a pixel, so the detector leaves it off by default
(DetectorConfig.use_registration) and trusts PtzState's increments; it is there for a camera whose pan
readback is coarse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .intrinsics import CameraGeometry

MAP_STEP = 16  # [px] a lens's warp is computed on a grid this coarse and interpolated: it is smooth


class Warp:
    """Previous frame -> this one, for the background model: a homography (a pinhole camera) or, for a lens with
    distortion, the pixel maps of the whole chain (undistort, rotate, distort again), computed once per frame on a
    coarse grid. Warping by the homography alone would leave every edge off by the distortion's change across the
    pan, and each such edge becomes work for the proposal stage."""

    def __init__(self, homography: np.ndarray | None = None, maps: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self.homography, self.maps = homography, maps

    @classmethod
    def between(cls, geometry: CameraGeometry, yaw_from: float, yaw_to: float) -> Warp:
        if not any(geometry.distortion):
            return cls(homography=geometry.homography(yaw_from, yaw_to))
        return cls(maps=_lens_maps(geometry, yaw_from, yaw_to))

    def apply(self, image: np.ndarray, interpolation: int, border: int, value: float = 0.0) -> np.ndarray:
        h, w = image.shape
        if self.maps is not None:
            return cv2.remap(image, *self.maps, interpolation, borderMode=border, borderValue=value)
        return cv2.warpPerspective(image, self.homography, (w, h), flags=interpolation, borderMode=border,
                                   borderValue=value)


_GRIDS: dict = {}


def _grid(geometry: CameraGeometry) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """Once per geometry: the undistorted rays (camera frame) through an even grid of pixels from corner to
    corner, about MAP_STEP apart, and each pixel's place on that grid (to interpolate the grid's maps with)."""
    if geometry not in _GRIDS:
        nu = -(-(geometry.width - 1) // MAP_STEP) + 1
        nv = -(-(geometry.height - 1) // MAP_STEP) + 1
        uu, vv = np.meshgrid(np.linspace(0, geometry.width - 1, nu), np.linspace(0, geometry.height - 1, nv))
        xy = geometry.normalised(np.column_stack([uu.ravel(), vv.ravel()]))
        gu = np.arange(geometry.width, dtype=np.float32) * np.float32((nu - 1) / (geometry.width - 1))
        gv = np.arange(geometry.height, dtype=np.float32) * np.float32((nv - 1) / (geometry.height - 1))
        places = (np.broadcast_to(gu, (geometry.height, geometry.width)).copy(),
                  np.broadcast_to(gv[:, None], (geometry.height, geometry.width)).copy())
        _GRIDS.clear()  # one camera per detector: keep the newest only
        _GRIDS[geometry] = (np.column_stack([xy, np.ones(len(xy))]).reshape(nv, nu, 3), places)
    return _GRIDS[geometry]


def _lens_maps(geometry: CameraGeometry, yaw_from: float, yaw_to: float) -> tuple[np.ndarray, np.ndarray]:
    """For every pixel of the frame at `yaw_to`, where the same direction was in the frame at `yaw_from`."""
    rays, places = _grid(geometry)
    turn = geometry.rotation(yaw_from) @ geometry.rotation(yaw_to).T  # camera(to) -> camera(from)
    back = rays.reshape(-1, 3) @ turn.T
    back = back[:, :2] / np.maximum(back[:, 2:], 1e-9)
    src = geometry.distorted(back).reshape(*rays.shape[:2], 2).astype(np.float32)
    return tuple(cv2.remap(src[..., k], *places, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE) for k in (0, 1))


REFINE_SCALE = 4  # registration runs at 1/4 resolution
MIN_TEXTURE_FRACTION = 0.01  # [-] of the small image's pixels with a usable gradient
TEXTURE_GRADIENT = 12.0  # [grey levels per small px] what counts as texture (and the top 10 % of gradients)
MARGIN = 3  # [small px] left out at the image border


@dataclass(frozen=True)
class RefineConfig:
    search: float = math.radians(0.6)  # [rad] +- around the reported yaw increment
    steps: int = 13  # candidate increments across the search window


def _gradient(img: np.ndarray) -> np.ndarray:
    gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3)
    return cv2.magnitude(gx, gy)


class YawRefiner:
    """Registers each frame to the previous one in the yaw increment only (one degree of freedom)."""

    def __init__(self, geometry: CameraGeometry, config: RefineConfig = RefineConfig()) -> None:
        self.config = config
        self._geometry = geometry
        self._small = geometry.scaled_to(geometry.width // REFINE_SCALE, geometry.height // REFINE_SCALE)
        self._previous: np.ndarray | None = None

    def reset(self) -> None:
        self._previous = None

    def refine(self, gray: np.ndarray, yaw_prev: float, yaw_cur: float) -> tuple[float, bool]:
        """The current frame's yaw [rad] consistent with the previous frame, and whether the image
        decided it (False: too little texture, the reported yaw is kept)."""
        small = cv2.resize(gray, (self._small.width, self._small.height), interpolation=cv2.INTER_AREA)
        grad = _gradient(small)
        previous, self._previous = self._previous, grad
        if previous is None:
            return yaw_cur, False
        mask = grad > max(TEXTURE_GRADIENT, float(np.percentile(grad, 90)))
        m = MARGIN
        mask[:m], mask[-m:], mask[:, :m], mask[:, -m:] = False, False, False, False  # Sobel's border and the pan's
        if np.count_nonzero(mask) < MIN_TEXTURE_FRACTION * mask.size:
            return yaw_cur, False
        c = self.config
        offsets = np.linspace(-c.search, c.search, c.steps)
        size = (self._small.width, self._small.height)
        warped = [cv2.warpPerspective(previous, self._small.homography(yaw_prev, yaw_cur + d), size,
                                      flags=cv2.INTER_LINEAR, borderValue=np.nan) for d in offsets]
        for w in warped:
            mask &= np.isfinite(w)  # one set of pixels for every candidate, or the border decides
        if np.count_nonzero(mask) < MIN_TEXTURE_FRACTION * mask.size:
            return yaw_cur, False
        costs = np.array([float(np.mean(np.abs(w[mask] - grad[mask]))) for w in warped])
        k = int(np.argmin(costs))
        if k in (0, len(offsets) - 1):
            return yaw_cur, False  # the minimum is at the window's edge: no trustworthy answer
        a, b, cc = costs[k - 1], costs[k], costs[k + 1]
        denom = a - 2 * b + cc
        frac = 0.5 * (a - cc) / denom if denom > 0 else 0.0
        step = offsets[1] - offsets[0]
        return yaw_cur + offsets[k] + frac * step, True
