"""Closed-loop tracking of a pan schedule with only continuous moves (there is no absolute pan).

Every control tick the tracker predicts, from the calibration, where the axis will be over the
next `horizon` seconds under each candidate command (stop, or left / right at each calibrated
level): the command acts after the latency; a stop or a reversal while moving first coasts for
the level's overshoot. It sends the candidate whose predicted path stays closest to the schedule
(sum of squared errors at `samples` instants). This times reversals and stops ahead of the
turning points, so overshoot and latency are compensated rather than corrected after the fact.
Angles here are camera degrees (clockwise from the camera's home, as the camera counts).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .calibration import Calibration

STOP = (0, 0)


@dataclass
class Motion:
    """What the tracker believes the axis does: direction and level index, since when."""

    direction: int = 0
    level_index: int = 0
    since: float = -1e9  # when the command was sent [s]
    coast_until: float = -1e9  # end of a coast in progress [s]
    coast_velocity: float = 0.0  # [deg/s]
    after_coast: tuple[int, int] = STOP


class PanTracker:
    def __init__(self, calibration: Calibration, horizon: float = 2.0, samples: int = 10,
                 switch_penalty: float = 0.02) -> None:
        self.cal = calibration
        self.horizon = horizon
        self.samples = samples
        self.switch_penalty = switch_penalty  # [deg^2] discourages chattering between equal candidates
        self.motion = Motion()
        self.candidates = [STOP] + [(d, i) for i in range(len(calibration.levels)) for d in (-1, 1)]

    def reset(self) -> None:
        """Forget the assumed motion (after a reconnect the camera may be doing anything)."""
        self.motion = Motion()

    def _velocity(self, command: tuple[int, int]) -> float:
        d, i = command
        return 0.0 if d == 0 else d * self.cal.speeds[i]

    def predict(self, now: float, position: float, command: tuple[int, int], times: np.ndarray) -> np.ndarray:
        """Positions [deg] at `times` if `command` is sent at `now` from `position`."""
        m = self.motion
        lat = self.cal.latency
        current = (m.direction, m.level_index)
        v_now = self._velocity(current)
        if now < m.coast_until:
            v_now = m.coast_velocity
        # segments: (start time, velocity)
        segments: list[tuple[float, float]] = [(now, v_now)]
        t_eff = now + lat
        if now < m.coast_until:  # the coast in progress ends first
            segments.append((m.coast_until, self._velocity(m.after_coast)))
            if command != m.after_coast:
                segments.append((max(t_eff, m.coast_until), self._velocity(command)))
        elif command != current:
            v_cmd = self._velocity(command)
            reversing = v_now != 0.0 and (v_cmd == 0.0 or np.sign(v_cmd) != np.sign(v_now))
            if reversing:
                coast = self.cal.coast_time(m.level_index)
                segments.append((t_eff + coast, v_cmd))
            else:
                segments.append((t_eff, v_cmd))
        starts = np.array([s[0] for s in segments])
        vels = np.array([s[1] for s in segments])
        out = np.empty_like(times)
        for k, t in enumerate(times):
            ends = np.append(starts[1:], np.inf)
            dur = np.clip(np.minimum(ends, t) - starts, 0.0, None)
            out[k] = position + float(np.sum(vels * dur))
        return np.clip(out, 0.0, self.cal.pan_range)

    def choose(self, now: float, position: float, target: Callable[[np.ndarray], np.ndarray]) -> tuple[int, int]:
        """Best command (direction, level index) for the next tick; target(t) gives schedule degrees."""
        times = now + self.cal.latency + np.linspace(0.0, self.horizon, self.samples)
        goal = target(times)
        current = (self.motion.direction, self.motion.level_index)
        best, best_cost = current, np.inf
        for cand in self.candidates:
            err = self.predict(now, position, cand, times) - goal
            cost = float(np.mean(err * err)) + (0.0 if cand == current else self.switch_penalty)
            if cost < best_cost:
                best, best_cost = cand, cost
        return best

    def sent(self, now: float, command: tuple[int, int]) -> None:
        """Record that `command` was sent at `now` (updates the motion model, coasts included)."""
        m = self.motion
        current = (m.direction, m.level_index)
        if command == current:
            return
        v_now = m.coast_velocity if now < m.coast_until else self._velocity(current)
        v_cmd = self._velocity(command)
        t_eff = now + self.cal.latency
        if now < m.coast_until:
            m.after_coast = command
        elif v_now != 0.0 and (v_cmd == 0.0 or np.sign(v_cmd) != np.sign(v_now)):
            m.coast_velocity = v_now
            m.coast_until = t_eff + self.cal.coast_time(m.level_index)
            m.after_coast = command
        m.direction, m.level_index, m.since = command[0], command[1], now
