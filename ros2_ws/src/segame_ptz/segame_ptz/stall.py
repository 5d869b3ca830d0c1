"""Is the camera still while the driver's motion model has it moving? Then its last move is not in force.

The driver sends a command only when the tracker's choice changes. A command the camera executes out of
order (a Stop answered late, after a newer move, on a slow link) leaves the axis stopped while the driver
believes its move is in force; the tracker keeps choosing that same move, and nothing is sent again. The
readings tell: the pan stays within a few reading steps of one value for `stall_time` while the model,
integrated between the readings, has the axis travel at least `min_travel`. Then the command is due again
(at most once per `resend_interval`); an axis held at an end stop only earns such a resend now and then.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

STALL_TIME = 1.0  # [s] still this long while moving in the model (well past any latency error)
STALL_TRAVEL = 1.0  # [deg] the least travel the model must predict over it (a slow level is not a stall)
STILL_STEPS = 3.0  # readings within this many reading steps of each other are "still"
STILL_FLOOR = 0.1  # [deg] and at least this
RESEND_INTERVAL = 2.0  # [s] between two resends
SUBSTEPS = 10  # the model's velocity is integrated at this many points between two readings


@dataclass
class _StillRun:
    start: float  # [s] the first reading of the run
    pan: float  # [deg] read then
    last: float  # [s] the latest reading
    predicted: float = 0.0  # [deg] travel the model predicts since `start`


class StallWatch:
    def __init__(self, quantum_deg: float, stall_time: float = STALL_TIME, min_travel: float = STALL_TRAVEL,
                 resend_interval: float = RESEND_INTERVAL) -> None:
        self.still_deg = max(STILL_STEPS * quantum_deg, STILL_FLOOR)
        self.stall_time = stall_time
        self.min_travel = max(min_travel, 5.0 * self.still_deg)
        self.resend_interval = resend_interval
        self.resends = 0  # how many times the readings made the driver send its command again
        self._run: _StillRun | None = None
        self._last_resend = -1e18

    def reset(self) -> None:
        self._run = None

    def observe(self, now: float, pan_deg: float, velocity_at: Callable[[float], float]) -> bool:
        """One reading [deg] at `now` [s]; `velocity_at(t)` [deg/s] is the model's axis. True: send again now."""
        run, moving = self._run, velocity_at(now) != 0.0
        if not moving or run is None or abs(pan_deg - run.pan) > self.still_deg:
            self._run = _StillRun(now, pan_deg, now) if moving else None
            return False
        step = (now - run.last) / SUBSTEPS
        run.predicted += sum(velocity_at(run.last + (k + 0.5) * step) for k in range(SUBSTEPS)) * step
        run.last = now
        due = now - self._last_resend >= self.resend_interval
        if now - run.start >= self.stall_time and abs(run.predicted) >= self.min_travel and due:
            self._run, self._last_resend = None, now
            self.resends += 1
            return True
        return False
