"""Every parameter of a clip, drawn from its seed (one independent random stream per part of the scene).

A clip is a pure function of its ClipParams; meta.json holds them all, so a clip is reproduced from meta.json
alone and a test can change one field (dataclasses.replace) and render again.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

DRONE_SPAN_M = 0.092 + 2 * 0.0235  # Crazyflie 2.1: 92 mm motor to motor, 47 mm propellers
DEG = math.pi / 180.0


@dataclass(frozen=True)
class Optics:
    hfov: float  # [rad] pinhole horizontal field of view (RLC-823A: about 31-98 deg over its zoom)
    tilt: float  # [rad] optical axis elevation
    principal_offset: tuple[float, float]  # [px] from the middle of the pixel grid
    distortion: tuple[float, float, float, float, float]  # OpenCV k1 k2 p1 p2 k3
    readout: float  # [s] rolling-shutter top-to-bottom readout (0: global shutter)
    exposure: float  # [s]


@dataclass(frozen=True)
class Sensor:
    read_noise: float  # [grey levels] 1-sigma
    shot_gain: float  # [grey levels] variance per grey level of signal
    flicker: float  # 1-sigma of the frame-to-frame gain
    exposure_steps: tuple[tuple[float, float], ...]  # (time [s], gain ratio) of auto-exposure steps
    vignetting: float  # brightness lost at the corners
    jpeg_quality: int  # 0: no JPEG before H.264
    crf: int  # x264 constant rate factor


@dataclass(frozen=True)
class Pan:
    centre: float  # [rad] sweep centre, map frame, CCW from +x
    half_sweep: float  # [rad]
    rate: float  # [rad/s]
    phase: float  # [s] time into the triangle wave at the video's first frame
    state_rate: float  # [Hz] pan-log rows per second
    latency: float  # [s] the log's stamps late by this
    quantum: float  # [rad] resolution of the reported pan (0: exact)
    stamp_jitter: float  # [s] 1-sigma
    vibration: float  # [rad] amplitude of the mount's yaw shake, not in the log
    vibration_hz: float


@dataclass(frozen=True)
class Building:
    azimuth: float  # [rad] centre, map frame
    range: float  # [m]
    width: float  # [m]
    height: float  # [m]
    wall: float  # grey level
    shade: float  # grey-level difference of the second facet
    window_dx: float  # [m]
    window_dy: float  # [m]
    window_fill: float  # share of the grid cell that is glass
    glass: float  # grey level
    lit_share: float


@dataclass(frozen=True)
class Tree:
    azimuth: float
    range: float
    crown_radius: float  # [m]
    trunk_height: float  # [m]
    leaves: float  # grey level
    sway: float  # [m] at the crown's top
    sway_hz: float
    phase: float


@dataclass(frozen=True)
class Scene:
    camera_height: float  # [m] above the ground
    sky_horizon: float  # grey levels
    sky_zenith: float
    cloud_cover: float  # 0-1
    cloud_contrast: float  # grey levels (negative: dark clouds)
    cloud_drift: float  # [rad/s]
    ground: float
    ridge: float  # grey level of the distant treeline / hills
    buildings: tuple[Building, ...]
    trees: tuple[Tree, ...]


@dataclass(frozen=True)
class Flyer:
    """A flight through a point at t_through: straight (position(t) = through + velocity (t - t_through)), or with
    turn_rate its horizontal velocity turning at that rate (a circle of radius |v_xy| / turn_rate)."""

    through: tuple[float, float, float]  # [m] map frame, relative to the camera
    t_through: float  # [s] since the first frame
    velocity: tuple[float, float, float]  # [m/s]
    luma: float  # grey level of the body
    size: float  # [m] drone: rotor-to-rotor span; bird: wingspan
    flap_hz: float = 0.0  # birds
    flap_phase: float = 0.0
    glide_share: float = 0.0
    rotor_alpha: float = 0.0  # drone: opacity of a spinning rotor's disc
    weave: float = 0.0  # [m] amplitude of the lateral wander
    turn_rate: float = 0.0  # [rad/s] CCW; 0: straight


@dataclass(frozen=True)
class ClipParams:
    seed: int
    kind: str  # "encounter" or "clutter"
    width: int
    height: int
    fps: float
    duration: float  # [s]
    video_start: float  # [s] first frame's time on the pan log's clock
    optics: Optics
    sensor: Sensor
    pan: Pan
    scene: Scene
    drone: Flyer | None
    birds: tuple[Flyer, ...] = field(default=())
    birds_near_drone: int = 0
    motion: str = "line"  # the drone's flight (MOTIONS)

    def to_json(self) -> dict:
        return asdict(self)


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def triangle_pan(pan: Pan, t: np.ndarray | float) -> np.ndarray:
    """psi(t): a triangle wave of amplitude half_sweep about centre at the given angular rate."""
    period = 4.0 * pan.half_sweep / pan.rate
    x = (np.asarray(t, dtype=np.float64) + pan.phase) / period
    tri = 4.0 * np.abs(x - np.floor(x + 0.5)) - 1.0  # -1 at x = 0, +1 at x = 0.5
    return pan.centre + pan.half_sweep * tri


def draw_optics(rng: np.random.Generator, width: int, height: int) -> Optics:
    hfov = _log_uniform(rng, 31.0, 98.0) * DEG
    tilt = float(rng.uniform(-3.0, 12.0)) * DEG
    off = (float(rng.uniform(-8, 8)), float(rng.uniform(-6, 6)))
    dist = (0.0, 0.0, 0.0, 0.0, 0.0)
    if rng.random() < 0.5:
        corner_r2 = (math.tan(0.5 * hfov) ** 2) * (1.0 + (height / width) ** 2)
        k1 = -float(rng.uniform(0.01, 0.09)) / max(corner_r2, 0.3)
        k2 = float(rng.uniform(0.0, 0.3)) * k1 * k1
        dist = (k1, k2, float(rng.normal(0, 2e-4)), float(rng.normal(0, 2e-4)), 0.0)
    readout = float(rng.uniform(0.01, 0.03)) if rng.random() < 0.5 else 0.0
    return Optics(hfov, tilt, off, dist, readout, _log_uniform(rng, 1 / 1000, 1 / 60))


def draw_sensor(rng: np.random.Generator, duration: float) -> Sensor:
    steps = tuple((float(rng.uniform(0, duration)), float(rng.uniform(0.88, 1.12)))
                  for _ in range(int(rng.integers(0, 3))))
    return Sensor(read_noise=float(rng.uniform(0.8, 4.0)), shot_gain=float(rng.uniform(0.01, 0.12)),
                  flicker=float(rng.uniform(0.0, 0.015)), exposure_steps=tuple(sorted(steps)),
                  vignetting=float(rng.uniform(0.0, 0.3)),
                  jpeg_quality=int(rng.integers(50, 91)) if rng.random() < 0.4 else 0,
                  crf=int(rng.integers(20, 31)))


def draw_pan(rng: np.random.Generator) -> Pan:
    half = float(rng.uniform(15.0, 45.0)) * DEG
    rate = float(rng.uniform(2.0, 8.0)) * DEG
    return Pan(centre=float(rng.uniform(-math.pi, math.pi)), half_sweep=half, rate=rate,
               phase=float(rng.uniform(0, 4 * half / rate)), state_rate=float(rng.uniform(10.0, 25.0)),
               latency=float(rng.uniform(0.0, 0.02)) if rng.random() < 0.5 else 0.0,
               quantum=float(rng.uniform(0.01, 0.1)) * DEG if rng.random() < 0.5 else 0.0,
               stamp_jitter=float(rng.uniform(0.0, 0.003)),
               vibration=float(rng.uniform(0.0, 0.02)) * DEG, vibration_hz=float(rng.uniform(4.0, 15.0)))


def _azimuth_in_sweep(rng: np.random.Generator, pan: Pan, hfov: float) -> float:
    return pan.centre + float(rng.uniform(-1, 1)) * (pan.half_sweep + 0.5 * hfov)


def draw_scene(rng: np.random.Generator, pan: Pan, hfov: float) -> Scene:
    cam_h = float(rng.uniform(3.0, 12.0))
    buildings = []
    for _ in range(int(rng.integers(0, 11))):
        r = _log_uniform(rng, 20.0, 300.0)
        buildings.append(Building(
            azimuth=_azimuth_in_sweep(rng, pan, hfov), range=r, width=float(rng.uniform(8, 60)),
            height=float(rng.uniform(cam_h + 1.0, 40.0)), wall=float(rng.uniform(60, 210)),
            shade=float(rng.uniform(-40, 40)), window_dx=float(rng.uniform(2.5, 4.5)),
            window_dy=float(rng.uniform(2.8, 3.6)), window_fill=float(rng.uniform(0.3, 0.7)),
            glass=float(rng.uniform(30, 120)), lit_share=float(rng.uniform(0, 0.3))))
    buildings.sort(key=lambda b: -b.range)
    trees = []
    for _ in range(int(rng.integers(0, 13))):
        r = _log_uniform(rng, 8.0, 90.0)
        trees.append(Tree(
            azimuth=_azimuth_in_sweep(rng, pan, hfov), range=r, crown_radius=float(rng.uniform(1.5, 5.0)),
            trunk_height=float(rng.uniform(1.0, 6.0)), leaves=float(rng.uniform(35, 110)),
            sway=float(rng.uniform(0.02, 0.3)), sway_hz=float(rng.uniform(0.3, 1.5)),
            phase=float(rng.uniform(0, 2 * math.pi))))
    trees.sort(key=lambda t: -t.range)
    horizon = float(rng.uniform(150, 235))
    return Scene(camera_height=cam_h, sky_horizon=horizon, sky_zenith=horizon - float(rng.uniform(0, 70)),
                 cloud_cover=float(rng.uniform(0.0, 0.8)),
                 cloud_contrast=float(rng.uniform(-60, 40)), cloud_drift=float(rng.uniform(-0.2, 0.2)) * DEG,
                 ground=float(rng.uniform(50, 140)), ridge=float(rng.uniform(50, 130)),
                 buildings=tuple(buildings), trees=tuple(trees))


def _direction(bearing: float, elevation: float) -> np.ndarray:
    return np.array([math.cos(elevation) * math.cos(bearing), math.cos(elevation) * math.sin(bearing),
                     math.sin(elevation)])


def draw_drone(rng: np.random.Generator, optics: Optics, pan: Pan, duration: float, cam_h: float,
               focal: float, vfov: float) -> tuple[Flyer, float]:
    """The drone's flight, through a point in view at t_through (the pan is phased to look there).

    Returns the flight and the pan's angle at t_through (the drone's bearing plus an offset within the view).
    """
    speed = _log_uniform(rng, 0.5, 15.0)
    span_px = _log_uniform(rng, 4.0, 40.0)
    rng_m = DRONE_SPAN_M * focal / span_px
    bearing = pan.centre + float(rng.uniform(-1, 1)) * pan.half_sweep
    elevation = optics.tilt + float(rng.uniform(-0.4, 0.4)) * vfov
    elevation = max(elevation, math.asin(max(-0.99, (0.5 - cam_h) / rng_m)))  # at least 0.5 m above ground
    through = rng_m * _direction(bearing, elevation)
    los_angle = float(rng.uniform(20, 160)) * DEG * float(rng.choice([-1, 1]))
    climb = float(rng.uniform(-15, 15)) * DEG
    velocity = speed * _direction(bearing + los_angle, climb)
    drone = Flyer(through=tuple(float(x) for x in through), t_through=float(rng.uniform(0.3, 0.7)) * duration,
                  velocity=tuple(float(x) for x in velocity), luma=float(rng.uniform(20, 100)),
                  size=DRONE_SPAN_M, rotor_alpha=float(rng.uniform(0.2, 0.45)),
                  weave=float(rng.uniform(0.0, 0.15)))
    look = bearing + float(rng.uniform(-0.3, 0.3)) * optics.hfov
    return drone, look


def _bird(rng: np.random.Generator, through: np.ndarray, t: float, velocity: np.ndarray) -> Flyer:
    return Flyer(through=tuple(float(x) for x in through), t_through=t, velocity=tuple(float(x) for x in velocity),
                 luma=float(rng.uniform(25, 120)), size=float(rng.uniform(0.2, 0.9)),
                 flap_hz=float(rng.uniform(2.5, 9.0)), flap_phase=float(rng.uniform(0, 2 * math.pi)),
                 glide_share=float(rng.uniform(0.0, 0.5)), weave=float(rng.uniform(0.0, 0.5)))


def draw_birds(rng: np.random.Generator, optics: Optics, pan: Pan, duration: float, cam_h: float,
               vfov: float, drone: Flyer | None) -> tuple[tuple[Flyer, ...], int]:
    birds: list[Flyer] = []
    for _ in range(int(rng.poisson(1.3))):
        r = _log_uniform(rng, 10.0, 120.0)
        el = optics.tilt + float(rng.uniform(-0.5, 0.5)) * vfov
        el = max(el, math.asin(max(-0.99, (2.0 - cam_h) / r)))
        centre = r * _direction(_azimuth_in_sweep(rng, pan, optics.hfov), el)
        heading = float(rng.uniform(-math.pi, math.pi))
        v = float(rng.uniform(4.0, 14.0)) * _direction(heading, float(rng.uniform(-10, 10)) * DEG)
        t = float(rng.uniform(0, duration))
        for _ in range(int(rng.integers(1, 8))):
            birds.append(_bird(rng, centre + rng.normal(0, 1.5, 3), t, v * float(rng.uniform(0.9, 1.1))))
    near = 0
    if drone is not None and rng.random() < 0.4:
        # a flock beside the drone, flying at about its angular rate: the same velocity scaled by the range ratio
        through = np.array(drone.through)
        r = float(np.linalg.norm(through))
        for _ in range(int(rng.integers(1, 5))):
            ratio = float(rng.uniform(0.7, 3.0))
            offset = rng.normal(0, 1, 3)
            offset -= offset.dot(through) / r**2 * through
            offset *= float(rng.uniform(1.0, 6.0)) * DEG * r / max(np.linalg.norm(offset), 1e-9)
            p = (through + offset) * ratio
            p[2] = max(p[2], 1.5 - cam_h)
            v = np.array(drone.velocity) * ratio * float(rng.uniform(0.8, 1.2))
            birds.append(_bird(rng, p, drone.t_through, v))
            near += 1
    return tuple(birds), near


# The drone's flight: "line" straight at 0.5-15 m/s; "slow" straight at 0.02-0.3 m/s; "hover" still; "turning"
# circling at 0.3-3 m/s on a radius of 1-6 m (what a cued camera and a loitering intruder give the detector)
MOTIONS = ("line", "slow", "hover", "turning")


def with_motion(drone: Flyer, motion: str, rng: np.random.Generator) -> Flyer:
    """The drawn flight with its speed (and turn) redrawn for `motion`, through the same point at the same time."""
    if motion == "line":
        return drone
    v = np.array(drone.velocity)
    direction = v / max(float(np.linalg.norm(v)), 1e-9)
    speed, turn = 0.0, 0.0
    if motion == "slow":
        speed = _log_uniform(rng, 0.02, 0.3)
    elif motion == "turning":
        speed = _log_uniform(rng, 0.3, 3.0)
        turn = speed / float(rng.uniform(1.0, 6.0)) * float(rng.choice([-1, 1]))
    elif motion != "hover":
        raise ValueError(f"motion: {motion!r} is none of {', '.join(MOTIONS)}")
    return Flyer(**{**asdict(drone), "velocity": tuple(float(x) for x in speed * direction), "turn_rate": turn})


def draw_clip(seed: int, kind: str, width: int = 1280, height: int = 720, fps: float = 15.0,
              duration: float | None = None, motion: str = "line") -> ClipParams:
    if kind not in ("encounter", "clutter"):
        raise ValueError(f"kind: {kind!r} is neither 'encounter' nor 'clutter'")
    if motion not in MOTIONS:
        raise ValueError(f"motion: {motion!r} is none of {', '.join(MOTIONS)}")
    if duration is None:
        duration = 20.0 if kind == "encounter" else 60.0

    def stream(k: int) -> np.random.Generator:
        return np.random.default_rng([seed, k])

    optics = draw_optics(stream(1), width, height)
    focal = 0.5 * width / math.tan(0.5 * optics.hfov)
    vfov = 2.0 * math.atan(0.5 * height / focal)
    pan = draw_pan(stream(2))
    drone = None
    if kind == "encounter":
        drone, look = draw_drone(stream(3), optics, pan, duration, draw_scene(stream(4), pan, optics.hfov)
                                 .camera_height, focal, vfov)
        drone = with_motion(drone, motion, stream(9))
        pan = phase_pan_to(pan, look, drone.t_through, stream(5))
    scene = draw_scene(stream(4), pan, optics.hfov)
    birds, near = draw_birds(stream(6), optics, pan, duration, scene.camera_height, vfov, drone)
    return ClipParams(seed=seed, kind=kind, width=width, height=height, fps=fps, duration=duration,
                      video_start=float(stream(7).uniform(100.0, 10000.0)), optics=optics,
                      sensor=draw_sensor(stream(8), duration), pan=pan, scene=scene, drone=drone,
                      birds=birds, birds_near_drone=near, motion=motion)


def phase_pan_to(pan: Pan, look: float, t: float, rng: np.random.Generator) -> Pan:
    """The same sweep, phased so that it passes the angle `look` at time t (rising or falling at random)."""
    period = 4.0 * pan.half_sweep / pan.rate
    s = min(max((look - pan.centre) / pan.half_sweep, -1.0), 1.0)  # tri value wanted
    x = 0.25 * (s + 1.0)  # rising half: tri(x) = 4x - 1 on x in [0, 0.5]
    if rng.random() < 0.5:
        x = 1.0 - x  # falling half
    phase = (x * period - t) % period
    return Pan(**{**asdict(pan), "phase": phase})
