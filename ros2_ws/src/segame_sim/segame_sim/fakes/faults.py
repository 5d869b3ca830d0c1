"""Fault injection shared by the fake cameras: POST /__fault {"mode", "seconds", "delay"}.

Modes: none | http500 | slow (every response `delay` s late) | drop (connections closed unanswered) |
reboot (drop everything for `seconds`, then come back re-homed and with no sessions) |
expire_tokens (sessions end now; Reolink only) | and the hostile ones, what broken firmware or an
impostor on the camera's address sends: bad_shape (each reply the next of a list of malformed
bodies), dribble (the whole HTTP response, status line first, one byte every `delay` s), huge (a
reply that declares 2 GiB and streams filler until the client hangs up or `seconds` pass).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

MODES = ("none", "http500", "slow", "drop", "reboot", "expire_tokens", "bad_shape", "dribble", "huge")


class Faults:
    def __init__(self, on_reboot_start: Callable[[], None], on_reboot_end: Callable[[], None],
                 on_expire: Callable[[], None] = lambda: None) -> None:
        self._lock = threading.Lock()
        self.mode, self.until, self.delay = "none", 0.0, 2.0
        self._on_reboot_start, self._on_reboot_end, self._on_expire = on_reboot_start, on_reboot_end, on_expire
        self.reboots = 0

    def set(self, mode: str, seconds: float = 0.0, delay: float = 2.0) -> None:
        """Put `mode` in force for `seconds` (0: until another mode is set). A reboot in progress ends when its
        time is up or when another mode is set: the camera comes back re-homed either way."""
        if mode not in MODES:
            raise ValueError(f"unknown fault mode {mode!r}; one of {', '.join(MODES)}")
        with self._lock:
            rebooting = self.mode == "reboot"
            if mode == "expire_tokens":
                self._on_expire()
                self.mode, self.until = "none", 0.0
            else:
                self.mode, self.delay = mode, delay
                self.until = time.monotonic() + seconds if seconds > 0 else 0.0
        if rebooting:
            self.reboots += 1
            self._on_reboot_end()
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

    def next_bad(self, bodies: tuple[bytes, ...]) -> bytes:
        """The next malformed body of `bodies`, in turn."""
        with self._lock:
            self._bad = getattr(self, "_bad", -1) + 1
            return bodies[self._bad % len(bodies)]


HUGE_DECLARED = 2 * 1024 ** 3  # [bytes] what a `huge` reply claims
HUGE_CHUNK = b" " * 65536


def send_dribbled(wfile, status: int, body: bytes, content_type: str, delay: float, limit: float = 30.0) -> None:
    """The full HTTP/1.1 response a byte at a time; stops when the client hangs up or after `limit` s."""
    head = (f"HTTP/1.1 {status} OK\r\nContent-Type: {content_type}\r\nContent-Length: {len(body)}\r\n"
            "Connection: close\r\n\r\n").encode()
    end = time.monotonic() + limit
    try:
        for byte in head + body:
            if time.monotonic() > end:
                return
            wfile.write(bytes([byte]))
            wfile.flush()
            time.sleep(delay)
    except OSError:
        return


def send_huge(wfile, content_type: str, limit: float) -> int:
    """Headers declaring HUGE_DECLARED bytes, then filler until the client hangs up or `limit` s; bytes sent."""
    sent = 0
    end = time.monotonic() + max(limit, 1.0)
    try:
        wfile.write((f"HTTP/1.1 200 OK\r\nContent-Type: {content_type}\r\nContent-Length: {HUGE_DECLARED}\r\n"
                     "Connection: close\r\n\r\n").encode())
        while time.monotonic() < end and sent < HUGE_DECLARED:
            wfile.write(HUGE_CHUNK)
            sent += len(HUGE_CHUNK)
    except OSError:
        pass
    return sent
