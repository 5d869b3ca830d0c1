"""Does the pan log agree with the video? A cheap registration of frame pairs against the log's increments.

A camera on a fixed mount only rotates, so between two frames the image shifts sideways by about
focal x (the pan's increment) at the optical axis; a pan log whose sign is flipped (a driver that reports
clockwise), whose unit is wrong (degrees read as radians) or whose clock is offset (a wrong --video-start)
moves the background model against the image, and every edge becomes a proposal. The check takes frame
pairs `stride` frames apart, shrinks them to about SMALL_WIDTH px, finds their shift by phase correlation
(textured pairs only: open sky gives no answer) and compares it with the shift that the log's pans at the
two frame times predict through the detector's own geometry. Its verdict names what disagrees: the sign,
the rate (the image over the log), or the time offset that fits best.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from .intrinsics import CameraGeometry

SMALL_WIDTH = 320  # [px] the registration's image width
MIN_RESPONSE = 0.05  # [-] phase correlation's peak: less is no answer (sky, a scene change)
MIN_SHIFT = 1.0  # [full-resolution px] pairs whose predicted and measured shifts are both smaller say nothing
MIN_PAIRS = 6  # [-] moving, textured pairs needed for a verdict
MAX_LAG = 1.5  # [s] the time offsets tried
LAG_STEP = 1.0 / 15.0  # [s]
LAG_PAIRS = 60  # the newest pairs the offset is fitted on


@dataclass(frozen=True)
class PanVerdict:
    pairs: int  # moving, textured pairs judged
    agree: float  # [-] share of them whose image shift has the log's sign
    rate_ratio: float  # [-] the image's shift over the log's (median); 1 when they agree
    lag: float  # [s] the offset of the log's clock that fits the image best (0: none better than 0)

    def error(self) -> str | None:
        """The contradiction that makes the log unusable, in one line, or None."""
        if self.agree < 0.25:
            against = self.pairs - round(self.agree * self.pairs)
            return (f"pan_rad: the video turns the opposite way to the pan log ({against} of {self.pairs} frame "
                    "pairs): the log must be CCW from +x (map frame); is its sign flipped?")
        if self.agree >= 0.75 and not 0.7 <= self.rate_ratio <= 1.4:
            return (f"pan_rad: the video turns {self.rate_ratio:.2f} times as fast as the pan log says (radians, "
                    "at the intrinsics' zoom level?)")
        return None

    def warning(self) -> str | None:
        """A likely clock offset, with its correction, or None."""
        if self.error() is None and self.lag != 0.0:
            return (f"video-start: the video's motion matches the pan log {self.lag:+.2f} s later than the frame "
                    f"times; add {self.lag:+.2f} s to --video-start (or the stream's latency)")
        return None


class PanCheck:
    """Frame pairs' image shifts against the log, over the last `keep` pairs."""

    def __init__(self, geometry: CameraGeometry, stride: int = 3, keep: int = 200) -> None:
        self.stride = stride
        self._scale = min(1.0, SMALL_WIDTH / geometry.width)
        self._geometry = self.geometry = geometry
        u = np.linspace(0.0, geometry.width - 1.0, 33)
        self._row = np.column_stack([u, np.full_like(u, geometry.cy), np.ones_like(u)])
        weights = np.hanning(35)[1:-1]
        self._row_weights = weights / weights.sum()
        self._window = None
        self._last: tuple[float, np.ndarray] | None = None  # (t, small image) of the last registered frame
        self._count = 0
        self.pairs: deque = deque(maxlen=keep)  # (t0, t1, measured shift [px])

    def add(self, gray: np.ndarray, t: float) -> None:
        """A frame (grey levels) captured at t [s]; every stride-th one is registered to the one stride before."""
        self._count += 1
        if (self._count - 1) % self.stride:
            return
        h, w = gray.shape
        small = cv2.resize(gray, (max(16, round(w * self._scale)), max(16, round(h * self._scale))),
                           interpolation=cv2.INTER_AREA).astype(np.float32)
        if self._window is None or self._window.shape != small.shape:
            self._window = cv2.createHanningWindow(small.shape[::-1], cv2.CV_32F)
            self._last = None
        if self._last is not None:
            t0, before = self._last
            (dx, _), response = cv2.phaseCorrelate(before, small, self._window)
            if response >= MIN_RESPONSE and t > t0:
                self.pairs.append((t0, t, dx / self._scale))
        self._last = (t, small)

    def predicted(self, pan_at: Callable[[float], float | None], t0: float, t1: float) -> float | None:
        """The sideways shift [px] that the log's pans at t0 and t1 give, averaged along the middle row with the
        weights of the registration's window (a rotation moves the image's sides further than its middle)."""
        a, b = pan_at(t0), pan_at(t1)
        if a is None or b is None:
            return None
        g = self._geometry
        moved = self._row @ g.homography(a, b).T
        return float(np.dot(self._row_weights, moved[:, 0] / moved[:, 2] - self._row[:, 0]))

    def verdict(self, pan_at: Callable[[float], float | None], pairs: list | None = None) -> PanVerdict | None:
        """None until MIN_PAIRS moving, textured pairs have been seen; over `pairs` (a copy of `self.pairs` taken
        on the thread that adds them) when given."""
        rows = []
        for t0, t1, measured in self.pairs if pairs is None else pairs:
            predicted = self.predicted(pan_at, t0, t1)
            if predicted is not None and max(abs(predicted), abs(measured)) >= MIN_SHIFT:
                rows.append((t0, t1, measured, predicted))
        if len(rows) < MIN_PAIRS:
            return None
        measured, predicted = np.array([r[2] for r in rows]), np.array([r[3] for r in rows])
        agree = float(np.mean(np.sign(measured) == np.sign(predicted)))
        moving = np.abs(predicted) >= MIN_SHIFT
        ratio = float(np.median(measured[moving] / predicted[moving])) if moving.any() else math.inf
        return PanVerdict(len(rows), agree, ratio, self._lag(pan_at, rows[-LAG_PAIRS:]))

    def _lag(self, pan_at: Callable[[float], float | None], rows: list) -> float:
        """The offset L of the log's clock (the frame at t was at pan_at(t + L)) that fits the measured shifts
        best, when it fits clearly better than none: the pan's rate must change (a reversal) for it to show."""
        def cost(lag: float) -> float:
            errors = [abs(m - p) for t0, t1, m, _ in rows
                      if (p := self.predicted(pan_at, t0 + lag, t1 + lag)) is not None]
            # the mean, not the median: only the pairs around a reversal tell one offset from another
            return float(np.mean(errors)) if len(errors) >= MIN_PAIRS else math.inf

        lags = np.arange(-MAX_LAG, MAX_LAG + 1e-9, LAG_STEP)
        costs = np.array([cost(float(lag)) for lag in lags])
        best = int(np.argmin(costs + 1e-3 * np.abs(lags)))  # of lags that fit alike (a periodic sweep), the least
        at_zero = cost(0.0)
        if abs(lags[best]) >= 2 * LAG_STEP and costs[best] < 0.5 * at_zero - 0.2:
            return float(lags[best])
        return 0.0
