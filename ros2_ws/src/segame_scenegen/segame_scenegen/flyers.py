"""Things that fly in front of the panorama: a quadrotor and flapping birds, as 3-D convex parts.

Each part is a handful of body-frame points (x forward, y left, z up) whose projected convex hull is filled
at 4x resolution with the part's grey level and opacity; an exposure is the mean of a few such images along
the flight (motion blur), area-averaged down to pixels and laid over the frame where the panorama does not
hide it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from .camera import Camera
from .params import Flyer

Part = tuple[np.ndarray, float, float]  # (points N x 3 [m], grey level, opacity)


def _box(cx: float, cy: float, cz: float, dx: float, dy: float, dz: float) -> np.ndarray:
    s = np.array([[i, j, k] for i in (-0.5, 0.5) for j in (-0.5, 0.5) for k in (-0.5, 0.5)])
    return np.array([cx, cy, cz]) + s * np.array([dx, dy, dz])


def _disc(cx: float, cy: float, cz: float, r: float, n: int = 20) -> np.ndarray:
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a), np.full(n, cz)])


def quadrotor_parts(f: Flyer, rotor_alpha: float) -> list[Part]:
    """Crazyflie-like X: motors 92 mm apart across the diagonal, 47 mm rotors; symmetric about z = 0."""
    arm = 0.046
    parts: list[Part] = [(_box(0, 0, 0, 0.034, 0.034, 0.012), f.luma, 1.0)]
    for k in range(4):
        a = math.pi / 4 + k * math.pi / 2
        mx, my = arm * math.cos(a), arm * math.sin(a)
        beam = _box(0, 0, 0, arm, 0.007, 0.006)
        rot = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
        parts.append(((beam + [0.5 * arm, 0, 0]) @ rot.T, f.luma, 1.0))
        parts.append((_box(mx, my, 0, 0.009, 0.009, 0.016), f.luma * 0.8, 1.0))
        parts.append((_disc(mx, my, 0.0, 0.0235), f.luma, rotor_alpha))
    return parts


def bird_parts(f: Flyer, t: float) -> list[Part]:
    ws = f.size
    gliding = ((0.3 * t + f.flap_phase / (2 * math.pi)) % 1.0) < f.glide_share
    flap = math.radians(8.0) if gliding else math.radians(10.0 + 40.0 * math.sin(2 * math.pi * f.flap_hz * t
                                                                                + f.flap_phase))
    parts: list[Part] = [(_box(0, 0, 0, 0.35 * ws, 0.08 * ws, 0.07 * ws), f.luma, 1.0)]
    for side in (-1.0, 1.0):
        root, elbow, tip = 0.03 * ws, 0.25 * ws, 0.5 * ws
        c_in, c_out = 0.2 * ws, 0.13 * ws
        e = np.array([0.0, side * (root + (elbow - root) * math.cos(flap)), (elbow - root) * math.sin(flap)])
        o = flap * 1.4
        tp = e + np.array([-0.05 * ws, side * (tip - elbow) * math.cos(o), (tip - elbow) * math.sin(o)])
        r = np.array([0.0, side * root, 0.0])
        parts.append((np.array([r + [0.5 * c_in, 0, 0], r - [0.5 * c_in, 0, 0],
                                e + [0.5 * c_in, 0, 0], e - [0.5 * c_in, 0, 0]]), f.luma, 1.0))
        parts.append((np.array([e + [0.5 * c_in, 0, 0], e - [0.5 * c_in, 0, 0],
                                tp + [0.3 * c_out, 0, 0], tp - [0.3 * c_out, 0, 0]]), f.luma, 1.0))
    return parts


def velocity_at(f: Flyer, t: float) -> np.ndarray:
    """Map-frame velocity [m/s] at clip time t: the horizontal part turned by turn_rate (t - t_through)."""
    v = np.array(f.velocity, dtype=np.float64)
    if f.turn_rate:
        a = f.turn_rate * (t - f.t_through)
        v[:2] = [v[0] * math.cos(a) - v[1] * math.sin(a), v[0] * math.sin(a) + v[1] * math.cos(a)]
    return v


def position(f: Flyer, t: float) -> np.ndarray:
    """Map-frame position relative to the camera [m] at clip time t [s]: a line (or an arc at turn_rate) with a
    slow lateral weave."""
    v = np.array(f.velocity)
    p = np.array(f.through) + v * (t - f.t_through)
    if f.turn_rate:  # the integral of velocity_at
        now = velocity_at(f, t)
        p[:2] = np.array(f.through[:2]) + np.array([now[1] - v[1], v[0] - now[0]]) / f.turn_rate
    if f.weave > 0:
        side = np.array([-v[1], v[0], 0.0])
        n = np.linalg.norm(side)
        if n > 1e-9:
            p = p + f.weave * math.sin(2 * math.pi * 0.2 * t + f.flap_phase) * side / n
    return p


def attitude(f: Flyer, t: float, is_drone: bool) -> np.ndarray:
    """Body-to-map rotation: heading along the velocity; a quadrotor pitches into it (about 25 deg at 15 m/s)."""
    v = velocity_at(f, t)
    yaw = math.atan2(v[1], v[0])
    speed = float(np.linalg.norm(v))
    pitch = math.radians(25.0) * min(speed / 15.0, 1.0) if is_drone else -math.atan2(v[2], math.hypot(v[0], v[1]))
    roll = math.radians(3.0) * math.sin(2 * math.pi * 0.7 * t + f.flap_phase)
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


@dataclass
class Footprint:
    """Where a flyer's centre lands in a frame."""

    t_image: float  # [s] clip time at which its rows were read
    u: float
    v: float
    depth: float  # [m] along the optical axis
    distance: float  # [m]
    span_px: float


class FlyerRenderer:
    def __init__(self, camera: Camera, yaw_at: Callable[[float], float], readout: float, exposure: float):
        self.camera = camera
        self.yaw_at = yaw_at
        self.readout = readout
        self.exposure = exposure

    def row_time(self, t_frame: float, v: float) -> float:
        row = min(max(v, 0.0), self.camera.height - 1.0)
        return t_frame + (row - 0.5 * (self.camera.height - 1)) / self.camera.height * self.readout

    def parts(self, f: Flyer, t: float, is_drone: bool, rotor_alpha: float) -> list[Part]:
        model = quadrotor_parts(f, rotor_alpha) if is_drone else bird_parts(f, t)
        rot, p = attitude(f, t, is_drone), position(f, t)
        return [(pts @ rot.T + p, luma, alpha) for pts, luma, alpha in model]

    def footprint(self, f: Flyer, t_frame: float, is_drone: bool) -> Footprint | None:
        """The centre's pixel at the time its row is read (two fixed-point steps under a rolling shutter)."""
        t = t_frame
        for _ in range(3 if self.readout > 0 else 1):
            u, v, z = self.camera.project(position(f, t), self.yaw_at(t))
            if z[0] <= 0.05:
                return None
            t_next = self.row_time(t_frame, float(v[0]))
            if t_next == t:
                break
            t = t_next if self.readout > 0 else t
        u, v, z = self.camera.project(position(f, t), self.yaw_at(t))
        if z[0] <= 0.05:
            return None
        pts = np.vstack([p for p, _, _ in self.parts(f, t, is_drone, 0.0)])
        pu, pv, pz = self.camera.project(pts, self.yaw_at(t))
        if np.any(pz <= 0.05):
            return None
        xy = np.column_stack([pu, pv]).astype(np.float32)
        hull = cv2.convexHull(xy).reshape(-1, 2)
        span = float(np.max(np.linalg.norm(hull[:, None, :] - hull[None, :, :], axis=2)))
        return Footprint(t, float(u[0]), float(v[0]), float(z[0]), float(np.linalg.norm(position(f, t))), span)

    def draw(self, img: np.ndarray, f: Flyer, t_frame: float, is_drone: bool, rng: np.random.Generator,
             visibility: Callable[[slice, slice, float, float], np.ndarray]) -> Footprint | None:
        """Lay the flyer's exposure over img (float32 luma) in place; returns its footprint (None: not drawn)."""
        fp = self.footprint(f, t_frame, is_drone)
        if fp is None:
            return None
        H, W = img.shape
        reach = 3.0 * fp.span_px + 40.0  # nothing of it can fall in the frame from further out
        if not (-reach < fp.u < W + reach and -reach < fp.v < H + reach):
            return fp
        rotor_alpha = f.rotor_alpha * float(rng.uniform(0.8, 1.2)) if is_drone else 0.0
        # sub-exposures: enough that the image moves under ~0.7 px between them
        ends = [self.camera.project(position(f, fp.t_image + s * 0.5 * self.exposure),
                                    self.yaw_at(fp.t_image + s * 0.5 * self.exposure)) for s in (-1, 1)]
        blur = math.hypot(ends[1][0][0] - ends[0][0][0], ends[1][1][0] - ends[0][1][0])
        n_sub = int(min(max(math.ceil(blur / 0.7), 1), 24))
        times = fp.t_image + self.exposure * ((np.arange(n_sub) + 0.5) / n_sub - 0.5)
        shots = []
        for t in times:
            yaw = self.yaw_at(float(t))
            polys = []
            for pts, luma, alpha in self.parts(f, float(t), is_drone, rotor_alpha):
                u, v, z = self.camera.project(pts, yaw)
                if np.any(z <= 0.05):
                    return None
                polys.append((np.column_stack([u, v]), luma, alpha))
            shots.append(polys)
        allp = np.vstack([p for polys in shots for p, _, _ in polys])
        c0, r0 = int(math.floor(allp[:, 0].min())) - 1, int(math.floor(allp[:, 1].min())) - 1
        c1, r1 = int(math.ceil(allp[:, 0].max())) + 2, int(math.ceil(allp[:, 1].max())) + 2
        c0, r0, c1, r1 = max(c0, 0), max(r0, 0), min(c1, W), min(r1, H)
        if c1 <= c0 or r1 <= r0:
            return fp
        ss = int(max(1, min(4, 1024 // max(c1 - c0, r1 - r0))))
        pw, ph = (c1 - c0) * ss, (r1 - r0) * ss
        prem = np.zeros((ph, pw), np.float32)
        cover = np.zeros((ph, pw), np.float32)
        mask = np.zeros((ph, pw), np.uint8)
        for polys in shots:
            p_s = np.zeros((ph, pw), np.float32)
            a_s = np.zeros((ph, pw), np.float32)
            for xy, luma, alpha in polys:
                q = ((xy - [c0 - 0.5, r0 - 0.5]) * ss - 0.5) * 16.0
                hull = cv2.convexHull(np.round(q).astype(np.int32))
                mask[:] = 0
                cv2.fillConvexPoly(mask, hull, 1, lineType=cv2.LINE_8, shift=4)
                m = mask.astype(np.float32) * np.float32(alpha)
                p_s += m * (np.float32(luma) - p_s)
                a_s += m * (1.0 - a_s)
            prem += p_s
            cover += a_s
        prem = cv2.resize(prem / n_sub, (c1 - c0, r1 - r0), interpolation=cv2.INTER_AREA)
        cover = cv2.resize(cover / n_sub, (c1 - c0, r1 - r0), interpolation=cv2.INTER_AREA)
        vis = visibility(slice(r0, r1), slice(c0, c1), fp.t_image, fp.distance)
        patch = img[r0:r1, c0:c1]
        patch += vis * (prem - cover * patch)
        return fp
