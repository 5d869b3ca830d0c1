"""The attacker path the red team flies: timed waypoints in the site's map frame (ENU, m), without ROS.

Three sources, one type: the plan's /segame/plan/attacker_path (z_k at t_k after its launch time), the
straight line a0 from the site's start to its goal over the horizon, and a CSV file (PATH_CSV_COLUMNS,
the same columns the sim's `path_csv` reads, docs/redteam.md). A waypoint without a height (the 2-D
game's z = 0) flies at `altitude`.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from segame_common.timed_path import sample_timed_path
from segame_common.validation import validate

MAX_PATH_ROWS = 100_000
MAX_PATH_BYTES = 16 * 1024 * 1024
PATH_CSV_COLUMNS = ("t_s", "x_m", "y_m", "z_m")  # z_m optional
Finite = Annotated[float, Field(allow_inf_nan=False, ge=-1.0e6, le=1.0e6)]


class PathRow(BaseModel):
    """One CSV row: t after launch [s], map position [m]; z_m empty or absent = the flight altitude."""

    model_config = ConfigDict(extra="ignore", frozen=True)
    t_s: Annotated[float, Field(allow_inf_nan=False, ge=0.0, le=1.0e5)]
    x_m: Finite
    y_m: Finite
    z_m: Finite | None = None


@dataclass(frozen=True)
class FlightPath:
    """z_k [m] (map frame) at t_k [s] after the launch; flown at constant velocity between waypoints."""

    times: np.ndarray  # (n,) strictly increasing, times[0] = 0
    points: np.ndarray  # (n, 3)

    def __post_init__(self) -> None:
        if self.times.ndim != 1 or len(self.times) < 2 or self.points.shape != (len(self.times), 3):
            raise ValueError("path: needs >= 2 waypoints, each with a time")
        if not (np.all(np.isfinite(self.times)) and np.all(np.isfinite(self.points))):
            raise ValueError("path: times and points must be finite")
        if np.any(np.diff(self.times) <= 0.0):
            raise ValueError("path: times must increase strictly")

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Position [m] and velocity [m/s] at t [s] after the launch; the ends held before and after."""
        return sample_timed_path(self.times, self.points, t)

    def max_speed(self) -> float:
        return float(np.max(np.linalg.norm(np.diff(self.points, axis=0), axis=1) / np.diff(self.times)))


def with_altitude(points: np.ndarray, altitude: float) -> np.ndarray:
    """Waypoints with z <= 0 (the 2-D game's) lifted to the flight altitude [m]."""
    out = np.array(points, dtype=float).reshape(-1, 3)
    out[out[:, 2] <= 0.0, 2] = altitude
    return out


def path_from_waypoints(times, points, altitude: float) -> FlightPath:
    """The plan's waypoints (times after its launch) as a path, time shifted so z_0 is at 0."""
    t = np.asarray(times, dtype=float)
    return FlightPath(t - t[0] if len(t) else t, with_altitude(np.asarray(points, dtype=float), altitude))


def straight_path(start: tuple[float, float], goal: tuple[float, float], horizon: float,
                  altitude: float) -> FlightPath:
    """a0: the straight line from the site's start to its goal over the horizon T_f."""
    if not (math.isfinite(horizon) and horizon > 0.0):
        raise ValueError(f"horizon: must be > 0 s, got {horizon!r}")
    return FlightPath(np.array([0.0, horizon]), np.array([[*start, altitude], [*goal, altitude]], dtype=float))


def read_path_csv(path: str | Path, altitude: float) -> FlightPath:
    """A path CSV (header naming t_s, x_m, y_m and optionally z_m); one-line ValueError naming row and column."""
    path = Path(path)
    try:
        if path.stat().st_size > MAX_PATH_BYTES:
            raise ValueError(f"{path}: larger than {MAX_PATH_BYTES} bytes")
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            if not set(PATH_CSV_COLUMNS[:3]) <= set(reader.fieldnames or ()):
                raise ValueError(f"{path}: header must name t_s, x_m, y_m (and optionally z_m), got "
                                 f"{reader.fieldnames}")
            rows = []
            for line, raw in enumerate(reader, start=2):
                if line > MAX_PATH_ROWS:
                    raise ValueError(f"{path}: more than {MAX_PATH_ROWS} rows")
                fields = {k: (v if v not in ("", None) else None) for k, v in raw.items() if k in PATH_CSV_COLUMNS}
                row = validate(PathRow, fields, prefix=f"{path}:{line}")
                rows.append([row.t_s, row.x_m, row.y_m, row.z_m if row.z_m is not None else altitude])
    except OSError as exc:
        raise ValueError(f"{path}: {exc.strerror}") from None
    data = np.array(rows, dtype=float).reshape(-1, 4)
    return path_from_waypoints(data[:, 0], data[:, 1:], altitude)
