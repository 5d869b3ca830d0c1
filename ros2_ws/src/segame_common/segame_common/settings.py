"""A node core's settings as a frozen dataclass: each field carries its description and range, from which the
node declares its ROS parameters, and the same range is checked when the dataclass is built."""

from __future__ import annotations

import math
from dataclasses import field, fields


def setting(default, description: str, lo=None, hi=None):
    """A dataclass field with its description and its [lo, hi] range (None: no range, e.g. a topic name)."""
    return field(default=default, metadata={"description": description, "range": (lo, hi)})


def check_settings(config) -> None:
    """ValueError naming the first field that is not finite or lies outside its range."""
    for f in fields(config):
        value = getattr(config, f.name)
        lo, hi = f.metadata["range"]
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"{f.name}: must be finite, got {value!r}")
        if lo is not None and not lo <= value <= hi:
            raise ValueError(f"{f.name}: {value!r} is outside [{lo}, {hi}]")
