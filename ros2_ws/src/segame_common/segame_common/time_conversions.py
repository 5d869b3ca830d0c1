"""builtin_interfaces/Time <-> seconds, exact to the nanosecond (UTC or ROS time; one clock everywhere)."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time

NANOSECONDS_PER_SECOND = 1_000_000_000


def time_from_seconds(seconds: float) -> Time:
    """A Time message for `seconds` [s]; rounds to the nearest ns, carrying into `sec` when it must."""
    if not math.isfinite(seconds):
        raise ValueError(f"time must be finite, got {seconds!r}")
    whole = math.floor(seconds)
    # seconds - whole is exact in binary floating point, so the fraction keeps every bit it has
    carry, nanosec = divmod(round((seconds - whole) * NANOSECONDS_PER_SECOND), NANOSECONDS_PER_SECOND)
    return Time(sec=int(whole + carry), nanosec=int(nanosec))


def seconds_from_time(t: Time) -> float:
    """Seconds [s] of a Time message."""
    return t.sec + t.nanosec * 1e-9
