"""Per-camera calibration: counts per degree, speed of each level, overshoot after Stop, command latency.

Saved as JSON per camera (`save` / `load`). `calibrate` measures them on a live camera through the
PanCamera interface: it pans to both hard limits at the fastest level to get counts per degree
(the pan range is the spec's 355 deg), then for each level pans for `run_seconds`, fits the
steady speed, stops, and measures how far the axis coasts.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from dataclasses import field as dataclass_field
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import ConfigDict, Field, with_config
from segame_common.bounded_load import LoadError, load_json, read_bounded
from segame_common.validation import SchemaError, validate

from .camera import PanCamera

PAN_RANGE_DEG = 355.0
# [deg/s] calibrated levels reach this: twice the fastest sweep of issue 34's floors (8 deg/s). A coast that stops
# quickly covers a turn only when it starts from a level well above the sweep's, and the return after it catches up
# at the difference (bench_ptz_turn_bound.py: 0.49 deg RMS at best with levels to 1.25x, 0.28 to 2x; docs/ptz.md)
DEFAULT_UP_TO_SPEED = 16.0
LIMIT_TIMEOUT = 120.0  # [s] to reach an end stop: the whole range at ONVIF's one speed (about 6 deg/s) takes a minute


Real = Annotated[float, Field(strict=True, allow_inf_nan=False)]
MAX_CALIBRATION_BYTES = 64 * 1024


@with_config(ConfigDict(extra="forbid"))
@dataclass
class Calibration:
    """One camera's measured figures; the field types are the calibration file's schema."""

    camera_id: Annotated[str, Field(strict=True, min_length=1, max_length=64)]
    counts_per_degree: Real  # native units per degree (Reolink counts; ONVIF generic-space x), != 0
    levels: Annotated[list[Annotated[int, Field(strict=True, ge=1, le=64)]], Field(min_length=1, max_length=64)]
    speeds: list[Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0, le=360.0)]]  # [deg/s] per level
    overshoot: list[Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=360.0)]]  # [deg] per level
    latency: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=5.0)]  # command to motion [s]
    zero_offset: Real = 0.0  # native position of pan 0 deg (ONVIF generic space: -1)
    pan_range: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0, le=360.0)] = PAN_RANGE_DEG  # [deg]
    # [s] per level: how long the coast after a Stop lasts; [] = overshoot / speed (travel at the speed, then halt)
    coast_duration: list[Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=10.0)]] = \
        dataclass_field(default_factory=list)
    # the coast's shape: its speed falls as (1 - s)^k over the fraction s of its duration (0: runs on at the
    # speed then halts; 1: a linear decay; larger: a faster stop)
    coast_exponent: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=20.0)] = 0.0
    # or (> 0, in place of coast_exponent): the speed falls as exp(-a s) and the axis halts at the coast's end (a
    # drive that brakes hard and then creeps); a (1 - s)^k decay fits that only over a far longer duration, which
    # would put the end of the coast, where the axis takes the next command, far too late
    coast_decay: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=50.0)] = 0.0
    # native units between two readings the camera can give (Reolink: 1 count); 0 = not measured
    resolution: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0)] = 0.0

    def degrees(self, native: float) -> float:
        return (native - self.zero_offset) / self.counts_per_degree

    def coast_time(self, i: int) -> float:
        """How long the coast after a Stop at level index i lasts [s]."""
        if self.coast_duration:
            return self.coast_duration[i]
        return self.overshoot[i] / self.speeds[i] if self.speeds[i] > 0 else 0.0

    def coast_fraction(self, s):
        """Share of the coast's distance travelled after the fraction s of its duration (arrays too)."""
        return coast_fraction(np.clip(s, 0.0, 1.0), self.coast_exponent, self.coast_decay)

    def coast_speed(self, s):
        """The coast's speed at the fraction s of its duration, over its mean speed (distance / duration)."""
        s = np.clip(s, 0.0, 1.0)
        a = self.coast_decay
        if a > 0.0:
            return a * np.exp(-a * s) / -np.expm1(-a)
        return (self.coast_exponent + 1.0) * (1.0 - s) ** self.coast_exponent

    @property
    def generic_space(self) -> bool:
        """Position in ONVIF's generic space [-1, 1], which spans the pan range by definition: its scale is the
        spec's range, not a guess like a Reolink's nominal counts per degree."""
        return abs(self.counts_per_degree) < 1.0

    @property
    def quantum_deg(self) -> float:
        """One step of the position reading [deg] (unmeasured: a count, or 1e-4 of ONVIF's [-1, 1] space)."""
        native = self.resolution or (1e-4 if self.generic_space else 1.0)
        return native / abs(self.counts_per_degree)

    def validate(self) -> None:
        if not (len(self.levels) == len(self.speeds) == len(self.overshoot) and self.levels):
            raise ValueError("calibration: levels, speeds and overshoot must be non-empty lists of one length")
        if self.coast_duration and len(self.coast_duration) != len(self.levels):
            raise ValueError("calibration.coast_duration: one per level, or none")
        values = [self.counts_per_degree, self.latency, *self.speeds, *self.overshoot]
        if not all(math.isfinite(v) for v in values) or self.counts_per_degree == 0 or min(self.speeds) <= 0:
            raise ValueError("calibration: counts_per_degree and speeds must be finite and > 0; recalibrate")


def coast_fraction(s, exponent: float, decay: float):
    """Share of a coast's distance travelled after the fraction s in [0, 1] of its duration: speed falling as
    (1 - s)^exponent, or, when decay > 0, as exp(-decay s) with a halt at the end."""
    if decay > 0.0:
        return np.expm1(-decay * s) / np.expm1(-decay)
    return 1.0 - (1.0 - s) ** (exponent + 1.0)


def save(cal: Calibration, path: str | Path) -> None:
    cal.validate()
    Path(path).write_text(json.dumps(asdict(cal), indent=1) + "\n")


def load(path: str | Path) -> Calibration:
    """A calibration file, checked against its schema; ValueError naming the field otherwise."""
    try:
        data = load_json(read_bounded(path, "calibration", MAX_CALIBRATION_BYTES), "calibration",
                         MAX_CALIBRATION_BYTES)
        cal = validate(Calibration, data, prefix="calibration")
    except (LoadError, SchemaError) as exc:
        raise ValueError(f"calibration file {path}: {exc}") from None
    cal.validate()
    return cal


# Nominal RLC-823A figures, used until `ptz_calibrate` has measured the camera (units differ: calibrate).
RLC823A_COUNTS_PER_DEGREE = 20.0  # [counts/deg], not documented by Reolink
RLC823A_LEVELS = (1, 2, 3, 4, 5)  # HTTP API speed levels used for tracking
RLC823A_SPEEDS = (1.5, 2.9, 4.6, 6.1, 7.8)  # [deg/s] at those levels, zoom 0
RLC823A_COAST = 1.09  # [s] of travel at the current speed after a Stop
RLC823A_LATENCY = 0.05  # [s] command to motion
ONVIF_LEVEL_INDEX = 3  # ONVIF on Reolink ignores the speed magnitude and moves at HTTP level 4


def reolink_default(camera_id: str) -> Calibration:
    """The nominal RLC-823A figures for a camera not yet calibrated (HTTP API)."""
    return Calibration(camera_id, RLC823A_COUNTS_PER_DEGREE, list(RLC823A_LEVELS), list(RLC823A_SPEEDS),
                       [RLC823A_COAST * v for v in RLC823A_SPEEDS], RLC823A_LATENCY)


def onvif_default(camera_id: str) -> Calibration:
    """ONVIF on Reolink: one speed (HTTP level 4), position x in [-1, 1] across the pan range."""
    speed = RLC823A_SPEEDS[ONVIF_LEVEL_INDEX]
    return Calibration(camera_id, 2.0 / PAN_RANGE_DEG, [1], [speed], [RLC823A_COAST * speed], RLC823A_LATENCY,
                       zero_offset=-1.0)


@dataclass
class Pacing:
    """How calibration waits and tells time: wall clock for a camera, a simulated clock for a model."""

    sleep: Callable[[float], None] = time.sleep
    clock: Callable[[], float] = time.monotonic
    poll: float = 0.05  # [s] between position readings


def _wait_still(camera: PanCamera, pacing: Pacing, still_for: float, timeout: float) -> float:
    """Poll until the position has not changed for `still_for` seconds; return it."""
    last = camera.position()
    still_since = pacing.clock()
    deadline = still_since + timeout
    while pacing.clock() < deadline:
        pacing.sleep(pacing.poll)
        p = camera.position()
        if abs(p - last) > 1e-9:
            last, still_since = p, pacing.clock()
        elif pacing.clock() - still_since >= still_for:
            return p
    return last


@dataclass
class LevelRun:
    level: int
    speed: float  # [deg/s]
    overshoot: float  # [deg] the coast's distance
    latency: float  # [s]
    coast: float  # [s] the coast's duration
    readings: list[float]  # every native reading, for the resolution
    coast_samples: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))  # (t [s] after it began, travel [deg])


RETURN_SEEN = 0.3  # [deg] back from the furthest reading: the reversal after the coast has begun
RETURN_READ = 0.5  # [s] the return read this long after that, for its line
MIN_RUN_READINGS = 20  # position readings in a level's run, at least
RUN_STRETCH = 4.0  # a run is made at most this many times `run_seconds` long to get them
# shapes tried, (exponent, decay): from "runs on then halts" through a linear decay to a fast stop, and braking
# hard then creeping to a halt
COAST_SHAPES = tuple((float(k), 0.0) for k in np.arange(0.0, 8.01, 0.25)) + \
    tuple((0.0, float(a)) for a in np.arange(0.5, 12.01, 0.5))


def _read(camera: PanCamera, pacing: Pacing) -> tuple[float, float]:
    """(time [s], native position): the time is the exchange's midpoint, nearest when the camera read it."""
    before = pacing.clock()
    position = camera.position()
    return 0.5 * (before + pacing.clock()), position


def _send(action: Callable[[], None], pacing: Pacing) -> float:
    """Send a command; the midpoint of its exchange [s], when the camera took it."""
    before = pacing.clock()
    action()
    return 0.5 * (before + pacing.clock())


def fit_coast(t: np.ndarray, travel: np.ndarray, return_speed: float, shapes: tuple[tuple[float, float], ...] =
              COAST_SHAPES) -> tuple[float, tuple[float, float], float, float]:
    """(duration [s], shape (exponent, decay), distance [deg], residual [deg^2]) of the coast that best fits the
    travel [deg] at times t [s] after the Stop took effect, a reversal at `return_speed` [deg/s] following it:
    distance * coast_fraction(t / duration) until the coast ends, then back at that speed. Least squares over a
    grid of shapes and durations, the distance in closed form. The reversal's start times the coast's end: a coast
    that slows to rest creeps the last of its distance below one reading step, where the travel alone cannot
    tell when it ended, and the end is when the axis takes the next command, which is what the tracker needs."""
    if len(t) < 2:
        return 0.0, (0.0, 0.0), max(float(travel.max()) if len(t) else 0.0, 0.0), 0.0
    durations = np.arange(0.0, max(float(t.max()) - 0.1, 0.0) + 1e-9, 0.005)[:, None]
    back = return_speed * np.maximum(t[None, :] - durations, 0.0)  # (durations x samples)
    s = np.clip(t[None, :] / np.maximum(durations, 1e-9), 0.0, 1.0)
    best = (np.inf, 0.0, (0.0, 0.0), 0.0)
    for shape in shapes:
        g = coast_fraction(s, *shape)
        distance = np.maximum(np.sum(g * (travel + back), axis=1) / np.maximum(np.sum(g * g, axis=1), 1e-12), 0.0)
        err = np.sum((distance[:, None] * g - back - travel) ** 2, axis=1)
        k = int(np.argmin(err))
        if err[k] < best[0]:
            best = (float(err[k]), float(durations[k, 0]), shape, float(distance[k]))
    return best[1], best[2], best[3], best[0]


def _measure_level(camera: PanCamera, level: int, limits: tuple[float, float], counts_per_degree: float,
                   run_seconds: float, pacing: Pacing) -> LevelRun:
    """Pan at `level` for `run_seconds` and fit the steady speed; the latency is where that line leaves the
    start. Stop, and fit the coast that follows: its distance, duration and shape."""
    low, high = limits
    start = camera.position()
    direction = -1 if start > (low + high) / 2 else 1  # away from the nearer limit
    sent = _send(lambda: camera.move(direction, level), pacing)
    samples = []
    # at least MIN_RUN_READINGS: a slow link (or a loaded host) answers fewer readings than the poll asks for,
    # and the steady speed needs several; the run is made longer for them, up to RUN_STRETCH times
    while pacing.clock() - sent < run_seconds or \
            (len(samples) < MIN_RUN_READINGS and pacing.clock() - sent < RUN_STRETCH * run_seconds):
        pacing.sleep(pacing.poll)
        samples.append(_read(camera, pacing))
    stopped = _send(camera.stop, pacing) - sent
    # the reversal at once, while the Stop's coast lasts: the axis takes it up when the coast ends (as it takes
    # the driver's at a turn), and the start of the return shows when that is
    _send(lambda: camera.move(-direction, level), pacing)
    coast = []
    peak, back_since = -np.inf, None
    deadline = pacing.clock() + 20.0
    while pacing.clock() < deadline:  # read faster during the coast: its shape is what is measured
        pacing.sleep(pacing.poll / 2)
        when, p = _read(camera, pacing)
        coast.append((when - sent, p))
        travel_now = (p - start) / counts_per_degree * direction
        peak = max(peak, travel_now)
        if peak - travel_now > RETURN_SEEN:  # on its way back: read on for the return's line
            back_since = when if back_since is None else back_since
            if when - back_since >= RETURN_READ:
                break
    camera.stop()
    _wait_still(camera, pacing, 0.5, LIMIT_TIMEOUT)
    t = np.array([x[0] for x in samples]) - sent
    p = (np.array([x[1] for x in samples]) - start) / counts_per_degree * direction  # [deg] travelled
    moved = np.flatnonzero(np.abs(p) > 0.05)
    first = float(t[moved[0]]) if len(moved) else 0.0
    steady = t > first + 0.3 * (float(t[-1]) - first)
    if steady.sum() < 3:
        return LevelRun(level, float("nan"), 0.0, first, 0.0, [x[1] for x in samples])
    slope, intercept = np.polyfit(t[steady], p[steady], 1)
    latency = float(min(max(-intercept / slope, 0.0), first)) if slope > 0 else first
    acts = stopped + latency  # the Stop takes effect
    ct = np.array([x[0] for x in coast])
    travel = (np.array([x[1] for x in coast]) - start) / counts_per_degree * direction - (slope * acts + intercept)
    after = ct >= acts
    duration, _, distance, _ = fit_coast(ct[after] - acts, travel[after], float(slope))
    return LevelRun(level, float(abs(slope)), distance, latency, duration,
                    [x[1] for x in samples + coast], (ct[after] - acts, travel[after]))


LONGEST_COASTS = 3  # the camera's coast shape is fitted on this many of its longest coasts (short ones hardly show it)


def camera_coast_shape(runs: list[LevelRun], quantum: float) -> tuple[float, float]:
    """One coast shape (exponent, decay) for the camera: the one whose best fit, each coast at its own duration,
    leaves the least squared residual summed over its longest coasts."""
    longest = sorted((r for r in runs if len(r.coast_samples[0])), key=lambda r: -r.overshoot)[:LONGEST_COASTS]
    if not longest or longest[0].overshoot < 3.0 * quantum:
        return 0.0, 0.0
    total = [sum(fit_coast(*r.coast_samples, r.speed, (shape,))[3] for r in longest) for shape in COAST_SHAPES]
    return COAST_SHAPES[int(np.argmin(total))]


def resolution_of(readings: list[float], counts_per_degree: float) -> float:
    """The reading's step [native units]: the smallest gap between two distinct readings (an upper bound of
    it), at most a count (Reolink) or 0.1 deg's worth (ONVIF's [-1, 1] space)."""
    values = np.unique(np.asarray(readings, dtype=float))
    gaps = np.diff(values)
    gaps = gaps[gaps > 1e-12]
    cap = 1.0 if abs(counts_per_degree) >= 1.0 else 0.1 * abs(counts_per_degree)
    return float(min(gaps.min(), cap)) if len(gaps) else cap


def calibrate(camera: PanCamera, camera_id: str, levels: list[int] | None = None, run_seconds: float = 3.0,
              fast_level: int | None = None, up_to_speed: float = 0.0, pacing: Pacing | None = None,
              log: Callable[[str], None] = print) -> Calibration:
    """Measure a Calibration on a connected camera (moves it across its whole range).

    `levels` are measured first; then further levels, in order, until one is at least `up_to_speed`
    [deg/s] fast (a plan's fastest sweep), so the tracker has a level above every speed it must hold.
    """
    pacing = pacing or Pacing()
    levels = list(levels or camera.levels[:5])
    fast = fast_level or max(camera.levels)
    log(f"calibrate {camera_id}: finding the pan limits at level {fast}")
    camera.move(-1, fast)
    low = _wait_still(camera, pacing, 0.5, LIMIT_TIMEOUT)
    camera.move(+1, fast)
    high = _wait_still(camera, pacing, 0.5, LIMIT_TIMEOUT)
    camera.stop()
    counts_per_degree = (high - low) / PAN_RANGE_DEG
    log(f"  limits {low:.3f} .. {high:.3f} native units: {counts_per_degree:.5f} per degree")
    runs: list[LevelRun] = []
    more = [lv for lv in camera.levels if lv > max(levels)]
    while levels or (more and max(r.speed for r in runs) < up_to_speed):
        level = levels.pop(0) if levels else more.pop(0)
        run = _measure_level(camera, level, (low, high), counts_per_degree, run_seconds, pacing)
        runs.append(run)
        log(f"  level {level}: {run.speed:.2f} deg/s, latency {run.latency:.3f} s; coast {run.overshoot:.2f} deg "
            f"over {run.coast:.2f} s")
    quantum = 1.0 / abs(counts_per_degree)
    exponent, decay = camera_coast_shape(runs, quantum)
    resolution = resolution_of([x for r in runs for x in r.readings], counts_per_degree)
    for r in runs:  # each level's coast again, on the camera's shape
        r.coast, _, r.overshoot, _ = fit_coast(*r.coast_samples, r.speed, ((exponent, decay),))
    cal = Calibration(camera_id, counts_per_degree, [r.level for r in runs], [r.speed for r in runs],
                      [r.overshoot for r in runs], float(np.median([r.latency for r in runs])), zero_offset=low,
                      coast_duration=[r.coast for r in runs], coast_exponent=exponent, coast_decay=decay,
                      resolution=resolution)
    shape = f"exp(-{decay:.2f} s), halting at the end" if decay > 0 else f"(1 - s)^{exponent:.2f}"
    log(f"  coast: speed falling as {shape}; reading step {resolution:.6g} native units")
    cal.validate()
    return cal
