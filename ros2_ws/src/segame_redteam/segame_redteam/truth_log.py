"""The red team's truth as a CSV file: one row per telemetry sample, in the map frame."""

from __future__ import annotations

import csv
import math
import threading

from .vehicle import TruthSample

TRUTH_COLUMNS = ("time_s", "boot_ms", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "qx", "qy", "qz", "qw",
                 "gps_x_m", "gps_y_m", "gps_z_m", "state")


class TruthLog:
    """Thread-safe (the link's reader thread writes); flushed every second of samples."""

    def __init__(self, path: str) -> None:
        self._file = open(path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(TRUTH_COLUMNS)
        self._lock = threading.Lock()
        self._rows = 0

    def write(self, sample: TruthSample, state: str) -> None:
        gps = sample.geodetic_position if sample.geodetic_position is not None else (math.nan,) * 3
        row = [f"{sample.t:.4f}", sample.boot_ms, *(f"{x:.4f}" for x in sample.position),
               *(f"{x:.4f}" for x in sample.velocity), *(f"{x:.5f}" for x in sample.orientation),
               *(f"{x:.3f}" for x in gps), state]
        with self._lock:
            if self._file.closed:
                return
            self._writer.writerow(row)
            self._rows += 1
            if self._rows % 20 == 0:
                self._file.flush()

    def close(self) -> None:
        with self._lock:
            self._file.close()
