"""When a cued camera is back on its sweep: the judge shared by the cue's unit test (segame_ptz/test/test_cue.py,
on the driver tests' own simulated axis) and bench_cue.py (on the fake camera's pan model)."""

from __future__ import annotations

import math


class Rejoin:
    """Fed |pan - psi(t)| [rad] at each instant after the cue's end: the pan is back on its schedule at the first
    instant from which the error stays within `within` for `held` s (passing through the schedule on the way is
    not being on it); the errors from when that is known (`held` s later) on are kept for their RMS."""

    def __init__(self, within: float = math.radians(1.0), held: float = 2.0) -> None:
        self.within, self.held = within, held
        self.back_at = math.inf  # [s] the instant the pan was back on its schedule
        self._since = math.inf  # [s] the start of the current run within `within`
        self.errors: list[float] = []  # [rad] from back_at on

    def add(self, t: float, error: float) -> None:
        if self.back_at == math.inf:
            self._since = min(self._since, t) if error <= self.within else math.inf
            if t - self._since >= self.held:
                self.back_at = self._since
        if self.back_at < math.inf:
            self.errors.append(error)

    def rms_degrees(self) -> float:
        """RMS of the errors since back_at [deg]; infinite when the pan never got back."""
        if not self.errors:
            return math.inf
        return math.degrees(math.sqrt(sum(e * e for e in self.errors) / len(self.errors)))
