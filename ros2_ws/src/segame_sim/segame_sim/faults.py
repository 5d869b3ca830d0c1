"""Fault injection shared by the fake cameras: POST /__fault {"mode", "seconds", "delay"}.

Modes: none | http500 | slow (every response `delay` s late) | drop (connections closed unanswered) |
reboot (drop everything for `seconds`, then come back re-homed and with no sessions) |
expire_tokens (sessions end now; Reolink only).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

MODES = ("none", "http500", "slow", "drop", "reboot", "expire_tokens")


class Faults:
    def __init__(self, on_reboot_start: Callable[[], None], on_reboot_end: Callable[[], None],
                 on_expire: Callable[[], None] = lambda: None) -> None:
        self._lock = threading.Lock()
        self.mode, self.until, self.delay = "none", 0.0, 2.0
        self._on_reboot_start, self._on_reboot_end, self._on_expire = on_reboot_start, on_reboot_end, on_expire
        self.reboots = 0

    def set(self, mode: str, seconds: float = 0.0, delay: float = 2.0) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown fault mode {mode!r}; one of {', '.join(MODES)}")
        with self._lock:
            if mode == "expire_tokens":
                self._on_expire()
                self.mode, self.until = "none", 0.0
                return
            self.mode, self.delay = mode, delay
            self.until = time.monotonic() + seconds if seconds > 0 else 0.0
        if mode == "reboot":
            self._on_reboot_start()

    def active(self) -> str:
        """The fault in force now (ending a timed one, and finishing a reboot, when its time is up)."""
        ended = None
        with self._lock:
            if self.mode != "none" and self.until and time.monotonic() > self.until:
                ended, self.mode, self.until = self.mode, "none", 0.0
            mode = self.mode
        if ended == "reboot":
            self.reboots += 1
            self._on_reboot_end()
        return mode

    def respond_delay(self) -> float:
        return self.delay if self.active() == "slow" else 0.0
