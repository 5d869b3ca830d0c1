"""Kinematic pan axis of a PTZ camera, as the fake cameras simulate it (no ROS, no network).

Camera-native units on purpose: degrees, clockwise from the camera's home (increasing with
the "Right" command), raw counts for position read-back. What it models, from measurements
on an RLC-823A:
- speed tiers: level 1..64 -> deg/s (1.5, 2.9, 4.6, 6.1, 7.8 for 1-5 at zoom 0; linear beyond);
- command latency: a command takes effect `latency` seconds after it arrives;
- overshoot: after Stop (and before a reversal) the axis coasts on for about 1.09 s of travel
  (1.6 deg at level 1 .. 8.5 deg at level 5); units differ in how the coast slows (`coast_shape`):
  "hold" runs on at the commanded speed for `coast_time` then halts (the RLC-823A as measured),
  "linear" decays linearly to rest over `coast_time` (half the distance), "fast" decays exponentially
  (time constant a quarter of `coast_time`) and halts at `coast_time` (a quarter of the distance);
- hard limits [0, 355] deg, counts = round(deg * counts_per_degree).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

RLC823A_SPEEDS = (1.5, 2.9, 4.6, 6.1, 7.8)  # [deg/s] measured, levels 1-5


def tier_speed(level: int) -> float:
    """Pan speed [deg/s] of a speed level 1..64 (measured for 1-5, linear at 1.56 deg/s per level beyond)."""
    level = max(1, min(64, int(level)))
    return RLC823A_SPEEDS[level - 1] if level <= 5 else RLC823A_SPEEDS[-1] + 1.56 * (level - 5)


@dataclass
class PanModelConfig:
    counts_per_degree: float = 20.0  # [counts/deg]; not documented by Reolink, calibrate it
    latency: float = 0.05  # [s] command to motion
    coast_time: float = 1.09  # [s] travel time after Stop at the current speed (overshoot = speed * coast)
    overshoot: bool = True
    pan_min: float = 0.0  # [deg]
    pan_max: float = 355.0  # [deg]
    start_pan: float = 177.5  # [deg]
    speed_factor: float = 1.0  # this unit's speeds relative to the RLC-823A table (units differ)
    speed_per_level: float | None = None  # [deg/s per level] a unit whose speed is linear in the level instead
    coast_on_reversal: bool = True  # a reversal while moving coasts like a Stop first (else it turns at once)
    coast_shape: str = "hold"  # hold | linear | fast: how the speed falls during the coast (see the docstring)


FAST_DECAY = 4.0  # a "fast" coast's speed is v exp(-FAST_DECAY s) at the fraction s of coast_time


def coast_fraction(shape: str, s: float) -> float:
    """Travel after the fraction s in [0, 1] of the coast, as a fraction of v * coast_time."""
    s = min(max(s, 0.0), 1.0)
    if shape == "linear":
        return s - 0.5 * s * s
    if shape == "fast":
        return (1.0 - math.exp(-FAST_DECAY * s)) / FAST_DECAY
    return s


def coast_speed(shape: str, s: float) -> float:
    """Speed at the fraction s of the coast, as a fraction of the speed when it began."""
    if shape == "linear":
        return 1.0 - s
    if shape == "fast":
        return math.exp(-FAST_DECAY * s)
    return 1.0


@dataclass
class _Command:
    at: float  # when it takes effect [s, clock]
    direction: int  # -1 Left, 0 Stop, +1 Right
    level: int


@dataclass
class PanModel:
    config: PanModelConfig = field(default_factory=PanModelConfig)
    clock: Callable[[], float] = time.monotonic
    on_command: Callable[[int, int], None] | None = None  # sees every command as it arrives (a test's log)

    def __post_init__(self) -> None:
        self._lock = threading.Lock()
        self._t = self.clock()
        self._pan = self.config.start_pan
        self._velocity = 0.0  # [deg/s], + = Right
        self._coast_until = -1.0  # while coasting, the coast's profile moves the axis until then
        self._coast_start, self._coast_p0, self._coast_v0 = 0.0, 0.0, 0.0  # when, where and how fast it began
        self._after_coast: tuple[int, int] | None = None  # (direction, level) to start when coasting ends
        self._queue: list[_Command] = []

    # ------------------------------------------------------------ commands
    def command(self, direction: int, level: int = 1) -> None:
        """Left (-1), Stop (0) or Right (+1) at a speed level; effective after the latency."""
        with self._lock:
            self._advance(self.clock())
            self._queue.append(_Command(self._t + self.config.latency, int(direction), int(level)))
            if self.on_command is not None:  # under the lock: the log's order is the order of arrival
                self.on_command(int(direction), int(level))

    def reset(self, pan: float | None = None) -> None:
        """Power cycle: motion stops, pending commands are lost, optionally a new position."""
        with self._lock:
            self._t = self.clock()
            self._velocity, self._coast_until, self._after_coast, self._queue = 0.0, -1.0, None, []
            if pan is not None:
                self._pan = pan

    # ------------------------------------------------------------ state
    def pan_degrees(self) -> float:
        with self._lock:
            self._advance(self.clock())
            return self._pan

    def state(self) -> tuple[float, float]:
        """(pan [deg], velocity [deg/s]) at the same instant, in camera degrees (+ = Right, clockwise)."""
        with self._lock:
            self._advance(self.clock())
            return self._pan, self._velocity

    def counts(self) -> int:
        return int(round(self.pan_degrees() * self.config.counts_per_degree))

    def moving(self) -> bool:
        with self._lock:
            self._advance(self.clock())
            return self._velocity != 0.0

    # ------------------------------------------------------------ integration
    def _speed(self, level: int) -> float:
        if self.config.speed_per_level is not None:
            return self.config.speed_per_level * max(1, min(64, int(level))) * self.config.speed_factor
        return tier_speed(level) * self.config.speed_factor

    def _apply(self, cmd: _Command) -> None:
        speed = self._speed(cmd.level) * cmd.direction
        moving = self._velocity != 0.0
        coasting = self._coast_until > cmd.at
        if cmd.direction == 0:
            if moving and not coasting and self.config.overshoot:
                self._begin_coast(cmd.at)
                self._after_coast = None
            elif not coasting:
                self._velocity = 0.0
            else:
                self._after_coast = None
        elif moving and (speed > 0) != (self._velocity > 0) and self.config.overshoot and \
                (self.config.coast_on_reversal or coasting):
            if not coasting:
                self._begin_coast(cmd.at)
            self._after_coast = (cmd.direction, cmd.level)  # reverse once the coast ends
        elif coasting:
            self._after_coast = (cmd.direction, cmd.level)
        else:
            self._velocity = speed

    def _begin_coast(self, at: float) -> None:
        self._coast_until = at + self.config.coast_time
        self._coast_start, self._coast_p0, self._coast_v0 = at, self._pan, self._velocity

    def _integrate(self, until: float) -> None:
        shape, coast = self.config.coast_shape, self.config.coast_time
        while self._t < until:
            step_end = until
            coasting = self._coast_until > self._t
            if coasting:
                step_end = min(until, self._coast_until)
                s = (step_end - self._coast_start) / coast if coast > 0 else 1.0
                self._pan = self._coast_p0 + self._coast_v0 * coast * coast_fraction(shape, s)
                self._velocity = self._coast_v0 * coast_speed(shape, s)
            else:
                self._pan += self._velocity * (step_end - self._t)
            if (self._pan <= self.config.pan_min and self._velocity < 0.0) or \
                    (self._pan >= self.config.pan_max and self._velocity > 0.0):  # runs into an end stop
                self._pan = min(max(self._pan, self.config.pan_min), self.config.pan_max)
                self._velocity = 0.0
                self._coast_p0, self._coast_v0 = self._pan, 0.0  # an end stop ends the coast's travel too
            self._t = step_end
            if self._coast_until > 0 and self._t >= self._coast_until:
                self._coast_until = -1.0
                nxt, self._after_coast = self._after_coast, None
                self._velocity = 0.0 if nxt is None else self._speed(nxt[1]) * nxt[0]

    def _advance(self, now: float) -> None:
        self._queue.sort(key=lambda c: c.at)
        while self._queue and self._queue[0].at <= now:
            cmd = self._queue.pop(0)
            self._integrate(cmd.at)
            self._apply(cmd)
        self._integrate(now)
