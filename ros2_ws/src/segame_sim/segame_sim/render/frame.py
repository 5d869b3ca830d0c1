"""Frames a fixed-mount PTZ camera would see of the simulated facility, and the truth about each frame.

A frame is drawn at the camera's true pan: sky and ground split at the horizon, clouds, trees that
sway, buildings (faces clipped at the near plane, far to near), birds, and the drone, each drone part
drawn anti-aliased at 1/16 px so that its centroid lands where the pinhole model puts it. A part narrower
than a pixel (a disc under half a pixel in radius, a wing under a pixel deep) is drawn at that least size with
its coverage scaled to its true projected area: an unresolved target darkens the frame by its area times its
contrast, so a bird a kilometre away is not a full-contrast dot (the dot it was made a steady false track). While the
camera pans, the exposure smears the scene: the background by a box blur of the pan's travel in
pixels, the drone and the birds by averaging their images over the exposure. Then the exposure gain
and seeded sensor noise. Images are BGR uint8 (OpenCV's order).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..world.objects import CRAZYFLIE_ARM_WIDTH, Clutter, Drone, Prism, WallMount, wall_mount
from .pinhole import NEAR, PinholeCamera

SHIFT = 4  # cv2 fixed-point bits: coordinates to 1/16 px
SCALE = 1 << SHIFT
SKY_TOP, SKY_HORIZON = np.array([0.78, 0.55, 0.35]), np.array([0.95, 0.85, 0.75])  # BGR, 0..1
GROUND = np.array([0.36, 0.46, 0.42])
CLOUD = np.array([0.93, 0.93, 0.94])
DRONE_COLOUR = np.array([0.10, 0.10, 0.11])
BIRD_COLOUR = np.array([0.16, 0.18, 0.22])
TREE_COLOUR = np.array([0.18, 0.35, 0.22])
WALL, ROOF = np.array([0.55, 0.57, 0.60]), np.array([0.66, 0.66, 0.68])
CLOUD_DISTANCE = 2000.0  # [m]
BLUR_SAMPLES = 5  # sub-exposure images of moving targets
LEAST_RADIUS = 0.5  # [px] a disc is drawn at least this large, a line at least 1 px wide
BIRD_WING_SPAN = 0.3  # [m] each wing, body to tip
BIRD_WING_CHORD = 0.12  # [m] a wing's depth (a pigeon-sized bird)
BIRD_EXTENT = 0.35  # [m] a bird's half-size for its drawing window (wing tips and the exposure's smear inside)


@dataclass(frozen=True)
class Exposure:
    """How the shutter integrates: duration [s] and the pan rate during it [rad/s, CCW]."""

    duration: float = 1.0 / 60.0
    pan_rate: float = 0.0


@dataclass(frozen=True)
class FrameTruth:
    """Where the drone is in this frame (mid-exposure), by the pinhole model."""

    status: str  # in_view | occluded | out_of_frame
    u: float  # [px] projection of the drone's centre
    v: float  # [px]
    size: float  # [px] its rotor-to-rotor span at that range
    range: float  # [m]


def _horizon_row(cam: PinholeCamera) -> float:
    return cam.centre[1] - cam.focal * math.tan(cam.tilt)


def sky_and_ground(cam: PinholeCamera) -> np.ndarray:
    """The empty world: a sky gradient above the horizon, ground below (H, W, 3) uint8 (a fresh copy).

    The background (this, clouds, solids) is built in uint8, the only depth OpenCV anti-aliases: on a
    float image LINE_AA falls back to hard edges, and an edge would hop a whole pixel as the camera pans
    where a lens shows its sub-pixel position in the pixels' coverage."""
    return _sky_and_ground(cam.width, cam.height, _horizon_row(cam)).copy()


@functools.lru_cache(maxsize=16)
def _sky_and_ground(width: int, height: int, h: float) -> np.ndarray:
    rows = np.arange(height, dtype=np.float32)[:, None]
    w = np.clip(1.0 - (h - rows) / max(h, 1.0), 0.0, 1.0)
    sky = SKY_TOP * (1.0 - w) + SKY_HORIZON * w
    column = np.rint(255.0 * np.where(rows < h, sky, GROUND)).astype(np.uint8)
    return np.repeat(column[:, None, :], width, axis=1)


def _draw_clouds(img: np.ndarray, cam: PinholeCamera, clutter: Clutter, t: float) -> None:
    """Clouds onto the uint8 background (in place)."""
    q = 4  # clouds are soft and large: draw them at a quarter of the resolution
    mask = np.zeros((cam.height // q + 1, cam.width // q + 1), np.uint8)
    pos = np.asarray(cam.position)
    for az, el, radius in clutter.clouds_at(t):
        direction = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        point = pos + CLOUD_DISTANCE * direction
        (u, v), depth = cam.project(point)
        r = cam.focal * radius
        if depth <= NEAR or not (-r < u < cam.width + r and -r < v < cam.height + r):
            continue
        # sub-pixel centre and axes, so a cloud glides with the pan and does not hop by whole mask cells;
        # mask cell c covers full-resolution pixels q*c..q*c+q-1, its centre at q*c + (q-1)/2
        centre = (round((u - 0.5 * (q - 1)) / q * SCALE), round((v - 0.5 * (q - 1)) / q * SCALE))
        axes = (max(SCALE, round(r / q * SCALE)), max(SCALE, round(0.45 * r / q * SCALE)))
        cv2.ellipse(mask, centre, axes, 0, 0, 360, 255, -1, cv2.LINE_AA, SHIFT)
    if not mask.any():
        return  # no cloud in view: most frames
    mask = cv2.GaussianBlur(mask.astype(np.float32) * (1.0 / 255.0), (0, 0), 3.0)
    rows, cols = np.nonzero(mask > 1e-3)
    if not len(rows):
        return  # only the faint anti-aliased rim of a cloud beyond the frame's edge
    # blend only the clouds' bounding box, brought to full resolution alone
    r0, r1, c0, c1 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
    y0, y1 = r0 * q, min(r1 * q, cam.height)
    x0, x1 = c0 * q, min(c1 * q, cam.width)
    full = cv2.resize(mask[r0:r1, c0:c1], ((c1 - c0) * q, (r1 - r0) * q), interpolation=cv2.INTER_LINEAR)
    alpha = 0.75 * full[:y1 - y0, :x1 - x0, None]
    roi = img[y0:y1, x0:x1].astype(np.float32)
    roi *= 1.0 - alpha
    roi += alpha * (255.0 * CLOUD)
    img[y0:y1, x0:x1] = cv2.convertScaleAbs(roi)


def _clip_near(c: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman: the part of a camera-frame polygon in front of the near plane."""
    out = []
    for i in range(len(c)):
        p, q = c[i], c[(i + 1) % len(c)]
        pin, qin = p[2] > NEAR, q[2] > NEAR
        if pin:
            out.append(p)
        if pin != qin:
            s = (NEAR - p[2]) / (q[2] - p[2])
            out.append(p + s * (q - p))
    return np.array(out)


def _fill(img: np.ndarray, cam: PinholeCamera, camera_points: np.ndarray, colour: np.ndarray) -> None:
    """One polygon onto the uint8 `img`, its edges anti-aliased at 1/16 px (blended by coverage)."""
    cx, cy = cam.centre
    uv = np.column_stack([cx + cam.focal * camera_points[:, 0] / camera_points[:, 2],
                          cy + cam.focal * camera_points[:, 1] / camera_points[:, 2]])
    limit = 8.0 * max(cam.width, cam.height)  # keep cv2's fixed-point coordinates in range
    pts = np.round(np.clip(uv, -limit, limit) * SCALE).astype(np.int32)
    cv2.fillPoly(img, [pts], (255.0 * colour).tolist(), cv2.LINE_AA, SHIFT)


CULL_MARGIN = 2.0  # [px] a polygon wholly this far beyond an edge of the frame is not drawn (its anti-aliased rim
# reaches under a pixel past its edge)
_CROWN_COS = np.array([math.cos(a) for a in np.linspace(0.0, 2 * math.pi, 12, endpoint=False)])
_CROWN_SIN = np.array([math.sin(a) for a in np.linspace(0.0, 2 * math.pi, 12, endpoint=False)])


def outside_view(cam: PinholeCamera, c: np.ndarray, margin: float = CULL_MARGIN) -> bool:
    """Whether the polygon of camera-frame points `c` (k, 3) lies wholly on the far side of one of the planes
    through the camera centre and the frame's edges moved out by `margin` [px]: then no part of it in front of
    the near plane projects inside the frame (a half-space is convex), and drawing it would change no pixel."""
    x, y, z = c[:, 0], c[:, 1], c[:, 2]
    f, (cx, cy) = cam.focal, cam.centre
    return bool(np.all(f * x + (cx + margin) * z < 0.0) or np.all(f * x - (cam.width + margin - cx) * z > 0.0)
                or np.all(f * y + (cy + margin) * z < 0.0) or np.all(f * y - (cam.height + margin - cy) * z > 0.0))


def _draw_solids(img: np.ndarray, cam: PinholeCamera, buildings: list[Prism], clutter: Clutter, t: float) -> None:
    """Buildings and trees onto the uint8 background, far to near (painter's order by mean depth); a polygon
    outside the view is left out (the same pixels: `outside_view`)."""
    items = []
    eye = np.asarray(cam.position, dtype=float)
    for b in buildings:
        for verts, normal, kind in b.faces():
            c = cam.to_camera(verts)
            if np.all(c[:, 2] <= NEAR) or float(normal @ (eye - verts[0])) <= 1e-9 or outside_view(cam, c):
                continue  # behind the camera, a face turned away (a camera on a wall sees none of its own), or aside
            shade = 0.8 + 0.2 * abs(normal[0]) / (np.linalg.norm(normal) + 1e-12)
            items.append((float(np.mean(c[:, 2])), c, (ROOF if kind == "roof" else WALL * shade)))
    bases, heights, sway = clutter.trees_at(t)
    for (x, y), h, s in zip(bases, heights, sway, strict=True):
        crown = np.column_stack([x + s + 0.35 * h * _CROWN_COS, np.full(_CROWN_COS.size, y),
                                 0.55 * h + 0.45 * h * _CROWN_SIN])
        trunk = np.array([[x - 0.2, y, 0.0], [x + 0.2, y, 0.0], [x + 0.2 + s * 0.5, y, 0.6 * h],
                          [x - 0.2 + s * 0.5, y, 0.6 * h]])
        for verts in (trunk, crown):
            c = cam.to_camera(verts)
            if np.any(c[:, 2] > NEAR) and not outside_view(cam, c):
                items.append((float(np.mean(c[:, 2])), c, TREE_COLOUR))
    for _, c, colour in sorted(items, key=lambda item: -item[0]):
        clipped = _clip_near(c)
        if len(clipped) >= 3:
            _fill(img, cam, clipped, colour)


def motion_blur(img: np.ndarray, cam: PinholeCamera, exposure: Exposure) -> np.ndarray:
    """The background smeared along the pan: a box of the pan's travel during the exposure [px]."""
    box = int(round(abs(exposure.pan_rate) * exposure.duration * cam.focal))
    return img if box < 2 else cv2.blur(img, (box, 1))  # a 1-px box is the image itself


def _visible(cam: PinholeCamera, point: np.ndarray, buildings: list[Prism], wall: WallMount | None = None) -> bool:
    """Whether no building blocks the segment from the camera to `point`; the camera's own building (`wall`)
    is tested from the wall's outer face, so the camera sees out of the wall it is on and not through it."""
    eye = np.asarray(cam.position, float)
    return not any(b.blocks(wall.origin if wall is not None and k == wall.building else eye, point)
                   for k, b in enumerate(buildings))


def _target_mask(cam: PinholeCamera, parts: list[tuple[np.ndarray, float]], arms: bool, wings: float | None,
                 origin: tuple[int, int], shape: tuple[int, int]) -> np.ndarray:
    """Coverage (0..1) of one target in the window at `origin` (u0, v0) [px] of `shape`: discs for its
    parts, its arms (or a bird's wings) as lines, all anti-aliased at 1/16 px."""
    mask = np.zeros(shape, np.uint8)
    faint = np.zeros(shape, np.float32)  # parts narrower than a pixel, summed, each at its true area's share
    ou, ov = origin

    def fixed(u: float, v: float) -> tuple[int, int]:
        return int(round((u - ou) * SCALE)), int(round((v - ov) * SCALE))

    def unresolved(true_area: float, draw) -> None:
        """A part drawn at the least size (draw(layer) paints it 255), its coverage scaled to `true_area` [px^2]."""
        layer = np.zeros(shape, np.uint8)
        draw(layer)
        drawn = float(layer.sum()) / 255.0
        if drawn > 0.0:
            np.add(faint, layer * np.float32(min(1.0, true_area / drawn) / 255.0), out=faint)

    (uc, vc), dc = cam.project(parts[0][0])
    if dc <= NEAR:
        return mask.astype(np.float32)
    for k, (centre, radius) in enumerate(parts):
        (u, v), d = cam.project(centre)
        if d <= NEAR:
            continue
        r = cam.focal * radius / d
        at = fixed(u, v)
        if r >= LEAST_RADIUS:
            cv2.circle(mask, at, int(round(r * SCALE)), 255, -1, cv2.LINE_AA, SHIFT)
        else:
            unresolved(math.pi * r * r, lambda layer, at=at: cv2.circle(layer, at, int(round(LEAST_RADIUS * SCALE)),
                                                                          255, -1, cv2.LINE_AA, SHIFT))
        if arms and k > 0:
            width = max(1, int(round(cam.focal * CRAZYFLIE_ARM_WIDTH / d)))
            cv2.line(mask, fixed(uc, vc), at, 255, width, cv2.LINE_AA, SHIFT)
    if wings is not None:
        span, chord = cam.focal * BIRD_WING_SPAN / dc, cam.focal * BIRD_WING_CHORD / dc
        for side in (-1.0, 1.0):
            tip = fixed(uc + side * span * math.cos(wings), vc - span * math.sin(wings))
            if chord >= 2 * LEAST_RADIUS:
                cv2.line(mask, fixed(uc, vc), tip, 255, 1, cv2.LINE_AA, SHIFT)
            else:
                unresolved(span * chord, lambda layer, tip=tip: cv2.line(layer, fixed(uc, vc), tip, 255, 1,
                                                                         cv2.LINE_AA, SHIFT))
    return np.minimum(np.maximum(mask.astype(np.float32) / 255.0, faint), 1.0)


def _target_window(cam: PinholeCamera, exposure: Exposure, centre: np.ndarray, extent: float
                   ) -> tuple[int, int, int, int, int, int, int] | None:
    """The window a target of `extent` [m] at `centre` is drawn in, (u0, v0, half, x0, y0, x1, y1) [px]: its
    square of side 2 half + 1 from (u0, v0) and the part of it inside the frame; None when that part is empty."""
    (u, v), depth = cam.project(centre)
    if depth <= NEAR:
        return None
    travel = abs(exposure.pan_rate) * exposure.duration * cam.focal
    half = int(math.ceil(cam.focal * extent / depth + travel + 3))
    u0, v0 = int(math.floor(u)) - half, int(math.floor(v)) - half
    x0, y0, x1, y1 = max(u0, 0), max(v0, 0), min(u0 + 2 * half + 1, cam.width), min(v0 + 2 * half + 1, cam.height)
    return None if x0 >= x1 or y0 >= y1 else (u0, v0, half, x0, y0, x1, y1)


def composite_target(img: np.ndarray, cam: PinholeCamera, exposure: Exposure, parts: list[tuple[np.ndarray, float]],
                     extent: float, colour: np.ndarray, arms: bool = False, wings: float | None = None) -> None:
    """Blend one small target into `img`, averaged over the exposure while the camera pans (in place)."""
    window = _target_window(cam, exposure, parts[0][0], extent)
    if window is None:
        return
    u0, v0, half, x0, y0, x1, y1 = window
    shape = (2 * half + 1, 2 * half + 1)
    offsets = np.linspace(-0.5, 0.5, BLUR_SAMPLES) * exposure.duration if exposure.pan_rate else [0.0]
    alpha = np.mean([_target_mask(cam.with_pose(cam.yaw + exposure.pan_rate * dt), parts, arms, wings, (u0, v0),
                                  shape) for dt in offsets], axis=0)
    a = alpha[y0 - v0:y1 - v0, x0 - u0:x1 - u0, None]
    roi = img[y0:y1, x0:x1]
    roi *= 1.0 - a
    roi += a * colour


def drone_truth(cam: PinholeCamera, drone: Drone, buildings: list[Prism], wall: WallMount | None = None) -> FrameTruth:
    (u, v), depth = cam.project(drone.position)
    distance = float(np.linalg.norm(drone.position - np.asarray(cam.position)))
    size = cam.focal * 0.092 / depth if depth > NEAR else 0.0
    if depth <= NEAR or not (0.0 <= u < cam.width and 0.0 <= v < cam.height):
        return FrameTruth("out_of_frame", float(u) if depth > NEAR else math.nan,
                          float(v) if depth > NEAR else math.nan, size, distance)
    status = "in_view" if _visible(cam, drone.position, buildings, wall) else "occluded"
    return FrameTruth(status, float(u), float(v), size, distance)


_WALLS: dict[tuple, tuple[tuple[Prism, ...], WallMount | None]] = {}  # (building ids, position) -> wall
MAX_WALLS = 64


def _wall_of(buildings: list[Prism], position) -> WallMount | None:
    """wall_mount of a camera, worked out once per (buildings, position): a camera draws every frame from the same
    mount. The entry holds its buildings, so their ids in its key stay theirs."""
    key = (tuple(id(b) for b in buildings), tuple(float(x) for x in position))
    hit = _WALLS.get(key)
    if hit is not None:
        return hit[1]
    if len(_WALLS) >= MAX_WALLS:
        _WALLS.clear()
    wall = wall_mount(buildings, position)
    _WALLS[key] = (tuple(buildings), wall)
    return wall


def render_frame(cam: PinholeCamera, t: float, buildings: list[Prism], drone: Drone | None, clutter: Clutter,
                 exposure: Exposure = Exposure(), noise: float = 2.0, frame_seed: int = 0
                 ) -> tuple[np.ndarray, FrameTruth | None]:
    """One frame at mid-exposure time t [s] with the camera at `cam` (its true pan): (BGR uint8, truth).
    A camera within WALL_TOLERANCE of a building's boundary is on that wall and looks out of it."""
    wall = _wall_of(buildings, cam.position)
    background = sky_and_ground(cam)
    _draw_clouds(background, cam, clutter, t)
    _draw_solids(background, cam, buildings, clutter, t)
    img = motion_blur(np.multiply(background, 1.0 / 255.0, dtype=np.float32), cam, exposure)
    birds, wings = clutter.birds_at(t)
    for bird, wing in zip(birds, wings, strict=True):
        # the frame first: the line of sight costs a test per building, and most birds are out of the frame
        if (bird[2] > 0.0 and _target_window(cam, exposure, bird, BIRD_EXTENT) is not None
                and _visible(cam, bird, buildings, wall)):
            composite_target(img, cam, exposure, [(bird, 0.08)], BIRD_EXTENT, BIRD_COLOUR, wings=wing)
    truth = None
    if drone is not None:
        truth = drone_truth(cam, drone, buildings, wall)
        if truth.status != "occluded":
            composite_target(img, cam, exposure, drone.parts(), 0.07, DRONE_COLOUR, arms=True)
    img *= clutter.gain_at(t)
    if noise > 0.0:
        img += sensor_noise(img.shape, noise / 255.0, clutter.seed, frame_seed)
    np.maximum(img, 0.0, out=img)  # then scaled, rounded and saturated to uint8 in one pass (4x numpy's clip)
    return cv2.convertScaleAbs(img, alpha=255.0), truth


NOISE_BANK = 4  # full frames of noise generated per (shape, seed); each frame reads one at its own offset
NOISE_MARGIN = 64  # [px] extra rows and columns of each, the room for those offsets


@functools.lru_cache(maxsize=8)
def _noise_bank(shape: tuple[int, ...], sigma: float, seed: int) -> np.ndarray:
    cv2.setRNGSeed(seed % (2**31))
    bank = np.empty((NOISE_BANK, shape[0] + NOISE_MARGIN, shape[1] + NOISE_MARGIN, *shape[2:]), np.float32)
    cv2.randn(bank, 0.0, sigma)
    return bank


def sensor_noise(shape: tuple[int, ...], sigma: float, seed: int, frame_seed: int) -> np.ndarray:
    """Gaussian read noise, the same for the same (seed, frame): a window of one of NOISE_BANK pregenerated
    frames at an offset drawn from the frame seed (a fresh full frame of draws cost a fifth of a 720p
    render); consecutive frames read different frames of the bank at different offsets."""
    bank = _noise_bank(tuple(shape), sigma, seed)
    pick = np.random.default_rng([seed, frame_seed]).integers(0, (NOISE_BANK, NOISE_MARGIN, NOISE_MARGIN))
    pick[0] = frame_seed % NOISE_BANK
    return bank[pick[0], pick[1]:pick[1] + shape[0], pick[2]:pick[2] + shape[1]]
