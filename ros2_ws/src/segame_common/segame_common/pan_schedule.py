"""The triangular pan sweep of a directional sensor (paper eq. 3), on one clock for every node.

    psi(t) = psi0 + (2 dpsi / pi) asin(sin(2 pi (t - epoch) / T))

psi0: sweep centre, map frame [rad], counter-clockwise positive (REP 103); dpsi: signed
half-sweep [rad]; T: period [s]; epoch: the time the sweep is phased from [s] (UTC / ROS time),
carried in the plan so every camera, the sim and the detector agree on where a camera points.
The functions take numpy arrays or floats; the solver evaluates the same formula at its steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def pan_angle(t, psi0: float, half_sweep: float, period: float):
    """psi at `t` seconds after the epoch [rad] (paper eq. 3)."""
    return psi0 + (2.0 * half_sweep / math.pi) * np.arcsin(np.sin(2.0 * math.pi * np.asarray(t) / period))


def pan_rate(t, half_sweep: float, period: float):
    """d psi / dt at `t` seconds after the epoch [rad/s]: +-4 dpsi / T, the sweep's current direction."""
    return (4.0 * half_sweep / period) * np.sign(np.cos(2.0 * math.pi * np.asarray(t) / period))


@dataclass(frozen=True)
class PanSchedule:
    """One camera's sweep in absolute time; `plan_id` names the plan it came from ("" = parameters)."""

    psi0: float  # [rad]
    half_sweep: float  # [rad], signed
    period: float  # [s]
    epoch: float  # [s]
    plan_id: str = ""

    def __post_init__(self) -> None:
        for name in ("psi0", "half_sweep", "period", "epoch"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name}: must be finite, got {getattr(self, name)!r}")
        if self.period <= 0.0:
            raise ValueError(f"period: must be > 0 s, got {self.period!r}")

    def angle(self, t):
        """psi at absolute time `t` [rad]."""
        return pan_angle(np.asarray(t) - self.epoch, self.psi0, self.half_sweep, self.period)

    def rate(self, t):
        """d psi / dt at absolute time `t` [rad/s]."""
        return pan_rate(np.asarray(t) - self.epoch, self.half_sweep, self.period)

    @property
    def speed(self) -> float:
        """|d psi / dt| away from the reversals [rad/s]: 4 |dpsi| / T."""
        return 4.0 * abs(self.half_sweep) / self.period


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Angle wrapped to [-pi, pi) [rad] (a number, or an array elementwise)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
