"""Rendered clips with known truth, for scoring a detector offline: a camera sweeping on the paper's
triangular schedule (eq. 3) over a seeded scene, a drone flying a straight pass through its sweep (or
no drone), each frame optionally through a real H.264 encoder and decoder (libx264 via PyAV), so the
detector sees the codec's artefacts as it does on a camera's stream.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from segame_common.pan_schedule import PanSchedule

from ..world.objects import Clutter, Drone, Prism
from .frame import Exposure, FrameTruth, render_frame
from .pinhole import PinholeCamera


@dataclass(frozen=True)
class PassSpec:
    """A drone pass: it crosses the ray at `bearing` from the camera, `range` [m] away, at `altitude` [m],
    `speed` [m/s], heading `crossing` [rad] relative to that ray, centred at `t_mid` [s]; straight, or with
    `turn_rate` its heading turning at that rate (a circle of radius speed / turn_rate through that point)."""

    bearing: float  # [rad]
    range: float  # [m]
    altitude: float  # [m]
    speed: float  # [m/s]
    crossing: float = math.pi / 2  # [rad]
    t_mid: float = 20.0  # [s]
    turn_rate: float = 0.0  # [rad/s] CCW; 0: straight

    def position(self, mount: tuple[float, float, float], t: float) -> np.ndarray:
        centre = np.array([mount[0] + self.range * math.cos(self.bearing),
                           mount[1] + self.range * math.sin(self.bearing), self.altitude])
        heading = self.bearing + self.crossing
        if self.turn_rate:  # the integral of the turning velocity
            now = heading + self.turn_rate * (t - self.t_mid)
            r = self.speed / self.turn_rate
            return centre + r * np.array([math.sin(now) - math.sin(heading), math.cos(heading) - math.cos(now), 0.0])
        return centre + (t - self.t_mid) * self.speed * np.array([math.cos(heading), math.sin(heading), 0.0])


@dataclass(frozen=True)
class ClipSpec:
    width: int = 640  # [px]
    height: int = 360
    hfov: float = math.radians(87.0)  # [rad]
    fps: float = 15.0  # [1/s]
    duration: float = 40.0  # [s]
    mount: tuple[float, float, float] = (50.0, 0.5, 4.0)  # [m]
    tilt: float = 0.05  # [rad]
    psi0: float = math.radians(90.0)  # [rad] sweep centre (map frame)
    half_sweep: float = math.radians(40.0)  # [rad]
    pan_rate: float = math.radians(4.0)  # [rad/s] mean |psi'| = 4 half_sweep / T
    sweep_phase: float = 0.0  # [s] the schedule's epoch
    seed: int = 0
    codec: bool = True  # through libx264 and back
    drone: PassSpec | None = None

    @property
    def schedule(self) -> PanSchedule:
        period = 4.0 * abs(self.half_sweep) / self.pan_rate
        return PanSchedule(psi0=self.psi0, half_sweep=self.half_sweep, period=period, epoch=self.sweep_phase)


@dataclass(frozen=True)
class ClipFrame:
    index: int
    time: float  # [s] mid-exposure
    yaw: float  # [rad] true map-frame pan of the camera
    image: np.ndarray  # BGR uint8 (decoded from H.264 when the clip has a codec)
    truth: FrameTruth | None  # None without a drone
    drone: np.ndarray | None  # [m] drone centre


def _codec(spec: ClipSpec):
    import av

    encoder = av.CodecContext.create("libx264", "w")
    encoder.width, encoder.height, encoder.pix_fmt = spec.width, spec.height, "yuv420p"
    encoder.framerate = round(spec.fps)
    encoder.options = {"preset": "ultrafast", "tune": "zerolatency", "crf": "23"}
    decoder = av.CodecContext.create("h264", "r")
    return encoder, decoder


def _roundtrip(encoder, decoder, img: np.ndarray, index: int) -> np.ndarray:
    import av

    frame = av.VideoFrame.from_ndarray(img, format="bgr24")
    frame.pts = index
    out = None
    for packet in encoder.encode(frame):
        for decoded in decoder.decode(packet):
            out = decoded.to_ndarray(format="bgr24")
    if out is None:
        raise RuntimeError("the zero-latency encoder held a frame back")
    return out


def render_clip(spec: ClipSpec, buildings: list[Prism], area: tuple[float, float, float, float]) -> Iterator[ClipFrame]:
    clutter = Clutter(seed=spec.seed, area=area)
    schedule = spec.schedule
    base = PinholeCamera(spec.width, spec.height, spec.hfov, spec.mount, 0.0, spec.tilt)
    codec = _codec(spec) if spec.codec else None
    for k in range(int(spec.duration * spec.fps)):
        t = k / spec.fps
        yaw = schedule.angle(t)
        cam = base.with_pose(yaw)
        position = spec.drone.position(spec.mount, t) if spec.drone is not None else None
        drone = Drone(position) if position is not None else None
        img, truth = render_frame(cam, t, buildings, drone, clutter, Exposure(1.0 / 60.0, schedule.rate(t)),
                                  frame_seed=k)
        if codec is not None:
            img = _roundtrip(*codec, img, k)
        yield ClipFrame(k, t, yaw, img, truth, position)
