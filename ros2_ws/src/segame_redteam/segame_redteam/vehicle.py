"""What every vehicle client gives the flight core, whatever its link: telemetry in the map frame, the ways it
can be steered (FOLLOW the setpoints, HOLD, LAND, RETURN), and the link's clock."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

FOLLOW, HOLD, LAND, RETURN, OTHER = "follow", "hold", "land", "return", "other"
MODE, ARM, TAKEOFF_COMMAND = "mode", "arm", "takeoff"  # the commands the flight core sends, by what they ask

# How the vehicle answered a command (MAVLink's MAV_RESULT, mavlink.io/en/services/command.html, in the core's
# terms): done; refused for now (send it again later); refused for good (this vehicle never does it); working.
ACCEPTED, REFUSED, UNSUPPORTED, IN_PROGRESS = "accepted", "refused", "unsupported", "in_progress"


@dataclass(frozen=True)
class CommandAnswer:
    """The vehicle's last answer to one of the core's commands."""

    outcome: str  # ACCEPTED | REFUSED | UNSUPPORTED | IN_PROGRESS
    name: str  # the vehicle's own word for it, for the log (e.g. MAV_RESULT_DENIED)
    at: float  # [s] wall clock of its arrival


@dataclass(frozen=True)
class TruthSample:
    """The vehicle's state from its telemetry, in the map frame; t on the wall clock [s]."""

    t: float
    position: np.ndarray  # [m]
    velocity: np.ndarray  # [m/s]
    orientation: np.ndarray  # quaternion x, y, z, w of the body (FLU) in the map frame
    boot_ms: int
    geodetic_position: np.ndarray | None = None  # [m] map position from GLOBAL_POSITION_INT, when geodetic


@dataclass
class Telemetry:
    heard_at: float = -math.inf  # [s] wall clock of the last message from the vehicle (the link is alive)
    armed: bool = False
    mode: str = OTHER  # FOLLOW | HOLD | LAND | RETURN | OTHER
    mode_name: str = ""
    battery_pct: float = math.nan
    landed: bool | None = None
    truth: TruthSample | None = None
    answers: dict[str, CommandAnswer] = field(default_factory=dict)  # MODE | ARM | TAKEOFF_COMMAND -> last answer


class ClockOffset:
    """Vehicle boot time -> wall clock: the smallest (arrival - boot time) seen, the sample least delayed
    by the link; starts over when the boot time runs backwards (the vehicle rebooted)."""

    def __init__(self) -> None:
        self.offset = math.inf
        self._last_boot = -1

    def stamp(self, boot_ms: int, arrival: float) -> float:
        if boot_ms < self._last_boot:
            self.offset = math.inf
        self._last_boot = boot_ms
        self.offset = min(self.offset, arrival - boot_ms * 1e-3)
        return boot_ms * 1e-3 + self.offset
