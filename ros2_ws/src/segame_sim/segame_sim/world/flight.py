"""The attacker's flight: a point-mass multirotor following a timed reference path, without ROS.

The reference is a list of timed waypoints (the plan's predicted path on its launch time, the straight
path a0, a CSV file) or a live setpoint (a vehicle's pose topic). The vehicle tracks it with a
velocity command (feed-forward of the reference velocity plus a position gain), limited in speed and
acceleration (Crazyflie 2.1: its position controller caps speed at 1 m/s), and the wind pushes it
through linear drag: a mean wind plus seeded gusts (a sum of sines). Integration is in fixed steps of
DT on a grid anchored at the first reference's first time (the launch), from rest at the reference's
start, and from the launch itself when first asked later: the trajectory is the same whichever instants
are sampled, however loaded the machine is and whenever the sim started (in still air; wind moves a
vehicle waiting for its launch from the moment the sim first asks). `state(t)` advances lazily and
interpolates in the last STEPS_KEPT.
Units: m, s, map frame (x east, y north, z up).
"""

from __future__ import annotations

import bisect
import csv
import math
import threading
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from segame_common.timed_path import sample_timed_path

DT = 0.01  # [s] integration step
STEPS_KEPT = 2000  # 20 s of past states for late questions (video frames rendered a little behind)
MAX_PATH_ROWS = 100_000


@dataclass(frozen=True)
class FlightLimits:
    max_speed: float = 1.0  # [m/s]
    max_accel: float = 2.0  # [m/s^2]
    position_gain: float = 1.5  # [1/s]
    drag: float = 0.6  # [1/s] linear drag coefficient: wind of w m/s pushes with drag * w m/s^2
    wind: tuple[float, float] = (0.0, 0.0)  # [m/s] mean wind (x, y)
    gust: float = 0.0  # [m/s] gust amplitude
    seed: int = 0
    # the drone is drawn from its first path's launch on: before it, it waits out of every camera's view (as a trial's
    # drone takes off at its launch, where the detection model starts counting); else it holds the path's first point
    drawn_from_launch: bool = False


@dataclass(frozen=True)
class TimedPath:
    times: np.ndarray  # (n,) [s], absolute, increasing
    points: np.ndarray  # (n, 3) [m]

    def __post_init__(self) -> None:
        if len(self.times) < 1 or len(self.times) != len(self.points) or np.any(np.diff(self.times) <= 0):
            raise ValueError("path: needs >= 1 waypoint with strictly increasing times")

    def top_speed(self) -> float:
        """[m/s] the fastest leg's speed: what a vehicle needs to keep to the path."""
        if len(self.times) < 2:
            return 0.0
        return float(np.max(np.linalg.norm(np.diff(self.points, axis=0), axis=1) / np.diff(self.times)))

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Reference position [m] and velocity [m/s] at t: hold the first point before the path, the last after."""
        return sample_timed_path(self.times, self.points, t)


def straight_path(start: tuple[float, float], goal: tuple[float, float], horizon: float, launch: float,
                  altitude: float) -> TimedPath:
    """The straight-line path a0 from start to goal over the horizon."""
    return TimedPath(np.array([launch, launch + horizon]),
                     np.array([[*start, altitude], [*goal, altitude]], dtype=float))


def read_path_csv(path: str | Path, launch: float, altitude: float) -> TimedPath:
    """CSV with a header naming t_s, x_m, y_m and optionally z_m (default: `altitude`); t after `launch`."""
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            cols = set(reader.fieldnames or ())
            if not {"t_s", "x_m", "y_m"} <= cols:
                raise ValueError(f"{path}: header must name t_s, x_m, y_m (and optionally z_m), got "
                                 f"{reader.fieldnames}")
            rows = []
            width = len(reader.fieldnames or ())
            for i, row in enumerate(reader, start=2):
                if i > MAX_PATH_ROWS:
                    raise ValueError(f"{path}: more than {MAX_PATH_ROWS} rows")
                if None in row or None in row.values():  # DictReader: extra fields under None, missing ones None
                    fields = width + len(row.get(None) or ()) - sum(v is None for v in row.values())
                    raise ValueError(f"{path}:{i}: has {fields} fields, the header names {width}")
                try:
                    rows.append([float(row["t_s"]), float(row["x_m"]), float(row["y_m"]),
                                 float(row["z_m"]) if row.get("z_m") not in (None, "") else altitude])
                except ValueError:
                    raise ValueError(f"{path}:{i}: t_s, x_m, y_m, z_m must be numbers") from None
    except OSError as exc:
        raise ValueError(f"{path}: {exc.strerror}") from None
    data = np.array(rows, dtype=float).reshape(-1, 4)
    if not np.all(np.isfinite(data)):
        raise ValueError(f"{path}: values must be finite")
    return TimedPath(launch + data[:, 0], data[:, 1:])


class Flight:
    """The vehicle's state on a fixed-step clock; thread-safe (video threads and the truth timer ask)."""

    def __init__(self, path: TimedPath, limits: FlightLimits = FlightLimits()) -> None:
        self.limits = limits
        self._path = path
        self._lock = threading.Lock()
        rng = np.random.default_rng([limits.seed, 4242])
        self._gust = (rng.uniform(0.05, 0.5, (3, 2)), rng.uniform(0, 2 * math.pi, (3, 2)))
        self._epoch = float(path.times[0])  # [s] the integration grid runs through this instant
        self._k: int | None = None  # steps from the epoch of the newest state; None before the first question
        self._p = self._v = None
        self._times: deque[float] = deque(maxlen=STEPS_KEPT)
        self._states: deque[np.ndarray] = deque(maxlen=STEPS_KEPT)
        self._switch_steps: list[int] = []  # the first grid step flown on each later path, increasing
        self._switch_paths: list[TimedPath] = []

    def __getstate__(self) -> dict:
        """Everything but the lock, copied under it: a Flight pickled to another process (a sim camera's) flies
        on there as this one would, told the same (path, at) pairs."""
        with self._lock:
            state = {k: v.copy() if isinstance(v, (deque, list)) else v for k, v in self.__dict__.items()
                     if k != "_lock"}
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._lock = threading.Lock()

    @property
    def launch(self) -> float:
        """[s] the first path's first instant (the launch)."""
        return self._epoch

    def set_path(self, path: TimedPath, at: float | None = None) -> None:
        """A new reference (a new plan, a new setpoint); the vehicle flies on from where it is. With `at` [s] the
        reference changes at the first grid step at or after it, and states integrated past that step are
        integrated again: two Flights told the same (path, at) fly one trajectory however late each is told
        (the sim's cameras and its truth process). Without, it changes at the newest state integrated."""
        with self._lock:
            if at is None:
                if self._k is None:
                    self._path, self._switch_steps, self._switch_paths = path, [], []
                    return
                step = self._k
            else:
                step = math.ceil((at - self._epoch) / DT - 1e-9)
            keep = bisect.bisect_left(self._switch_steps, step)  # a later switch told earlier is replaced
            self._switch_steps[keep:], self._switch_paths[keep:] = [step], [path]
            if self._k is not None:
                if step < self._k:
                    self._rewind(step)
                oldest = self._k - len(self._times) + 1  # switches no kept state predates: the path flown
                fold = bisect.bisect_right(self._switch_steps, oldest) - 1
                if fold >= 0:
                    self._path = self._switch_paths[fold]
                    del self._switch_steps[:fold + 1], self._switch_paths[:fold + 1]

    def _reference(self, step: int) -> TimedPath:
        """The path the vehicle flies at grid step `step`."""
        i = bisect.bisect_right(self._switch_steps, step) - 1
        return self._switch_paths[i] if i >= 0 else self._path

    def _rewind(self, step: int) -> None:
        """Back to the state at `step` (or the oldest kept, if older), to integrate again from it."""
        oldest = self._k - len(self._times) + 1  # the step of the oldest state kept
        while len(self._times) > 1 and self._k > max(step, oldest):
            self._times.pop()
            self._states.pop()
            self._k -= 1
        self._p, self._v = self._states[-1][:3].copy(), self._states[-1][3:].copy()

    def wind(self, t: float) -> np.ndarray:
        freq, phase = self._gust
        gust = self.limits.gust * np.sum(np.sin(2 * math.pi * freq * t + phase), axis=0) / 3.0
        return np.array([self.limits.wind[0] + gust[0], self.limits.wind[1] + gust[1], 0.0])

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Position [m] and velocity [m/s] at t [s]."""
        with self._lock:
            if self._k is None:
                self._k = min(0, math.floor((t - self._epoch) / DT))  # first asked after the launch: from it
                p0, _ = self._reference(self._k).reference(self._t)
                self._p, self._v = p0, np.zeros(3)
                self._remember()
            while self._t + DT <= t:
                self._step()
            if t >= self._times[0]:
                i = bisect.bisect_right(self._times, t) - 1
                a = self._states[i]
                if i + 1 < len(self._states):
                    s = (t - self._times[i]) / DT
                    a = a + s * (self._states[i + 1] - a)
                return a[:3].copy(), a[3:].copy()
            return self._states[0][:3].copy(), self._states[0][3:].copy()

    @property
    def _t(self) -> float:
        """[s] of the newest state: computed from the step count, not summed, so every start shares one grid."""
        return self._epoch + self._k * DT

    def _remember(self) -> None:
        self._times.append(self._t)
        self._states.append(np.concatenate([self._p, self._v]))

    def _step(self) -> None:
        lim = self.limits
        ref, ref_v = self._reference(self._k).reference(self._t)
        command = ref_v + lim.position_gain * (ref - self._p)
        speed = float(np.linalg.norm(command))
        if speed > lim.max_speed:
            command *= lim.max_speed / speed
        accel = (command - self._v) / 0.25  # the velocity loop's time constant [s]
        a = float(np.linalg.norm(accel))
        if a > lim.max_accel:
            accel *= lim.max_accel / a
        accel += lim.drag * self.wind(self._t)  # the wind's push, which only the position loop corrects
        self._v = self._v + DT * accel
        self._p = self._p + DT * self._v
        self._p[2] = max(self._p[2], 0.0)
        self._k += 1
        self._remember()
