"""A camera's video stream read on its own thread, newest frame wins, reconnecting with backoff.

FFmpeg (through PyAV) opens what a Reolink serves (RTSP `rtsp://HOST:554/h264Preview_01_main`,
HTTP-FLV, a file), and each frame carries its capture time from the stream itself (`CaptureClock`):
on RTSP the RTP timestamp mapped to wall time by the RTCP sender reports (FFmpeg's
`start_time_realtime`, the NTP time of the first report, plus the frame's time after it); on HTTP-FLV
the frame's millisecond timestamp after the stream's start, the start taken from the stream's
onMetaData where the sender states it (FLV_START_KEY, the sim does) and otherwise from the earliest
arrival less timestamp seen (a lower envelope: the offset plus the least delay). So a frame's stamp does
not move with the reader's load. Opening and reading each have a deadline (OPEN_TIMEOUT, READ_TIMEOUT),
so a camera that stalls mid-stream is a failed read, not a hung thread. The reconnect backoff grows only
while the camera cannot be opened: one that answers and then stalls (a slow but live one) is opened again
after the backoff's base. A consumer slower than the stream
gets the newest frame; the ones it never took are counted as dropped. The URL is never logged as given
(`redacted` strips user info and query strings, where Reolink URLs carry the password).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from urllib.parse import urlsplit, urlunsplit

import av
import cv2
import numpy as np
from segame_common.backoff import Backoff

OPEN_TIMEOUT = 5.0  # [s]
# [s] a read with no frame this long is a stalled camera: hang up and reopen. Longer than the gaps of a slow but
# live one (a loaded sim serving 0.3-0.8 frames/s per camera had 3 s gaps; at a 3 s deadline each detector hung up
# and reopened 2-5 times a minute, each costing a probe, a new encoder and the backoff's base)
READ_TIMEOUT = 10.0
MAX_PIXELS = 3840 * 2160  # a larger frame is refused (size cap)
# FFmpeg's defaults probe a live stream for 5 s before the first frame; a detector wants the newest frame now
# (measured on the sim's HTTP-FLV: open 5.1 s with the defaults, 0.3 s with these). No `fflags nobuffer`: it
# drops the packets read while probing, the stream's first keyframe among them, so the decoder waits for the
# next one (a GOP later: at a camera's 1-2 fps under load, longer than READ_TIMEOUT, and the stream is never
# read). RTSP over TCP (interleaved): no lost packets smearing frames over a lossy link, and no UDP ports to open
CAPTURE_OPTIONS = {"rtsp_transport": "tcp", "flags": "low_delay", "analyzeduration": "500000", "probesize": "32768"}
# [s] how long an RTSP stream's frames are held back waiting for its first RTCP sender report (RFC 3550 sends one
# every 5 s at most; FFmpeg's server and Reolink's send the first within a second): until then a frame has no
# capture time, and one stamped on arrival instead would carry the reader's load into its bearing. A camera that
# sends no report in this long is read anyway, its frames unstamped (the detector then uses its frame_latency)
SENDER_REPORT_WAIT = 6.0
FLV_START_KEY = "segame_stream_start"  # onMetaData: wall-clock instant [s] of FLV timestamp 0 (the sim states it)


class CaptureClock:
    """Wall-clock capture time [s] of each frame of one opened stream, from the stream's own timestamps."""

    def __init__(self, container, stream) -> None:
        self._base = float(stream.time_base) if stream.time_base else 0.0
        self._origin: float | None = None  # [s] wall time of pts 0
        self._envelope = False
        realtime = getattr(container, "start_time_realtime", None)
        if container.format.name == "rtsp":
            # RTCP SR: the NTP wall time [us] of the first report, pts counted from it
            self._origin = realtime * 1e-6 if realtime else None
        elif "flv" in container.format.name:
            stated = container.metadata.get(FLV_START_KEY)
            try:
                self._origin = float(stated) if stated is not None else None
            except ValueError:
                self._origin = None
            self._envelope = self._origin is None  # a camera that states no start: the earliest arrival
        self._container = container

    def withholds(self, since_open: float) -> bool:
        """Whether a frame without a capture time, `since_open` [s] after the stream opened, is held back rather
        than handed out unstamped (stamped on arrival, the reader's load in its bearing). Only on a stream that
        states its clock, and only for SENDER_REPORT_WAIT: an RTSP stream before its first RTCP sender report,
        and FFmpeg's RTSP demuxer hands the first keyframe after PLAY out with no pts; after the wait a camera
        that sends no report (or no timestamps) is still read, unstamped."""
        states_clock = self._container.format.name == "rtsp" or (self._origin is not None and not self._envelope)
        return states_clock and since_open < SENDER_REPORT_WAIT

    def captured(self, pts: int | None, arrival: float) -> float | None:
        if pts is None or not self._base:
            return None
        if self._origin is None and self._container.format.name == "rtsp":
            realtime = getattr(self._container, "start_time_realtime", None)  # the first report arrived later
            self._origin = realtime * 1e-6 if realtime else None
        since = pts * self._base
        if self._envelope:
            self._origin = min(self._origin if self._origin is not None else math.inf, arrival - since)
        return None if self._origin is None else self._origin + since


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
    captured: float | None = None  # [s] capture time from the stream (RTP/RTCP, FLV) or an Image stamp


class VideoSource:
    """Reads `url` until `stop()`; `take()` hands out the newest frame once."""

    def __init__(self, url: str, clock: Callable[[], float], backoff_base: float = 1.0, backoff_max: float = 30.0,
                 log: Callable[[str], None] = lambda s: None) -> None:
        self._url, self._clock, self._log = url, clock, log
        self._backoff = Backoff(backoff_base, backoff_max)
        self._lock = threading.Lock()
        self._newest: Frame | None = None
        self._stop = threading.Event()
        self.state = "connecting"
        self.detail = ""
        self.decoded = 0
        self.dropped = 0
        self.unclocked = 0  # frames held back: decoded without a capture time from a stream that states one
        self.reconnects = 0
        self._thread = threading.Thread(target=self._run, name="video_source", daemon=True)
        quiet_opencv()
        av.logging.set_level(av.logging.PANIC)  # the callers report a failed open or read in one line

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout: float = 4.0) -> None:
        self._stop.set()
        self._thread.join(timeout)

    def take(self) -> Frame | None:
        with self._lock:
            frame, self._newest = self._newest, None
        return frame

    def _open(self):
        try:
            return av.open(self._url, options=dict(CAPTURE_OPTIONS), timeout=(OPEN_TIMEOUT, READ_TIMEOUT))
        except (av.error.FFmpegError, OSError, ValueError):
            return None

    def _run(self) -> None:
        while not self._stop.is_set():
            self.state, container = "connecting", self._open()
            index = 0
            if container is not None:
                self._backoff.reset()  # the camera answered: if it then stalls, it is opened again after the base
                self.state, self.detail = "streaming", ""
                self._log(f"video: streaming from {redacted(self._url)}")
                try:
                    index = self._read(container)
                except (av.error.FFmpegError, OSError, ValueError) as exc:
                    self.detail = f"stream error: {type(exc).__name__}"
                finally:
                    container.close()
            if self._stop.is_set():
                break
            delay = self._backoff.next_delay()
            self.reconnects += 1
            self.state = "reconnecting"
            self.detail = (f"stream from {redacted(self._url)} ended after {index} frames; retrying in {delay:.1f} s"
                           if index else f"cannot open {redacted(self._url)}; retrying in {delay:.1f} s")
            self._log(f"video: {self.detail}")
            self._stop.wait(delay)
        self.state = "stopped"

    def _read(self, container) -> int:
        if not container.streams.video:
            self.detail = "no video stream"
            return 0
        stream = container.streams.video[0]
        clock = CaptureClock(container, stream)
        index, opened = 0, self._clock()
        for decoded in container.decode(stream):
            if self._stop.is_set():
                break
            if decoded.width * decoded.height > MAX_PIXELS:
                self.detail = f"frame of {decoded.width}x{decoded.height} refused"
                return index
            arrival = self._clock()
            captured = clock.captured(decoded.pts, arrival)
            index += 1
            self.decoded += 1
            if captured is None and clock.withholds(arrival - opened):
                self.unclocked += 1
                continue
            image = decoded.to_ndarray(format="bgr24")
            with self._lock:
                if self._newest is not None:
                    self.dropped += 1
                self._newest = Frame(image, arrival, index, captured)
        return index
