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
