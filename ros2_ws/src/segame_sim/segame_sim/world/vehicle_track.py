"""The sim's drone flown from a vehicle's own telemetry (`drone_source: redteam_truth`): the red team flies a
real or fake vehicle and the cameras draw it where the vehicle says it is.

VehicleTrack keeps the last VEHICLE_SAMPLES_KEPT Odometry samples (map frame) and answers `state(t)` as
flight.Flight does: linear interpolation between the samples around t, the newest sample carried on at
its velocity for at most EXTRAPOLATE_AT_MOST (a frame drawn just after the last telemetry), then held.
`set_path` is accepted and ignored: the vehicle, not the sim, flies the path.
"""

from __future__ import annotations

import bisect
import math
import threading
from collections import deque

import numpy as np

VEHICLE_SAMPLES_KEPT = 2000  # 40-80 s of telemetry at 25-50 Hz, for frames rendered behind
EXTRAPOLATE_AT_MOST = 0.5  # [s]


class VehicleTrack:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._times: deque[float] = deque(maxlen=VEHICLE_SAMPLES_KEPT)
        self._states: deque[np.ndarray] = deque(maxlen=VEHICLE_SAMPLES_KEPT)

    def __getstate__(self) -> dict:
        """The samples without the lock: a track pickled to another process (a sim camera's) answers as this one."""
        with self._lock:
            return {"times": list(self._times), "states": list(self._states)}

    def __setstate__(self, state: dict) -> None:
        self.__init__()
        self._times.extend(state["times"])
        self._states.extend(state["states"])

    def add(self, t: float, position, velocity) -> bool:
        """One sample; False (ignored) when non-finite or older than the newest."""
        state = np.array([*position, *velocity], dtype=float)
        if not (math.isfinite(t) and np.all(np.isfinite(state))):
            return False
        with self._lock:
            if self._times and t <= self._times[-1]:
                return False
            self._times.append(t)
            self._states.append(state)
        return True

    @property
    def empty(self) -> bool:
        with self._lock:
            return not self._times

    def set_path(self, path) -> None:
        pass

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        with self._lock:
            if not self._times:
                return np.zeros(3), np.zeros(3)
            if t <= self._times[0]:
                s = self._states[0]
            elif t >= self._times[-1]:
                s = self._states[-1].copy()
                s[:3] += s[3:] * min(t - self._times[-1], EXTRAPOLATE_AT_MOST)
            else:
                i = bisect.bisect_right(self._times, t) - 1
                w = (t - self._times[i]) / (self._times[i + 1] - self._times[i])
                s = self._states[i] + w * (self._states[i + 1] - self._states[i])
            return s[:3].copy(), s[3:].copy()
