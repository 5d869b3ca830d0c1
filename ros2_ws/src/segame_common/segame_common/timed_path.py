"""Timed waypoints flown at constant velocity between them: the one piecewise-linear sampling that the red
team's path and the sim's reference path share (no ROS)."""

from __future__ import annotations

import numpy as np


def sample_timed_path(times: np.ndarray, points: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity at `t` on the path through points[k] at times[k] (strictly increasing, n >= 1):
    linear between waypoints, the first point held (at rest) before times[0] and the last after times[-1]."""
    if t <= times[0] or len(times) == 1:
        return points[0].copy(), np.zeros(points.shape[1])
    if t >= times[-1]:
        return points[-1].copy(), np.zeros(points.shape[1])
    i = int(np.searchsorted(times, t, side="right"))
    step = times[i] - times[i - 1]
    leg = points[i] - points[i - 1]
    return points[i - 1] + ((t - times[i - 1]) / step) * leg, leg / step
