"""Is the driver's picture of the camera true? The pan speed the camera shows, against its calibration.

The driver converts native position counts to degrees with the calibration's counts per degree and
predicts motion with its speed per level. If either is wrong (nominal figures on a camera that differs,
or a camera that has changed), the driver tracks its own wrong picture while its tracking error looks
small. What it can observe is the speed: over each window of a steady move (one command in force,
past its latency and any coast), the observed degrees per second divided by the calibrated speed of
that level should be 1. Counts per degree off by a factor and speeds off by a factor both show in it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .calibration import Calibration

NOMINAL, CONFIRMED, MISMATCH, UNCHECKED = "nominal", "confirmed", "mismatch", "unchecked"
TOLERANCE = 0.12  # |observed / calibrated - 1| beyond this is a mismatch (the fake's levels differ by 20-60%)
WINDOW = 1.0  # [s] of steady motion per speed estimate
EVIDENCE = 3  # windows before a verdict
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


class CalibrationCheck:
    def __init__(self, calibration: Calibration, nominal: bool, keep: int = 15) -> None:
        self.cal = calibration
        self.nominal = nominal  # no calibration file: the camera model's nominal figures
        self.keep = keep
        self.evidence = SpeedEvidence([])
        self._window: tuple[float, float, tuple[int, int]] | None = None  # (t0, pan0, command)

    def observe(self, now: float, pan_deg: float, command: tuple[int, int], steady_since: float) -> None:
        """One position reading [deg] at `now` [s] under `command` (direction, level index), which has
        moved the axis at its own speed since `steady_since` [s]."""
        if command[0] == 0 or now < steady_since:
            self._window = None
            return
        if self._window is None or self._window[2] != command or self._window[0] < steady_since:
            self._window = (now, pan_deg, command)
            return
        t0, pan0, _ = self._window
        if now - t0 >= WINDOW:
            expected = command[0] * self.cal.speeds[command[1]]
            self.evidence.ratios = (self.evidence.ratios + [(pan_deg - pan0) / (now - t0) / expected])[-self.keep:]
            self._window = (now, pan_deg, command)

    @property
    def speed_ratio(self) -> float:
        """Median observed / calibrated speed over the recent windows (NaN before any)."""
        return self.evidence.median

    @property
    def status(self) -> str:
        if len(self.evidence.ratios) >= EVIDENCE and abs(self.speed_ratio - 1.0) > TOLERANCE:
            return MISMATCH
        if self.nominal:
            return NOMINAL
        return CONFIRMED if len(self.evidence.ratios) >= EVIDENCE else UNCHECKED

    def pan_sigma(self, pan_deg: float, speed: float, age: float) -> float:
        """1-sigma of a reading `pan_deg` [deg from the zero position] taken `age` [s] before it is used while
        the axis turns at `speed` [deg/s]: count quantisation, the scale error (grows with the distance from
        the zero, which is where a wrong counts per degree shows), and the motion since the reading [deg]."""
        quantum = 1.0 / (abs(self.cal.counts_per_degree) * math.sqrt(12.0))
        status = self.status
        if status == MISMATCH:  # the observed speed says by how much the picture is off
            scale = max(abs(self.speed_ratio - 1.0), NOMINAL_SCALE_ERROR / 2)
        else:
            scale = NOMINAL_SCALE_ERROR if status == NOMINAL else CALIBRATED_SCALE_ERROR
        return math.sqrt(quantum ** 2 + (pan_deg * scale) ** 2 + (speed * age) ** 2)

    def message(self) -> str:
        if self.status == MISMATCH:
            return (f"observed pan speed is {self.speed_ratio:.2f} x the calibration's: the angles this driver "
                    "reports are wrong; run ptz_calibrate")
        if self.status == NOMINAL:
            return "running on the camera model's nominal figures (no calibration_file): run ptz_calibrate"
        return ""
