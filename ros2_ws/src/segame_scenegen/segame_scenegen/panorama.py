"""The scene beyond the drone: three textured layers on a sphere around the camera, sampled per pixel ray.

Each layer is an equirectangular texture over the azimuths the sweep can see: column X = (az_hi - az) * s,
row Y = (el_hi - el) * s, s texels per radian. Because the camera only yaws, a pixel's elevation never changes
and its azimuth is the yaw plus a fixed offset, so a frame is three cv2.remap calls with maps shifted by the
yaw (per row under a rolling shutter). Layers: the sky with drifting fractal clouds; the far layer (ground,
a distant ridge, buildings with window grids) with an alpha and a range per texel; the trees, whose texels
sway with the wind, also with alpha and range. The ranges let nearer things hide the drone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .camera import Camera
from .params import Building, ClipParams, Tree

FAR = 1.0e4  # [m] range of the sky and the ridge


def fractal(shape: tuple[int, int], rng: np.random.Generator, cell: float, octaves: int = 5,
            persistence: float = 0.55) -> np.ndarray:
    """Zero-mean, unit-std fractal noise whose coarsest features are about `cell` texels across."""
    h, w = shape
    out = np.zeros(shape, np.float32)
    amp = 1.0
    for _ in range(octaves):
        gh, gw = max(2, int(h / cell) + 2), max(2, int(w / cell) + 2)
        grid = rng.standard_normal((gh, gw)).astype(np.float32)
        out += amp * cv2.resize(grid, (w, h), interpolation=cv2.INTER_CUBIC)
        amp *= persistence
        cell /= 2.0
        if cell < 1.5:
            break
    return (out - out.mean()) / max(float(out.std()), 1e-6)


@dataclass
class Layers:
    scale: float  # [texels / rad]
    az_hi: float
    el_hi: float
    sky: np.ndarray  # uint8 luma
    far: np.ndarray  # uint8 (luma, alpha)
    far_range: np.ndarray  # float32 [m]
    trees: np.ndarray  # uint8 (luma, alpha)
    tree_range: np.ndarray  # float32 [m]
    tree_sway: np.ndarray  # float32 (amplitude [texels], phase [rad], frequency [Hz])

    def xy(self, az: float | np.ndarray, el: float | np.ndarray) -> tuple:
        return (self.az_hi - az) * self.scale, (self.el_hi - el) * self.scale


class Panorama:
    def __init__(self, params: ClipParams, camera: Camera):
        self.params = params
        self.camera = camera
        az0, el = camera.pixel_directions()
        pan, sc = params.pan, params.scene
        margin = 2.0 * math.pi / 180.0
        az_lo = pan.centre - pan.half_sweep + float(az0.min()) - margin
        az_hi = pan.centre + pan.half_sweep + float(az0.max()) + margin
        el_lo, el_hi = float(el.min()) - margin, float(el.max()) + margin
        scale = min(camera.focal_px, 2400.0)
        drift = abs(sc.cloud_drift) * params.duration + margin
        w = int(math.ceil((az_hi - az_lo + drift) * scale))
        h = int(math.ceil((el_hi - el_lo) * scale))
        rng = np.random.default_rng([params.seed, 40])
        self.layers = Layers(scale, az_hi, el_hi, *self._sky(rng, (h, w), scale, el_hi, sc),
                             *self._far(rng, (h, w), scale, az_hi, el_hi),
                             *self._trees(rng, (h, w), scale, az_hi, el_hi))
        # per-pixel texture coordinates at yaw 0 (X shifts by -yaw * scale)
        self.x0 = ((az_hi - az0) * scale).astype(np.float32)
        self.y0 = ((el_hi - el) * scale).astype(np.float32)

    # ---- layers -------------------------------------------------------------------------------------
    @staticmethod
    def _sky(rng, shape, scale, el_hi, sc) -> tuple[np.ndarray]:
        h, w = shape
        el = el_hi - (np.arange(h, dtype=np.float32) + 0.5) / scale
        base = sc.sky_zenith + (sc.sky_horizon - sc.sky_zenith) * np.exp(-np.clip(el, 0, None) / 0.35)
        sky = np.repeat(base[:, None], w, axis=1).astype(np.float32)
        if sc.cloud_cover > 0:
            n = fractal(shape, rng, cell=0.25 * scale, octaves=7, persistence=0.6)
            # a threshold set by the cover: the share of sky above it is about cloud_cover
            thr = float(np.quantile(n[:: 8, :: 8], 1.0 - sc.cloud_cover))
            dens = np.clip((n - thr) / 0.8, 0.0, 1.0)
            sky += sc.cloud_contrast * dens * (0.7 + 0.3 * fractal(shape, rng, cell=0.05 * scale, octaves=4))
        return (np.clip(sky, 0, 255).astype(np.uint8),)

    def _far(self, rng, shape, scale, az_hi, el_hi) -> tuple[np.ndarray, np.ndarray]:
        h, w = shape
        sc = self.params.scene
        cam_h = sc.camera_height
        el = el_hi - (np.arange(h, dtype=np.float32) + 0.5) / scale
        horizon = -math.atan2(cam_h, 3000.0)
        luma = np.zeros(shape, np.float32)
        alpha = np.zeros(shape, np.float32)
        rng_m = np.full(shape, FAR, np.float32)
        # the ground: every row below the horizon, at the range where that ray meets it
        ground = el < horizon
        dist = np.where(ground, cam_h / np.tan(np.clip(-el, 1e-4, None)), FAR).astype(np.float32)
        tex = fractal(shape, rng, cell=0.02 * scale, octaves=5)
        luma[ground] = (sc.ground + 18.0 * tex)[ground]
        alpha[ground] = 1.0
        rng_m[ground] = np.repeat(dist[:, None], w, axis=1)[ground]
        # a distant ridge or treeline above the horizon
        ridge = horizon + np.abs(fractal((1, w), rng, cell=0.1 * scale, octaves=6)[0]) * (0.6 + rng.uniform(0, 1.5)) \
            * math.pi / 180.0
        above = (el[:, None] < ridge[None, :]) & ~ground[:, None]
        luma[above] = (sc.ridge + 10.0 * fractal(shape, rng, cell=0.01 * scale, octaves=3))[above]
        alpha[above] = 1.0
        for b in sc.buildings:
            self._building(rng, b, luma, alpha, rng_m, scale, az_hi, el_hi, cam_h)
        far = np.dstack([np.clip(luma, 0, 255), 255.0 * alpha]).astype(np.uint8)
        return far, rng_m

    @staticmethod
    def _building(rng, b: Building, luma, alpha, rng_m, scale, az_hi, el_hi, cam_h) -> None:
        h, w = luma.shape
        half = 0.5 * b.width / b.range
        x0, x1 = (az_hi - b.azimuth - half) * scale, (az_hi - b.azimuth + half) * scale
        y0 = (el_hi - math.atan2(b.height - cam_h, b.range)) * scale
        y1 = (el_hi - math.atan2(-cam_h, b.range)) * scale
        c0, c1, r0, r1 = max(0, int(x0)), min(w, int(math.ceil(x1))), max(0, int(y0)), min(h, int(math.ceil(y1)))
        if c1 <= c0 or r1 <= r0:
            return
        block = np.full((r1 - r0, c1 - c0), b.wall, np.float32)
        split = int(rng.uniform(0.3, 0.7) * (c1 - c0))
        block[:, split:] += b.shade  # the second facet, lit otherwise
        block += 4.0 * rng.standard_normal(block.shape).astype(np.float32)
        # window grid: cells of window_dx x window_dy metres, glass in the middle of each
        px_m = scale / b.range
        cols = (np.arange(c0, c1) - x0) / px_m
        rows = (np.arange(r0, r1) - y0) / px_m
        fx = np.modf(cols / b.window_dx)[0]
        fy = np.modf(rows / b.window_dy)[0]
        margin = 0.5 * (1.0 - math.sqrt(b.window_fill))
        glass_c = (fx > margin) & (fx < 1.0 - margin)
        glass_r = (fy > margin) & (fy < 1.0 - margin) & (rows > 1.0) & (rows < (y1 - y0) / px_m - 1.5)
        cell_id = (np.floor(rows / b.window_dy)[:, None] * 1000 + np.floor(cols / b.window_dx)[None, :]).astype(int)
        lit = (np.random.default_rng(int(b.range * 1000) % (2**31)).random(cell_id.max() + 1 - cell_id.min())
               < b.lit_share)[cell_id - cell_id.min()]
        glass = glass_r[:, None] & glass_c[None, :]
        if px_m * b.window_dx * (1 - 2 * margin) >= 1.0:  # windows under a texel blend into the wall instead
            block = np.where(glass, np.where(lit, 230.0, b.glass), block)
        else:
            block = block * (1 - b.window_fill) + b.glass * b.window_fill
        block[: max(1, int(0.4 * px_m)), :] -= 30.0  # roof edge
        luma[r0:r1, c0:c1] = block
        alpha[r0:r1, c0:c1] = 1.0
        rng_m[r0:r1, c0:c1] = b.range

    def _trees(self, rng, shape, scale, az_hi, el_hi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h, w = shape
        cam_h = self.params.scene.camera_height
        luma = np.zeros(shape, np.float32)
        alpha = np.zeros(shape, np.float32)
        rng_m = np.full(shape, FAR, np.float32)
        sway = np.zeros((h, w, 3), np.float32)
        for t in self.params.scene.trees:
            self._tree(rng, t, luma, alpha, rng_m, sway, scale, az_hi, el_hi, cam_h)
        trees = np.dstack([np.clip(luma, 0, 255), 255.0 * np.clip(alpha, 0, 1)]).astype(np.uint8)
        return trees, rng_m, sway

    @staticmethod
    def _tree(rng, t: Tree, luma, alpha, rng_m, sway, scale, az_hi, el_hi, cam_h) -> None:
        h, w = luma.shape
        px_m = scale / t.range
        cx = (az_hi - t.azimuth) * scale
        y_base = (el_hi - math.atan2(-cam_h, t.range)) * scale
        top_m = t.trunk_height + 2.0 * t.crown_radius
        y_top = (el_hi - math.atan2(top_m - cam_h, t.range)) * scale
        rx, ry = t.crown_radius * px_m, t.crown_radius * px_m * rng.uniform(0.9, 1.4)
        cy = y_top + ry
        c0, c1 = max(0, int(cx - 1.3 * rx)), min(w, int(cx + 1.3 * rx) + 1)
        r0, r1 = max(0, int(y_top - 0.3 * ry)), min(h, int(math.ceil(y_base)) + 1)
        if c1 <= c0 or r1 <= r0:
            return
        yy, xx = np.mgrid[r0:r1, c0:c1].astype(np.float32)
        d = ((xx - cx) / rx) ** 2 + ((yy - cy) / ry) ** 2
        edge = fractal(d.shape, rng, cell=max(2.0, 0.35 * rx), octaves=4)
        crown = np.clip((1.0 - d + 0.35 * edge) / 0.15, 0.0, 1.0)
        trunk = (np.abs(xx - cx) < max(0.6, 0.15 * px_m)) & (yy > cy) & (yy < y_base)
        a = np.maximum(crown, trunk.astype(np.float32))
        leaves = t.leaves + 22.0 * fractal(d.shape, rng, cell=max(1.5, 0.3 * px_m), octaves=3)
        shade = 15.0 * (yy - cy) / max(ry, 1.0)  # crowns darker underneath
        col = np.where(trunk & (crown < 0.5), t.leaves * 0.7, leaves - shade)
        sel = a > alpha[r0:r1, c0:c1]
        luma[r0:r1, c0:c1][sel] = col[sel]
        alpha[r0:r1, c0:c1][sel] = a[sel]
        rng_m[r0:r1, c0:c1][sel] = t.range
        height_share = np.clip((y_base - yy) / max(y_base - y_top, 1.0), 0.0, 1.0) ** 1.5
        amp = t.sway * px_m * height_share
        phase = t.phase + 0.8 * edge  # clumps of leaves out of step with each other
        sway[r0:r1, c0:c1][sel] = np.dstack([amp, phase, np.full_like(amp, t.sway_hz)])[sel]

    # ---- sampling -----------------------------------------------------------------------------------
    def maps(self, yaw_rows: np.ndarray, rows: slice = slice(None), cols: slice = slice(None)):
        """Texture coordinates of the pixels in (rows, cols) given each row's yaw (shape (H, 1))."""
        x = self.x0[rows, cols] - (yaw_rows[rows] * self.layers.scale).astype(np.float32)
        return x, self.y0[rows, cols]

    def render(self, yaw_rows: np.ndarray, t: float) -> np.ndarray:
        """Luma (float32, grey levels) of the whole frame; yaw_rows[i] is row i's yaw at its readout."""
        L = self.layers
        x, y = self.maps(yaw_rows)
        sky = cv2.remap(L.sky, x + np.float32(self.params.scene.cloud_drift * t * L.scale), y, cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REFLECT).astype(np.float32)
        far = cv2.remap(L.far, x, y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT).astype(np.float32)
        a = far[..., 1] * np.float32(1 / 255)
        img = sky + a * (far[..., 0] - sky)
        # the sway field is smooth: work it out on a quarter-resolution grid
        xq, yq = x[::4, ::4], y[::4, ::4]
        sw = cv2.remap(L.tree_sway, xq, yq, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT)
        dxq = sw[..., 0] * np.sin(np.float32(2 * math.pi * t) * sw[..., 2] + sw[..., 1])
        dx = cv2.resize(dxq, (x.shape[1], x.shape[0]), interpolation=cv2.INTER_LINEAR)
        tr = cv2.remap(L.trees, x + dx, y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT).astype(np.float32)
        a = tr[..., 1] * np.float32(1 / 255)
        return img + a * (tr[..., 0] - img)

    def visibility(self, yaw_rows: np.ndarray, rows: slice, cols: slice, t: float, distance: float) -> np.ndarray:
        """Share of each pixel in (rows, cols) through which a thing `distance` metres away is not hidden."""
        L = self.layers
        x, y = self.maps(yaw_rows, rows, cols)
        far_a = cv2.remap(L.far[..., 1], x, y, cv2.INTER_LINEAR).astype(np.float32) / 255
        far_r = cv2.remap(L.far_range, x, y, cv2.INTER_NEAREST)
        sw = cv2.remap(L.tree_sway, x, y, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT)
        dx = sw[..., 0] * np.sin(np.float32(2 * math.pi * t) * sw[..., 2] + sw[..., 1])
        tr_a = cv2.remap(L.trees[..., 1], x + dx, y, cv2.INTER_LINEAR).astype(np.float32) / 255
        tr_r = cv2.remap(L.tree_range, x + dx, y, cv2.INTER_NEAREST, borderValue=FAR)
        return (1.0 - far_a * (far_r < distance)) * (1.0 - tr_a * (tr_r < distance))
