"""A clip: frames of the panorama and the flyers through the sensor and codec, with its pan log and truth.

Clip time t runs from 0 at the first frame (frame k at k / fps); the pan log's clock is clip time plus
params.video_start. A frame's time is the middle of the exposure of its middle row; under a rolling shutter
row i is read (i - (H - 1) / 2) / H * readout later.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np
import yaml

from .camera import Camera
from .flyers import FlyerRenderer, Footprint, position
from .panorama import Panorama
from .params import ClipParams, triangle_pan

TRUTH_HEADER = ("time_s", "bearing_rad", "elevation_rad", "u_px", "v_px", "span_px", "in_view")
NOISE_PAD = (61, 97)


@dataclass
class TruthRow:
    time_s: float
    bearing_rad: float
    elevation_rad: float
    u_px: float
    v_px: float
    span_px: float
    in_view: int

    def as_csv(self) -> list[str]:
        return [f"{self.time_s:.6f}", f"{self.bearing_rad:.7f}", f"{self.elevation_rad:.7f}", f"{self.u_px:.3f}",
                f"{self.v_px:.3f}", f"{self.span_px:.3f}", str(self.in_view)]


def camera_of(p: ClipParams) -> Camera:
    o = p.optics
    return Camera.from_hfov(p.width, p.height, o.hfov, o.tilt, o.principal_offset, o.distortion)


class ClipRenderer:
    """Renders frame k of a clip (pre-codec, uint8) and its truth row; frames are independent of each other."""

    def __init__(self, params: ClipParams):
        self.p = params
        self.camera = camera_of(params)
        self.pano = Panorama(params, self.camera)
        o = params.optics
        self.flyers = FlyerRenderer(self.camera, self.yaw_at, o.readout, o.exposure)
        H, W = params.height, params.width
        self.row_offsets = ((np.arange(H) - 0.5 * (H - 1)) / H * o.readout)[:, None]
        noise_rng = np.random.default_rng([params.seed, 60])
        self.noise = noise_rng.standard_normal((H + NOISE_PAD[0], W + NOISE_PAD[1])).astype(np.float32)
        yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
        r2 = ((xx - 0.5 * W) ** 2 + (yy - 0.5 * H) ** 2) / (0.25 * (W * W + H * H))
        self.vignette = (1.0 - params.sensor.vignetting * r2).astype(np.float32)
        self.vib_phase = float(np.random.default_rng([params.seed, 61]).uniform(0, 2 * math.pi))

    # ---- the camera's true yaw ------------------------------------------------------------------------
    def yaw_at(self, t: float | np.ndarray) -> np.ndarray | float:
        pan = self.p.pan
        shake = pan.vibration * np.sin(2 * math.pi * pan.vibration_hz * np.asarray(t) + self.vib_phase)
        y = triangle_pan(pan, t) + shake
        return float(y) if np.ndim(y) == 0 else y

    def frame_time(self, k: int) -> float:
        return k / self.p.fps

    def gain(self, k: int, t: float) -> float:
        s = self.p.sensor
        g = 1.0
        for t_step, ratio in s.exposure_steps:
            g *= ratio ** min(max((t - t_step) / 0.4, 0.0), 1.0)  # auto exposure ramps over 0.4 s
        return g * (1.0 + s.flicker * float(np.random.default_rng([self.p.seed, 70, k]).standard_normal()))

    # ---- one frame ------------------------------------------------------------------------------------
    def render(self, k: int, with_flyers: bool = True, with_drone: bool = True, noise: bool = True
               ) -> tuple[np.ndarray, TruthRow]:
        p = self.p
        t = self.frame_time(k)
        yaw_rows = np.asarray(self.yaw_at(t + self.row_offsets), dtype=np.float64).reshape(-1, 1)
        img = self.pano.render(yaw_rows, t)
        blur = p.pan.rate * p.optics.exposure * self.camera.focal_px
        if blur >= 1.5:  # the pan smears the background along the rows during the exposure
            img = cv2.blur(img, (int(round(blur)), 1))
        rng = np.random.default_rng([p.seed, 80, k])

        def visibility(rows: slice, cols: slice, t_img: float, distance: float) -> np.ndarray:
            return self.pano.visibility(yaw_rows, rows, cols, t_img, distance)

        if with_flyers:
            for bird in p.birds:
                self.flyers.draw(img, bird, t, False, rng, visibility)
        fp = None
        if p.drone is not None and with_drone:
            fp = self.flyers.draw(img, p.drone, t, True, rng, visibility)
        elif p.drone is not None:
            fp = self.flyers.footprint(p.drone, t, True)
        truth = self.truth(k, fp, yaw_rows)
        img = img * self.vignette * np.float32(self.gain(k, t))
        if noise:
            s = p.sensor
            nr = np.random.default_rng([p.seed, 90, k])
            oy, ox = int(nr.integers(0, NOISE_PAD[0])), int(nr.integers(0, NOISE_PAD[1]))
            sigma = np.sqrt(np.float32(s.read_noise**2) + np.float32(s.shot_gain) * np.clip(img, 0, None))
            img = img + sigma * self.noise[oy:oy + p.height, ox:ox + p.width]
        out = np.clip(img + 0.5, 0, 255).astype(np.uint8)
        if noise and p.sensor.jpeg_quality:
            ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, p.sensor.jpeg_quality])
            out = cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)
        return out, truth

    def truth(self, k: int, fp: Footprint | None, yaw_rows: np.ndarray) -> TruthRow:
        p = self.p
        t = self.frame_time(k)
        nan = float("nan")
        if p.drone is None:
            return TruthRow(p.video_start + t, nan, nan, nan, nan, nan, 0)
        d = position(p.drone, t)
        bearing = math.atan2(d[1], d[0])
        elevation = math.atan2(d[2], math.hypot(d[0], d[1]))
        if fp is None:
            return TruthRow(p.video_start + t, bearing, elevation, nan, nan, nan, 0)
        inside = -0.5 <= fp.u < p.width - 0.5 and -0.5 <= fp.v < p.height - 0.5
        visible = False
        if inside:
            r, c = int(round(fp.v)), int(round(fp.u))
            visible = float(self.pano.visibility(yaw_rows, slice(r, r + 1), slice(c, c + 1), fp.t_image,
                                                 fp.distance)[0, 0]) >= 0.5
        return TruthRow(p.video_start + t, bearing, elevation, fp.u, fp.v, fp.span_px, int(inside and visible))

    def frame_count(self) -> int:
        return int(round(self.p.duration * self.p.fps))


# ---- files ------------------------------------------------------------------------------------------------
def pan_log_rows(p: ClipParams) -> list[tuple[float, float]]:
    """(time_s on the log's clock, reported pan [rad]) from 1 s before the first frame to 1 s after the last."""
    pan = p.pan
    rng = np.random.default_rng([p.seed, 100])
    n = int(math.ceil((p.duration + 2.0) * pan.state_rate))
    stamps = -1.0 + np.arange(n) / pan.state_rate + rng.normal(0, pan.stamp_jitter, n) if pan.stamp_jitter else \
        -1.0 + np.arange(n) / pan.state_rate
    stamps = np.sort(stamps)
    value = triangle_pan(pan, stamps - pan.latency)
    if pan.quantum > 0:
        value = np.round(value / pan.quantum) * pan.quantum
    return [(p.video_start + float(s), float(v)) for s, v in zip(stamps, value, strict=True)]


def intrinsics_doc(p: ClipParams) -> dict:
    cam = camera_of(p)
    return {"width": p.width, "height": p.height, "hfov_by_zoom": [float(p.optics.hfov)],
            "principal_point": [float(cam.cx), float(cam.cy)],
            "distortion": [float(d) for d in p.optics.distortion], "tilt": float(p.optics.tilt)}


class H264Writer:
    def __init__(self, path: Path, p: ClipParams):
        self.container = av.open(str(path), "w", format="mp4")
        self.stream = self.container.add_stream("libx264", rate=Fraction(p.fps).limit_denominator(1000))
        self.stream.width, self.stream.height = p.width, p.height
        self.stream.pix_fmt = "yuv420p"
        self.stream.options = {"crf": str(p.sensor.crf), "preset": "veryfast", "g": str(int(2 * p.fps))}
        self.chroma = np.full((p.height // 2, p.width), 128, np.uint8)  # grey: U and V planes, H/4 rows each

    def write(self, grey: np.ndarray) -> None:
        frame = av.VideoFrame.from_ndarray(np.vstack([grey, self.chroma]), format="yuv420p")
        for packet in self.stream.encode(frame):
            self.container.mux(packet)

    def close(self) -> None:
        for packet in self.stream.encode():
            self.container.mux(packet)
        self.container.close()


def write_clip(p: ClipParams, out_dir: Path) -> Path:
    """video.mp4, pan.csv, intrinsics.yaml, truth.csv and meta.json of one clip in out_dir."""
    out_dir.mkdir(parents=True, exist_ok=True)
    r = ClipRenderer(p)
    with open(out_dir / "pan.csv", "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["time_s", "pan_rad"])
        w.writerows([f"{t:.6f}", f"{v:.8f}"] for t, v in pan_log_rows(p))
    (out_dir / "intrinsics.yaml").write_text(yaml.safe_dump(intrinsics_doc(p), sort_keys=False))
    video = H264Writer(out_dir / "video.mp4.part", p)
    rows = []
    for k in range(r.frame_count()):
        img, truth = r.render(k)
        video.write(img)
        rows.append(truth)
    video.close()
    (out_dir / "video.mp4.part").rename(out_dir / "video.mp4")
    with open(out_dir / "truth.csv", "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(TRUTH_HEADER)
        w.writerows(row.as_csv() for row in rows)
    meta = {"generator": "segame_scenegen", "video_start_s": p.video_start, "frames": r.frame_count(),
            "params": p.to_json()}
    (out_dir / "meta.json").write_text(json.dumps(meta, indent=1))
    return out_dir
