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
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import ConfigDict, Field, with_config
from segame_common.bounded_load import LoadError, load_json, read_bounded
from segame_common.validation import SchemaError, validate

from .camera import PanCamera

PAN_RANGE_DEG = 355.0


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

    def degrees(self, native: float) -> float:
        return (native - self.zero_offset) / self.counts_per_degree

    def coast_time(self, i: int) -> float:
        """Seconds of travel after a Stop at level index i [s]."""
        return self.overshoot[i] / self.speeds[i] if self.speeds[i] > 0 else 0.0

    def validate(self) -> None:
        if not (len(self.levels) == len(self.speeds) == len(self.overshoot) and self.levels):
            raise ValueError("calibration: levels, speeds and overshoot must be non-empty lists of one length")
        values = [self.counts_per_degree, self.latency, *self.speeds, *self.overshoot]
        if not all(math.isfinite(v) for v in values) or self.counts_per_degree == 0 or min(self.speeds) <= 0:
            raise ValueError("calibration: counts_per_degree and speeds must be finite and > 0; recalibrate")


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
    overshoot: float  # [deg]
    latency: float  # [s]


def _measure_level(camera: PanCamera, level: int, limits: tuple[float, float], counts_per_degree: float,
                   run_seconds: float, pacing: Pacing) -> LevelRun:
    """Pan at `level` for `run_seconds`, fit the steady speed, Stop, and measure the coast."""
    low, high = limits
    start = camera.position()
    direction = -1 if start > (low + high) / 2 else 1  # away from the nearer limit
    t0 = pacing.clock()
    camera.move(direction, level)
    samples = []
    while pacing.clock() - t0 < run_seconds:
        pacing.sleep(pacing.poll)
        samples.append((pacing.clock() - t0, camera.position()))
    at_stop = camera.position()
    camera.stop()
    settled = _wait_still(camera, pacing, 0.5, 20.0)
    t = np.array([s[0] for s in samples])
    p = np.array([s[1] for s in samples]) / counts_per_degree
    moved = np.flatnonzero(np.abs(p - start / counts_per_degree) > 0.05)
    latency = float(t[moved[0]]) if len(moved) else 0.0
    steady = t > max(latency, 0.0) + 0.3 * (run_seconds - latency)
    speed = abs(float(np.polyfit(t[steady], p[steady], 1)[0])) if steady.sum() >= 3 else float("nan")
    # coast after the Stop takes effect: the travel during the command latency is not overshoot
    overshoot = max(0.0, abs(settled - at_stop) / abs(counts_per_degree) - speed * latency)
    return LevelRun(level, speed, overshoot, latency)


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
    low = _wait_still(camera, pacing, 0.5, 60.0)
    camera.move(+1, fast)
    high = _wait_still(camera, pacing, 0.5, 60.0)
    camera.stop()
    counts_per_degree = (high - low) / PAN_RANGE_DEG
    log(f"  limits {low:.3f} .. {high:.3f} native units: {counts_per_degree:.5f} per degree")
    runs: list[LevelRun] = []
    more = [lv for lv in camera.levels if lv > max(levels)]
    while levels or (more and max(r.speed for r in runs) < up_to_speed):
        level = levels.pop(0) if levels else more.pop(0)
        run = _measure_level(camera, level, (low, high), counts_per_degree, run_seconds, pacing)
        runs.append(run)
        log(f"  level {level}: {run.speed:.2f} deg/s, overshoot {run.overshoot:.2f} deg, "
            f"first motion after {run.latency:.3f} s")
    cal = Calibration(camera_id, counts_per_degree, [r.level for r in runs], [r.speed for r in runs],
                      [r.overshoot for r in runs], float(np.median([r.latency for r in runs])), zero_offset=low)
    cal.validate()
    return cal
