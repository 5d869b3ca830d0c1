"""What the driver needs from a PTZ camera, whichever protocol speaks to it; errors it must tell apart."""

from __future__ import annotations

import hashlib
import ssl
from typing import Protocol

import httpx


class CameraError(RuntimeError):
    """The link failed (timeout, refused, HTTP error, protocol error): retry with backoff."""


class AuthError(CameraError):
    """The camera rejected the credentials: retrying soon cannot help and risks a login lockout."""


class RateLimited(CameraError):
    """The camera refuses logins for a while (Reolink -105): wait longer before the next attempt."""


class PanCamera(Protocol):
    """Continuous pan control with position read-back, in camera-native units."""

    levels: tuple[int, ...]  # speed levels the protocol can command (one where speed is ignored)

    def connect(self) -> None: ...

    def close(self) -> None: ...

    def move(self, direction: int, level: int) -> None:
        """Pan right (+1, camera-native positive) or left (-1) at a speed level until told otherwise."""

    def stop(self) -> None: ...

    def position(self) -> float:
        """Current pan in native units (Reolink: counts; ONVIF: generic space x in [-1, 1])."""


def http_client(base_url: str, timeout: float, tls_fingerprint: str | None, insecure_tls: bool) -> httpx.Client:
    """httpx client with a timeout on every call. For https either a pinned sha256 certificate
    fingerprint (self-signed camera certificates) or an explicit opt-out of verification."""
    if base_url.startswith("https://"):
        if not tls_fingerprint and not insecure_tls:
            raise ValueError("https camera: give tls_fingerprint (sha256 of its certificate) or set insecure_tls")
        ctx = ssl.create_default_context()
        ctx.check_hostname = False
        ctx.verify_mode = ssl.CERT_NONE  # trust comes from the pinned fingerprint, checked per response
        return httpx.Client(base_url=base_url, timeout=timeout, verify=ctx)
    return httpx.Client(base_url=base_url, timeout=timeout)


def check_pin(response: httpx.Response, tls_fingerprint: str | None) -> None:
    """Refuse a response whose TLS peer certificate does not match the pinned sha256 fingerprint."""
    if not tls_fingerprint:
        return
    stream = response.extensions.get("network_stream")
    ssl_object = stream.get_extra_info("ssl_object") if stream is not None else None
    der = ssl_object.getpeercert(binary_form=True) if ssl_object is not None else None
    got = hashlib.sha256(der).hexdigest() if der else ""
    if got != tls_fingerprint.replace(":", "").lower():
        raise CameraError("TLS certificate does not match the pinned fingerprint; refusing to talk to this camera")
