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


class SessionLimit(CameraError):
    """The camera's session cap is reached (Reolink -5): wait for a session to end, not hammer it."""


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
    """httpx client with a timeout on every call.

    https needs either a pinned sha256 certificate fingerprint or the explicit `insecure_tls` opt-out.
    With a pin, the camera's certificate is fetched first (no credentials sent), compared with the pin,
    and then made the only trust anchor: every later handshake fails unless the camera presents that
    very certificate, so a password is never sent to an impostor.
    """
    if not base_url.startswith("https://"):
        return httpx.Client(base_url=base_url, timeout=timeout)
    if insecure_tls:
        return httpx.Client(base_url=base_url, timeout=timeout, verify=False)
    if not tls_fingerprint:
        raise ValueError("https camera: give tls_fingerprint (sha256 of its certificate) or set insecure_tls")
    url = httpx.URL(base_url)
    try:
        pem = ssl.get_server_certificate((url.host, url.port or 443), timeout=timeout)
    except OSError as exc:
        raise CameraError(f"TLS: cannot fetch the camera's certificate ({type(exc).__name__})") from None
    got = hashlib.sha256(ssl.PEM_cert_to_DER_cert(pem)).hexdigest()
    if got != tls_fingerprint.replace(":", "").lower():
        raise CameraError("TLS certificate does not match the pinned fingerprint; refusing to talk to this camera")
    ctx = ssl.create_default_context(cadata=pem)
    ctx.check_hostname = False  # cameras are addressed by IP; the pinned certificate is the identity
    ctx.verify_flags |= ssl.VERIFY_X509_PARTIAL_CHAIN  # the leaf itself is the anchor, CA flag or not
    return httpx.Client(base_url=base_url, timeout=timeout, verify=ctx)
