"""What the driver needs from a PTZ camera, whichever protocol speaks to it; errors it must tell apart."""

from __future__ import annotations

from typing import Protocol


class CameraError(RuntimeError):
    """The link failed (timeout, refused, HTTP error, protocol error): retry with backoff."""


class AuthError(CameraError):
    """The camera rejected the credentials: retrying soon cannot help and risks a login lockout."""


class RateLimited(CameraError):
    """The camera refuses logins for a while (Reolink -105): wait longer before the next attempt."""


class ConfigError(CameraError):
    """The driver's own settings cannot work (an https address without a pinned certificate, ...):
    retrying cannot help until the configuration is fixed."""


class SessionLimit(CameraError):
    """The camera's session cap is reached (Reolink -5): wait for a session to end, not hammer it."""


class LoginDeferred(CameraError):
    """This driver's own login budget is spent (it keeps under the camera's -105 threshold, which other
    clients' logins share): wait `retry_after` seconds, then log in."""

    def __init__(self, message: str, retry_after: float) -> None:
        super().__init__(message)
        self.retry_after = retry_after  # [s]


class PanCamera(Protocol):
    """Continuous pan control with position read-back, in camera-native units."""

    levels: tuple[int, ...]  # speed levels the protocol can command (one where speed is ignored)

    def connect(self) -> None: ...

    def close(self) -> None: ...

    def move(self, direction: int, level: int) -> None:
        """Pan right (+1, camera-native positive) or left (-1) at a speed level until told otherwise."""

    def stop(self) -> None: ...

    def halt(self) -> None:
        """Stop without starting a new session: sent before the driver gives the link up."""

    def position(self) -> float:
        """Current pan in native units (Reolink: counts; ONVIF: generic space x in [-1, 1])."""
