"""Where the camera pointed at an instant: the driver's PtzState readings, interpolated in time.

A frame is placed only between two readings no further apart than `max_gap` or at most `max_lead`
past the newest one (the driver publishes at >= 10 Hz; a larger gap is a driver that stopped, a link
that dropped or a clock that jumped). Otherwise `at` says None and the detector skips the frame: a
sighting is never published from a frame whose pan cannot be placed in time. Pans are unwrapped
between neighbours so interpolation never goes the long way round.
"""

from __future__ import annotations

import bisect
import math
from collections import deque


class PanHistory:
    def __init__(self, max_gap: float = 0.3, max_lead: float = 0.15, keep: float = 10.0) -> None:
        self.max_gap, self.max_lead, self.keep = max_gap, max_lead, keep  # [s]
        self._times: deque[float] = deque()
        self._pans: deque[float] = deque()

    def add(self, t: float, pan: float) -> None:
        """A reading at t [s] of map-frame pan [rad]; out-of-order readings are dropped."""
        if not (math.isfinite(t) and math.isfinite(pan)):
            return
        if self._times and t <= self._times[-1]:
            return
        if self._pans:
            pan = self._pans[-1] + (pan - self._pans[-1] + math.pi) % (2 * math.pi) - math.pi
        self._times.append(t)
        self._pans.append(pan)
        while self._times and self._times[0] < t - self.keep:
            self._times.popleft()
            self._pans.popleft()

    def snapshot(self) -> PanHistory:
        """A copy of the readings (for a reader on another thread)."""
        copy = PanHistory(self.max_gap, self.max_lead, self.keep)
        copy._times, copy._pans = deque(self._times), deque(self._pans)
        return copy

    def clear(self) -> None:
        self._times.clear()
        self._pans.clear()

    @property
    def newest(self) -> float | None:
        return self._times[-1] if self._times else None

    def at(self, t: float) -> float | None:
        """Pan [rad] at t [s], or None when t cannot be placed between trustworthy readings."""
        times, pans = self._times, self._pans
        if not times or t < times[0]:
            return None
        i = bisect.bisect_right(times, t)
        if i == len(times):
            if t - times[-1] > self.max_lead:
                return None
            if len(times) >= 2 and times[-1] - times[-2] <= self.max_gap:
                rate = (pans[-1] - pans[-2]) / (times[-1] - times[-2])
                return pans[-1] + rate * (t - times[-1])
            return pans[-1]
        t0, t1 = times[i - 1], times[i]
        if t1 - t0 > self.max_gap:
            return None
        return pans[i - 1] + (pans[i] - pans[i - 1]) * (t - t0) / (t1 - t0)
