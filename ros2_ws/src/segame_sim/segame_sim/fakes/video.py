"""Video of a fake PTZ camera, rendered at the pan its own axis model reports, served as a Reolink serves it.

One pan model per camera: the angle the HTTP API reports is the angle each frame is rendered at, taken
at the instant the frame is drawn. Served like an RLC-823A: HTTP-FLV H.264 at
`/flv?port=1935&app=bcs&stream=channel0_main.bcs&user=U&password=P` (the camera's own URL scheme, password
in the query as its firmware wants it) and JPEG snapshots at `/cgi-bin/api.cgi?cmd=Snap&channel=0`.
Each frame's truth goes to a CSV log (columns in TRUTH_COLUMNS; docs/ptz.md).
"""

from __future__ import annotations

import csv
import math
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from fractions import Fraction
from pathlib import Path

import cv2
import numpy as np

from ..render.frame import Exposure, FrameTruth, render_frame
from ..render.pinhole import PinholeCamera
from ..world.objects import Drone
from ..world.site import World
from .pan_model import PanModel

TRUTH_COLUMNS = ("stream", "frame", "time_s", "pan_deg", "yaw_rad", "status", "u_px", "v_px", "size_px", "range_m")
FLV_START_KEY = "segame_stream_start"  # onMetaData: the wall-clock instant [s] FLV timestamp 0 stands for
MAX_STREAM_SECONDS = 3600.0  # one client's stream ends after this, so no serving thread runs unbounded


@dataclass(frozen=True)
class VideoConfig:
    mount: tuple[float, float, float]  # camera centre, map frame [m]
    home_heading: float  # map heading of camera pan 0 [rad]
    clockwise: bool = True  # camera pan grows clockwise seen from above (Reolink)
    width: int = 640  # [px]
    height: int = 360
    fps: float = 15.0
    hfov: float = math.radians(87.0)  # [rad] nominal wide end
    tilt: float = 0.0  # [rad]
    exposure: float = 1.0 / 60.0  # [s]
    seed: int = 0


class CameraVideo:
    def __init__(self, config: VideoConfig, world: World, model: PanModel,
                 drone_at: Callable[[float], Drone | None] = lambda t: None, truth_log: Path | None = None,
                 on_truth: Callable[[int, int, float, float, FrameTruth | None], None] | None = None) -> None:
        self.config, self.world, self.model, self.drone_at = config, world, model, drone_at
        self.on_truth = on_truth  # (stream, frame, time [s], map yaw [rad], truth) of every frame drawn
        self._clutter = world.clutter(config.seed)
        self._lock = threading.Lock()
        self._streams = 0
        self.active_streams = 0  # clients being served now
        self._render_lock = threading.Lock()
        self._drawn: tuple[int, np.ndarray, float, float, FrameTruth | None] | None = None  # the newest tick's frame
        self._epoch = time.monotonic()  # [s] camera tick k is at _epoch + k / fps
        self.renders = 0  # frames rendered (one per tick served, whatever the number of clients)
        self._log = self._log_file = None
        self._open_log(truth_log)

    def _open_log(self, truth_log: Path | None) -> None:
        """Truth rows to `truth_log` from now on (a fresh file with its header; the last one closed); None: none."""
        with self._lock:
            if self._log_file is not None:
                self._log_file.close()
            self._log = self._log_file = None
            if truth_log is not None:
                self._log_file = open(truth_log, "w", newline="")  # noqa: SIM115 - kept open until the next flight
                self._log = csv.writer(self._log_file)
                self._log.writerow(TRUTH_COLUMNS)
                self._log_file.flush()

    def new_flight(self, seed: int, truth_log: Path | None) -> None:
        """The next flight's world, as a sim started afresh with `seed` would draw it: its clutter and noise, and its
        truth log."""
        with self._render_lock:
            self.config = replace(self.config, seed=seed)
            self._clutter = self.world.clutter(seed)
            self._drawn = None
        self._open_log(truth_log)

    def move(self, mount: tuple[float, float, float]) -> None:
        """The camera re-installed at `mount` [m] with its home heading kept (a new plan's placement)."""
        with self._render_lock:
            self.config = replace(self.config, mount=tuple(float(x) for x in mount))
            self._drawn = None

    def _camera(self, pan_deg: float) -> PinholeCamera:
        c = self.config
        sign = -1.0 if c.clockwise else 1.0
        return PinholeCamera(c.width, c.height, c.hfov, c.mount, c.home_heading + sign * math.radians(pan_deg),
                             c.tilt)

    def _tick_frame(self, tick: int) -> tuple[np.ndarray, float, float, FrameTruth | None]:
        """The frame of camera tick `tick` (or a later one already drawn): rendered once, whichever client asks
        first, and shared by every client of the camera (each encodes it on its own). (image, instant [s],
        map yaw [rad], truth)."""
        with self._render_lock:  # the other clients of this tick wait for its one render
            if self._drawn is not None and self._drawn[0] >= tick:
                return self._drawn[1:]
            c = self.config
            t = self.model.clock()
            pan, velocity = self.model.state()
            cam = self._camera(pan)
            rate = (-1.0 if c.clockwise else 1.0) * math.radians(velocity)
            img, truth = render_frame(cam, t, list(self.world.buildings), self.drone_at(t), self._clutter,
                                      Exposure(c.exposure, rate), frame_seed=tick)
            img.flags.writeable = False  # shared by every client's encoder
            self._drawn = (tick, img, t, cam.yaw, truth)
            self.renders += 1
            return self._drawn[1:]

    def _report(self, stream: int, index: int, t: float, yaw: float, truth: FrameTruth | None) -> None:
        """One client's frame to the truth topic and log (its stream id and index: what it was sent)."""
        if self.on_truth is not None:
            self.on_truth(stream, index, t, yaw, truth)
        if self._log is not None:
            pan = math.degrees((self.config.home_heading - yaw) * (1.0 if self.config.clockwise else -1.0))
            row = [stream, index, f"{t:.6f}", f"{pan:.6f}", f"{yaw:.9f}"]
            row += (["none", "", "", "", ""] if truth is None else
                    [truth.status, f"{truth.u:.3f}", f"{truth.v:.3f}", f"{truth.size:.3f}", f"{truth.range:.3f}"])
            with self._lock:
                if self._log is not None:  # a new flight may have closed it meanwhile
                    self._log.writerow(row)
                    self._log_file.flush()

    def frame(self, stream: int, index: int) -> tuple[np.ndarray, float]:
        """The frame the camera sees now (the current tick's), and the instant it shows [s, the axis' clock];
        its truth is logged under (stream, index)."""
        img, t, yaw, truth = self._tick_frame(self._tick_now())
        self._report(stream, index, t, yaw, truth)
        return img, t

    def _tick_now(self) -> int:
        return math.floor((time.monotonic() - self._epoch) * self.config.fps)

    def snapshot_jpeg(self) -> bytes:
        ok, data = cv2.imencode(".jpg", self.frame(0, 0)[0], [cv2.IMWRITE_JPEG_QUALITY, 90])
        return data.tobytes() if ok else b""

    def paced_frames(self, stop: threading.Event, closed: Callable[[], bool],
                     limit: float = MAX_STREAM_SECONDS) -> Iterator[tuple[int, np.ndarray, float]]:
        """(index, frame, its instant [s]) of one client's stream on the camera's ticks (the configured rate,
        one render per tick for all clients), until `stop`, `closed()` or `limit` seconds; a tick the client
        was too late for is skipped. The client counts in `active_streams` meanwhile."""
        with self._lock:
            self._streams += 1
            self.active_streams += 1
            stream_id = self._streams
        period, start, sent = 1.0 / self.config.fps, time.monotonic(), 0
        tick = self._tick_now() + 1
        try:
            while not stop.is_set() and not closed() and time.monotonic() - start < limit:
                time.sleep(max(0.0, self._epoch + tick * period - time.monotonic()))
                image, t, yaw, truth = self._tick_frame(tick)
                self._report(stream_id, sent, t, yaw, truth)
                yield sent, image, t
                sent += 1
                tick = max(tick + 1, self._tick_now() + 1)
        finally:
            with self._lock:
                self.active_streams -= 1

    def stream_flv(self, wfile, stop: threading.Event) -> int:
        """H.264 in FLV to `wfile` at the configured rate until the client hangs up; frames sent.

        Each frame's FLV timestamp is its render instant in ms after the stream's start, as a camera stamps
        its capture instants; the start itself [s, wall clock] is stated in the stream's onMetaData as
        FLV_START_KEY (a real camera states none: docs/detector.md says how a reader maps it then)."""
        import av

        sink = _Sink(wfile)
        # flush_packets: every packet leaves at once (AVIO would hold 32 KiB, seconds of a small stream)
        container = av.open(sink, mode="w", format="flv", options={"flush_packets": "1"})
        start = self.model.clock()  # every frame of this stream is drawn at or after it
        container.metadata[FLV_START_KEY] = f"{start:.6f}"
        video = container.add_stream("libx264", rate=round(self.config.fps), options=h264_options(self.config.fps))
        video.width, video.height, video.pix_fmt = self.config.width, self.config.height, "yuv420p"
        video.time_base = Fraction(1, 1000)
        video.codec_context.time_base = Fraction(1, 1000)
        sent, last = 0, -1
        try:
            for index, image, t in self.paced_frames(stop, lambda: sink.closed):
                frame = av.VideoFrame.from_ndarray(image, format="bgr24")
                frame.pts = last = max(last + 1, round((t - start) * 1000.0))  # [ms], strictly increasing
                frame.time_base = Fraction(1, 1000)
                for packet in video.encode(frame):
                    container.mux(packet)
                sent = index + 1
        except (OSError, av.error.FFmpegError):
            pass  # the client went away mid-packet
        finally:
            try:
                container.close()
            except (OSError, av.error.FFmpegError):
                pass
        return sent


def h264_options(fps: float) -> dict[str, str]:
    """libx264 as a camera streams: fast, no frame delay, and a keyframe every second (a client decodes from
    the first one it sees, OpenCV's FFmpeg dropping what comes before, so it waits at most a second)."""
    return {"preset": "ultrafast", "tune": "zerolatency", "g": str(max(1, round(fps)))}


class _Sink:
    """A write-only, non-seekable file for PyAV over the HTTP response; remembers a hang-up."""

    def __init__(self, wfile) -> None:
        self._wfile, self.closed = wfile, False

    def write(self, data: bytes) -> int:
        if self.closed:
            raise OSError("client gone")
        try:
            self._wfile.write(data)
            self._wfile.flush()
        except OSError:
            self.closed = True
            raise
        return len(data)

    def seekable(self) -> bool:
        return False
