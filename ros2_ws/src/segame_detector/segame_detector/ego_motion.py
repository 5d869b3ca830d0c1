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

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from .intrinsics import CameraGeometry

MAP_STEP = 16  # [px] the warp is computed on a grid this coarse and interpolated: it is smooth
ALIGN_SCALE = 4  # the residual alignment runs at 1/4 resolution


class Warp:
    """Previous frame -> this one, for the background model: for every pixel of this frame, where the same direction
    was in the previous one, through the lens (undistort, rotate, distort again). The rotation is applied to the rays
    of a coarse grid of pixels (undistorted once per geometry) and the grid's source positions are interpolated to
    every pixel (cv2.resize), so distortion costs the same as none: two resizes a frame, never a step per pixel or per
    proposal. Warping by the homography alone would leave every edge off by the distortion's change across the pan,
    and each such edge becomes work for the proposal stage. `Warp(homography=H)` is the pinhole warp by H itself."""

    def __init__(self, homography: np.ndarray | None = None, maps: np.ndarray | None = None,
                 geometry: CameraGeometry | None = None, turn: np.ndarray | None = None) -> None:
        self.homography, self._maps, self.geometry, self.turn = homography, maps, geometry, turn
        self._nodes: np.ndarray | None = None
        self._shrunk: dict[int, np.ndarray] = {}  # scale -> small_maps(scale)

    @classmethod
    def between(cls, geometry: CameraGeometry, yaw_from: float, yaw_to: float) -> Warp:
        """The warp of a pure rotation from pan yaw_from to yaw_to [rad]."""
        return cls(geometry=geometry, turn=geometry.rotation(yaw_from) @ geometry.rotation(yaw_to).T)

    def corrected(self, rotation: np.ndarray) -> Warp:
        """The same warp after a small rotation of this frame's camera (camera frame): the residual alignment."""
        return Warp(geometry=self.geometry, turn=self.turn @ rotation)

    @property
    def maps(self) -> np.ndarray | None:
        """(H, W, 2) float32: each pixel's source position in the previous frame [px] (cv2.remap's map)."""
        if self._maps is None and self.turn is not None:
            self._maps = _expand(self._sources(), self.geometry, 1)
        return self._maps

    def small_maps(self, scale: int) -> np.ndarray:
        """The map of the image shrunk `scale` times (cv2.INTER_AREA's pixel centres), in its own pixels."""
        if scale not in self._shrunk:
            self._shrunk[scale] = _expand(self._sources(), self.geometry, scale)
        return self._shrunk[scale]

    def _sources(self) -> np.ndarray:
        if self._nodes is None:
            self._nodes = _node_sources(self.geometry, self.turn)
        return self._nodes

    def apply(self, image: np.ndarray, interpolation: int, border: int, value: float = 0.0) -> np.ndarray:
        h, w = image.shape
        if self.maps is not None:
            return cv2.remap(image, self.maps, None, interpolation, borderMode=border, borderValue=value)
        return cv2.warpPerspective(image, self.homography, (w, h), flags=interpolation, borderMode=border,
                                   borderValue=value)

    def apply_shrunk(self, image: np.ndarray, scale: int, interpolation: int, border: int,
                     value: float = 0.0) -> np.ndarray:
        """The same warp on an image shrunk `scale` times (cv2.INTER_AREA's pixel centres: full pixel x is shrunk
        pixel (x + 0.5) / scale - 0.5)."""
        if scale == 1:
            return self.apply(image, interpolation, border, value)
        if self.turn is not None:
            return cv2.remap(image, self.small_maps(scale), None, interpolation, borderMode=border, borderValue=value)
        h, w = image.shape[:2]
        shrink = np.array([[1.0 / scale, 0.0, 0.5 / scale - 0.5], [0.0, 1.0 / scale, 0.5 / scale - 0.5], [0, 0, 1]])
        homography = shrink @ self.homography @ np.linalg.inv(shrink)
        return cv2.warpPerspective(image, homography, (w, h), flags=interpolation, borderMode=border,
                                   borderValue=value)


_GRIDS: dict = {}


def _nodes(geometry: CameraGeometry) -> np.ndarray:
    """Once per geometry: the undistorted rays (camera frame) through the grid's nodes. Node (j, i) sits at pixel
    ((i - 0.5) MAP_STEP - 0.5, (j - 0.5) MAP_STEP - 0.5), one node outside the image on each side, so that
    cv2.resize's bilinear interpolation of the nodes to MAP_STEP times their number, cropped by MAP_STEP, puts every
    pixel between four nodes (none is extrapolated)."""
    if geometry not in _GRIDS:
        nu, nv = -(-geometry.width // MAP_STEP) + 2, -(-geometry.height // MAP_STEP) + 2
        uu, vv = np.meshgrid((np.arange(nu) - 0.5) * MAP_STEP - 0.5, (np.arange(nv) - 0.5) * MAP_STEP - 0.5)
        xy = geometry.normalised(np.column_stack([uu.ravel(), vv.ravel()]))
        _GRIDS.clear()  # one camera per detector: keep the newest only
        _GRIDS[geometry] = np.column_stack([xy, np.ones(len(xy))]).reshape(nv, nu, 3)
    return _GRIDS[geometry]


def _node_sources(geometry: CameraGeometry, turn: np.ndarray) -> np.ndarray:
    """(nv, nu, 2) float32: where each node's direction was in the previous frame [px]."""
    rays = _nodes(geometry)
    back = rays.reshape(-1, 3) @ turn.T
    back = back[:, :2] / np.maximum(back[:, 2:], 1e-9)
    if any(geometry.distortion):
        src = geometry.distorted(back)
    else:
        src = back * geometry.focal + np.array([geometry.cx, geometry.cy])
    return src.reshape(*rays.shape[:2], 2).astype(np.float32)


def _expand(nodes: np.ndarray, geometry: CameraGeometry, scale: int) -> np.ndarray:
    """(h, w, 2) float32: every pixel's source position, bilinear between the nodes, for the image shrunk `scale`
    times. cv2.resize to `step` times the nodes puts node i at pixel (i + 0.5) step - 0.5, so the image's pixel x
    is the resized one's x + step (a view: cv2.remap takes it as it is)."""
    step = MAP_STEP // scale
    w, h = geometry.width // scale, geometry.height // scale
    nv, nu = nodes.shape[:2]
    values = nodes if scale == 1 else (nodes + np.float32(0.5)) / np.float32(scale) - np.float32(0.5)
    full = cv2.resize(values, (nu * step, nv * step), interpolation=cv2.INTER_LINEAR)
    return full[step:step + h, step:step + w]


@dataclass(frozen=True)
class AlignConfig:
    """The residual alignment of the warp to the frame (PanningBackground): a pan reading is never exact (count
    quantisation, latency jitter, a vibrating mount), and every edge the warp misplaces moves against the model."""

    enabled: bool = True
    max_residual: float = math.radians(0.4)  # [rad] largest correction believed (a reading off by more is a fault)
    min_response: float = 0.08  # [-] phase correlation peak below which the frame has too little texture to align
    min_texture: float = 4.0  # [grey levels^2 per small px^2] mean squared gradient of the small frame, at least
    iterations: int = 2  # Lucas-Kanade steps after the phase correlation, for the sub-pixel part


def residual_alignment(model_small: np.ndarray, frame_small: np.ndarray, warp: Warp,
                       config: AlignConfig, exclude: np.ndarray | None = None) -> tuple[Warp, float]:
    """The warp corrected by the small rotation that best registers the model to this frame, and the correction's
    size [px of the frame] (0: none believed). The shift is found on the images shrunk ALIGN_SCALE times: phase
    correlation for the whole pixels, then Lucas-Kanade steps for the fraction (OpenCV's phase correlation alone is
    biased by a tenth of a pixel); a shift at the principal point is then turned into the rotation that moves that
    pixel so, which is exact at the centre and right to first order elsewhere. `exclude` (n, 4): boxes (x0, y0, x1,
    y1) [px of the frame] of targets that are not background (the drone the detector reports): the frame there is
    taken as the warped model, so that they pull the shift nowhere. A 14 px drone hovering before a plain wall drew
    corrections of up to 4 px on a camera standing still, in a quarter of its frames; without it, none."""
    g = warp.geometry
    if warp.turn is None:
        return warp, 0.0
    warped = cv2.remap(model_small, warp.small_maps(ALIGN_SCALE), None, cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_REPLICATE)
    if exclude is not None and len(exclude):
        frame_small = frame_small.copy()
        h, w = frame_small.shape
        for x0, y0, x1, y1 in np.asarray(exclude, float):
            c0, r0 = max(int(x0 // ALIGN_SCALE), 0), max(int(y0 // ALIGN_SCALE), 0)
            c1, r1 = min(int(-(-x1 // ALIGN_SCALE)), w), min(int(-(-y1 // ALIGN_SCALE)), h)
            frame_small[r0:r1, c0:c1] = warped[r0:r1, c0:c1]
    (dx, dy), response = cv2.phaseCorrelate(warped, frame_small, _hanning(frame_small.shape))
    if not response >= config.min_response:
        return warp, 0.0
    gx = cv2.Sobel(frame_small, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
    gy = cv2.Sobel(frame_small, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
    m = 2  # Sobel's border and the warp's replicated edge
    gx, gy = gx[m:-m, m:-m], gy[m:-m, m:-m]
    a, b, c = float(np.mean(gx * gx)), float(np.mean(gx * gy)), float(np.mean(gy * gy))
    det = a * c - b * b
    if min(a, c) < config.min_texture or det <= 0.1 * a * c:
        return warp, 0.0  # too little texture, or texture along one direction only (the horizon): no 2-D shift
    h, w = frame_small.shape
    for _ in range(config.iterations):
        moved = cv2.warpAffine(warped, np.float32([[1, 0, dx], [0, 1, dy]]), (w, h), flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_REPLICATE)[m:-m, m:-m]
        it = moved - frame_small[m:-m, m:-m]  # moved(x) ~ frame(x) + grad . (d_true - d)
        ex, ey = float(np.mean(gx * it)), float(np.mean(gy * it))
        dx += (c * ex - b * ey) / det
        dy += (a * ey - b * ex) / det
    shift = math.hypot(dx, dy) * ALIGN_SCALE
    if not shift <= g.focal * math.tan(config.max_residual):
        return warp, 0.0
    return warp.corrected(_rotation_moving_centre(g, dx * ALIGN_SCALE, dy * ALIGN_SCALE)), shift


def _rotation_moving_centre(g: CameraGeometry, dx: float, dy: float) -> np.ndarray:
    """The rotation (camera frame) that turns the principal ray into the ray of the pixel (cx - dx, cy - dy): the
    frame shows at pixel p what the nominal warp puts at p - d."""
    a = np.array([-dx / g.focal, -dy / g.focal, 1.0])
    a /= np.linalg.norm(a)
    axis = np.cross(np.array([0.0, 0.0, 1.0]), a)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:
        return np.eye(3)
    rot, _ = cv2.Rodrigues(axis / s * math.asin(min(s, 1.0)))
    return rot


@functools.lru_cache(maxsize=4)
def _hanning(shape: tuple[int, int]) -> np.ndarray:
    return cv2.createHanningWindow(shape[::-1], cv2.CV_32F)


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
