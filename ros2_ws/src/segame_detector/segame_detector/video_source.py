"""A camera's video stream read on its own thread, newest frame wins, reconnecting with backoff.

OpenCV's FFmpeg backend opens what a Reolink serves (RTSP `rtsp://HOST:554/h264Preview_01_main`,
HTTP-FLV, a file). Opening and reading each have a deadline (OPEN_TIMEOUT, READ_TIMEOUT), so a
camera that stalls mid-stream is a failed read, not a hung thread. A consumer slower than the stream
gets the newest frame; the ones it never took are counted as dropped. The URL is never logged as
given (`redacted` strips user info and query strings, where Reolink URLs carry the password).
"""

from __future__ import annotations

import os
import random
import threading
from collections.abc import Callable
from dataclasses import dataclass
from urllib.parse import urlsplit, urlunsplit

import cv2
import numpy as np

OPEN_TIMEOUT = 5.0  # [s]
READ_TIMEOUT = 3.0  # [s]
MAX_PIXELS = 3840 * 2160  # a larger frame is refused (size cap)
# FFmpeg's defaults probe a live stream for 5 s before the first frame and buffer on top; a detector wants
# the newest frame now (measured on the sim's HTTP-FLV: open 5.1 s with the defaults, 0.3 s with these).
# RTSP over TCP (interleaved): no lost packets smearing frames over a lossy link, and no UDP ports to open
CAPTURE_OPTIONS = "rtsp_transport;tcp|fflags;nobuffer|flags;low_delay|analyzeduration;500000|probesize;32768"


def low_delay_capture() -> None:
    """Set OpenCV's FFmpeg capture options for this process (read when a capture opens) unless the
    operator set their own."""
    os.environ.setdefault("OPENCV_FFMPEG_CAPTURE_OPTIONS", CAPTURE_OPTIONS)


def quiet_opencv() -> None:
    """OpenCV's own warnings (a failed open, a corrupt packet) go to stderr unformatted; the callers here
    report those conditions themselves, in one line."""
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)


def redacted(url: str) -> str:
    """The URL without user info, query or fragment: safe for logs."""
    parts = urlsplit(url)
    host = parts.hostname or ""
    netloc = f"{host}:{parts.port}" if parts.port else host
    return urlunsplit((parts.scheme, netloc, parts.path, "", "")) if parts.scheme else "<file>"


@dataclass(frozen=True)
class Frame:
    image: np.ndarray
    received: float  # [s] clock() when the frame was decoded
    index: int  # frames decoded since the stream (re)opened
    captured: float | None = None  # [s] capture time when the source gives it (an Image stamp)


class VideoSource:
    """Reads `url` until `stop()`; `take()` hands out the newest frame once."""

    def __init__(self, url: str, clock: Callable[[], float], backoff_base: float = 1.0, backoff_max: float = 30.0,
                 log: Callable[[str], None] = lambda s: None) -> None:
        self._url, self._clock, self._log = url, clock, log
        self._backoff_base, self._backoff_max = backoff_base, backoff_max
        self._lock = threading.Lock()
        self._newest: Frame | None = None
        self._stop = threading.Event()
        self.state = "connecting"
        self.detail = ""
        self.decoded = 0
        self.dropped = 0
        self.reconnects = 0
        self._thread = threading.Thread(target=self._run, name="video_source", daemon=True)
        quiet_opencv()
        low_delay_capture()

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout: float = 4.0) -> None:
        self._stop.set()
        self._thread.join(timeout)

    def take(self) -> Frame | None:
        with self._lock:
            frame, self._newest = self._newest, None
        return frame

    def _open(self) -> cv2.VideoCapture:
        params = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, int(OPEN_TIMEOUT * 1000),
                  cv2.CAP_PROP_READ_TIMEOUT_MSEC, int(READ_TIMEOUT * 1000)]
        return cv2.VideoCapture(self._url, cv2.CAP_FFMPEG, params)

    def _run(self) -> None:
        failures = 0
        while not self._stop.is_set():
            self.state, cap = "connecting", self._open()
            index = 0
            if cap.isOpened():
                self.state, self.detail = "streaming", ""
                self._log(f"video: streaming from {redacted(self._url)}")
                index = self._read(cap)
            cap.release()
            if self._stop.is_set():
                break
            failures = 0 if index > 0 else failures + 1
            delay = min(self._backoff_max, self._backoff_base * 2 ** min(failures, 10)) * random.uniform(0.8, 1.0)
            self.reconnects += 1
            self.state = "reconnecting"
            self.detail = (f"stream from {redacted(self._url)} ended after {index} frames; retrying in {delay:.1f} s"
                           if index else f"cannot open {redacted(self._url)}; retrying in {delay:.1f} s")
            self._log(f"video: {self.detail}")
            self._stop.wait(delay)
        self.state = "stopped"

    def _read(self, cap: cv2.VideoCapture) -> int:
        index = 0
        while not self._stop.is_set():
            ok, image = cap.read()
            if not ok or image is None:
                return index
            if image.ndim != 3 or image.shape[0] * image.shape[1] > MAX_PIXELS:
                self.detail = f"frame of shape {image.shape} refused"
                return index
            index += 1
            self.decoded += 1
            with self._lock:
                if self._newest is not None:
                    self.dropped += 1
                self._newest = Frame(image, self._clock(), index)
        return index
