"""Is the driver's picture of the camera true? The pan speed the camera shows, against its calibration.

The driver converts native position counts to degrees with the calibration's counts per degree and
predicts motion with its speed per level. If either is wrong (nominal figures on a camera that differs,
or a camera that has changed), the driver tracks its own wrong picture while its tracking error looks
small. What it can observe is the speed: over each window of a steady move (one command in force,
past its latency and any coast), the observed degrees per second divided by the calibrated speed of
that level should be 1. Counts per degree off by a factor and speeds off by a factor both show in it.
The tracker changes speed level often (two levels bracket the sweep's speed) and, on a camera of one
speed (ONVIF), pans and stops in turn, so a window holds the travel the tracker's own motion model
predicts (its calibrated speeds, latency and coasts, integrated finely between readings) against the
travel seen: any window of one direction counts, stops and coasts in it included, once it has moved
MIN_TRAVEL. A verdict has hysteresis: MISMATCH from beyond TOLERANCE, back only within RECOVER.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from .calibration import Calibration

NOMINAL, CONFIRMED, MISMATCH, UNCHECKED = "nominal", "confirmed", "mismatch", "unchecked"
TOLERANCE = 0.12  # |observed / calibrated - 1| beyond this is a mismatch (the fake's levels differ by 20-60%)
WINDOW = 1.0  # [s] of motion in one direction per speed estimate
SETTLE = 0.3  # [s] after a start or a turn before a window opens
EVIDENCE = 3  # windows before a verdict
RECOVER = 0.07  # a MISMATCH ends when the median is back within this of 1
MIN_TRAVEL = 1.0  # [deg] a window's least predicted travel (a mostly still window says little)
SUBSTEPS = 10  # the model's velocity is integrated at this many points between two readings
# 1-sigma relative error of counts per degree: an uncalibrated unit can be 20 % off (16 counts/deg against the
# nominal 20); a calibrated one divides the counts between its end stops by the spec's 355 deg range, taken as
# good to about a degree
NOMINAL_SCALE_ERROR = 0.25
CALIBRATED_SCALE_ERROR = 0.003


@dataclass
class SpeedEvidence:
    ratios: list[float]

    @property
    def median(self) -> float:
        values = sorted(self.ratios)
        return values[len(values) // 2] if values else math.nan


@dataclass
class _Window:
    start: float  # [s]
    pan: float  # [deg] read at the start
    last: float  # [s] the latest reading
    velocity: float  # [deg/s] the model's at the latest reading
    predicted: float = 0.0  # [deg] travel the model predicts since the start


class CalibrationCheck:
    def __init__(self, calibration: Calibration, nominal: bool, keep: int = 15) -> None:
        self.cal = calibration
        self.nominal = nominal  # no calibration file: the camera model's nominal figures
        self.keep = keep
        self.evidence = SpeedEvidence([])
        self._window: _Window | None = None
        self._moving: tuple[float, float] | None = None  # (since [s], direction) of the model's motion
        self._mismatch = False

    def observe(self, now: float, pan_deg: float, velocity_at: Callable[[float], float]) -> None:
        """One position reading [deg] at `now` [s]; `velocity_at(t)` [deg/s] is what the calibration says the
        axis does at t (since the last reading). A window opens `SETTLE` after the axis starts or turns (the
        latency is not known well enough there) and ends at a reversal; level changes, stops and coasts in
        one direction stay in it."""
        velocity = velocity_at(now)
        direction = 0.0 if velocity == 0.0 else math.copysign(1.0, velocity)
        if direction and (self._moving is None or self._moving[1] != direction):  # started or turned
            self._window = None
            self._moving = (now, direction)
            return
        if self._moving is None:
            return
        w = self._window
        if w is None:
            if now - self._moving[0] >= SETTLE:
                self._window = _Window(now, pan_deg, now, velocity)
            return
        step = (now - w.last) / SUBSTEPS
        w.predicted += sum(velocity_at(w.last + (k + 0.5) * step) for k in range(SUBSTEPS)) * step
        w.last, w.velocity = now, velocity
        if now - w.start >= WINDOW and abs(w.predicted) >= MIN_TRAVEL:
            self.evidence.ratios = (self.evidence.ratios + [(pan_deg - w.pan) / w.predicted])[-self.keep:]
            self._window = _Window(now, pan_deg, now, velocity)
            self._judge()
        elif now - w.start >= 5 * WINDOW:  # mostly still: start again
            self._window = _Window(now, pan_deg, now, velocity)

    def _judge(self) -> None:
        if len(self.evidence.ratios) < EVIDENCE:
            return
        off = abs(self.speed_ratio - 1.0)
        if off > TOLERANCE:
            self._mismatch = True
        elif off < RECOVER:
            self._mismatch = False

    @property
    def speed_ratio(self) -> float:
        """Median observed / calibrated speed over the recent windows (NaN before any)."""
        return self.evidence.median

    @property
    def status(self) -> str:
        if self._mismatch:
            return MISMATCH
        if self.nominal:
            return NOMINAL
        return CONFIRMED if len(self.evidence.ratios) >= EVIDENCE else UNCHECKED

    def pan_sigma(self, pan_deg: float, speed: float, age: float) -> float:
        """1-sigma of a reading `pan_deg` [deg from the zero position] whose instant is known to `age` [s] (half
        its exchange: the camera read its position somewhere inside it) while the axis turns at `speed` [deg/s]:
        count quantisation, the scale error (grows with the distance from the zero, which is where a wrong counts
        per degree shows), and the motion over that uncertainty [deg]."""
        quantum = self.cal.quantum_deg / math.sqrt(12.0)  # the reading's step, not one native unit (ONVIF: 178 deg)
        status = self.status
        if status == MISMATCH:  # the observed speed says by how much the picture is off
            scale = max(abs(self.speed_ratio - 1.0), NOMINAL_SCALE_ERROR / 2)
        else:
            # ONVIF's generic space spans the spec's 355 deg whether calibrated or not: a calibration's scale
            scale = NOMINAL_SCALE_ERROR if status == NOMINAL and not self.cal.generic_space else \
                CALIBRATED_SCALE_ERROR
        return math.sqrt(quantum ** 2 + (pan_deg * scale) ** 2 + (speed * age) ** 2)

    def message(self) -> str:
        if self.status == MISMATCH:
            return (f"observed pan speed is {self.speed_ratio:.2f} x the calibration's: the angles this driver "
                    "reports are wrong; run ptz_calibrate")
        if self.status == NOMINAL:
            return "running on the camera model's nominal figures (no calibration_file): run ptz_calibrate"
        return ""
