"""The one retry delay of the project: exponential backoff with downward jitter, capped.

Every link that reconnects (a camera's PTZ session, its video stream) waits base, 2 base, 4 base ... up
to `cap` between attempts. The jitter only shortens a delay (by up to 20 %), so a peer that comes back
is tried again within `cap`, and peers restarted together do not retry in step.
"""

from __future__ import annotations

import random

MAX_DOUBLINGS = 60  # 2**60 base passes any cap; beyond it the float would overflow


class Backoff:
    """Exponential backoff with jitter: base, 2 base, 4 base ... up to cap [s]."""

    def __init__(self, base: float = 0.5, cap: float = 30.0, rng: random.Random | None = None) -> None:
        self.base, self.cap = base, cap
        self.failures = 0
        self._rng = rng or random.Random()

    def next_delay(self, floor: float = 0.0) -> float:
        """The next wait [s]: doubling from `base`, jittered down by up to 20% so that it never passes `cap`;
        at least `floor` (a wait the peer asked for)."""
        self.failures += 1
        delay = min(self.cap, self.base * 2.0 ** min(self.failures - 1, MAX_DOUBLINGS))
        return max(floor, delay * (0.8 + 0.2 * self._rng.random()))

    def reset(self) -> None:
        """After a success: the next failure waits `base` again."""
        self.failures = 0
