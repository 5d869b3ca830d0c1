"""Where the camera pointed at an instant: the driver's PtzState readings, interpolated in time.

A frame is placed only between two readings no further apart than `max_gap` or at most `max_lead`
past the newest one (the driver publishes at >= 10 Hz; a larger gap is a driver that stopped, a link
that dropped or a clock that jumped). Otherwise `at` says None and the detector skips the frame: a
sighting is never published from a frame whose pan cannot be placed in time. Pans are unwrapped
between neighbours so interpolation never goes the long way round. `placed` also gives the 1-sigma the
driver stated for the readings either side (PtzState measured_pan_stddev: count quantisation, calibration
scale error, the motion over the reading's exchange) and the pan rate there, which turns an error in the
frame's capture time into one in its pan.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class Placement:
    pan: float  # [rad] map frame
    sigma: float  # [rad] 1-sigma the driver stated, the larger of the two readings either side
    rate: float  # [rad/s] pan rate between them (0 with one reading)


class PanHistory:
    def __init__(self, max_gap: float = 0.3, max_lead: float = 0.15, keep: float = 10.0) -> None:
        self.max_gap, self.max_lead, self.keep = max_gap, max_lead, keep  # [s]
        self._times: deque[float] = deque()
        self._pans: deque[float] = deque()
        self._sigmas: deque[float] = deque()

    def add(self, t: float, pan: float, sigma: float = 0.0) -> None:
        """A reading at t [s] of map-frame pan [rad], its stated 1-sigma [rad]; out-of-order readings are dropped."""
        if not (math.isfinite(t) and math.isfinite(pan)):
            return
        sigma = sigma if math.isfinite(sigma) and sigma > 0.0 else 0.0
        if self._times and t <= self._times[-1]:
            return
        if self._pans:
            pan = self._pans[-1] + (pan - self._pans[-1] + math.pi) % (2 * math.pi) - math.pi
        self._times.append(t)
        self._pans.append(pan)
        self._sigmas.append(sigma)
        while self._times and self._times[0] < t - self.keep:
            self._times.popleft()
            self._pans.popleft()
            self._sigmas.popleft()

    def snapshot(self) -> PanHistory:
        """A copy of the readings (for a reader on another thread)."""
        copy = PanHistory(self.max_gap, self.max_lead, self.keep)
        copy._times, copy._pans, copy._sigmas = deque(self._times), deque(self._pans), deque(self._sigmas)
        return copy

    def clear(self) -> None:
        self._times.clear()
        self._pans.clear()
        self._sigmas.clear()

    @property
    def newest(self) -> float | None:
        return self._times[-1] if self._times else None

    def at(self, t: float) -> float | None:
        """Pan [rad] at t [s], or None when t cannot be placed between trustworthy readings."""
        placed = self.placed(t)
        return None if placed is None else placed.pan

    def placed(self, t: float) -> Placement | None:
        """Pan, its 1-sigma and the pan rate at t [s], or None when t cannot be placed between trustworthy
        readings. The 1-sigma is the larger the driver stated for the two readings either side, and what the
        interpolation may miss: the axis' speed may change between two readings (a level switch, a turn), by as
        much as the rates of this interval and its neighbours spread, and a change of dr at an unknown instant of
        [t0, t1] puts the pan at t up to dr (t - t0) (t1 - t) / (t1 - t0) off the chord."""
        times, pans, sigmas = self._times, self._pans, self._sigmas
        if not times or t < times[0]:
            return None
        i = bisect.bisect_right(times, t)
        if i == len(times):
            if t - times[-1] > self.max_lead:
                return None
            if len(times) >= 2 and times[-1] - times[-2] <= self.max_gap:
                rate = self._rate(len(times) - 1)
                change = abs(rate - self._rate(len(times) - 2)) * (t - times[-1])
                return Placement(pans[-1] + rate * (t - times[-1]), math.hypot(max(sigmas[-1], sigmas[-2]), change),
                                 rate)
            return Placement(pans[-1], sigmas[-1], 0.0)
        t0, t1 = times[i - 1], times[i]
        if t1 - t0 > self.max_gap:
            return None
        rate = self._rate(i)
        rates = (self._rate(i - 1), rate, self._rate(i + 1))
        change = (max(rates) - min(rates)) * (t - t0) * (t1 - t) / (t1 - t0)
        return Placement(pans[i - 1] + rate * (t - t0), math.hypot(max(sigmas[i - 1], sigmas[i]), change), rate)

    def _rate(self, i: int) -> float:
        """Pan rate [rad/s] from reading i - 1 to reading i; that of interval i +- 1 where i has none (an end) or
        its readings lie further apart than `max_gap`."""
        times, pans = self._times, self._pans
        n = len(times)
        for k in (i, i - 1, i + 1):
            if 1 <= k < n and times[k] - times[k - 1] <= self.max_gap:
                return (pans[k] - pans[k - 1]) / (times[k] - times[k - 1])
        return 0.0
