"""HTTP(S) to a camera with a total deadline and a size cap on every exchange.

httpx's timeouts are per socket operation: a camera that dribbles its reply a byte at a time never
trips them. Here every socket operation of an exchange (connect, TLS handshake, each write and read,
headers included) gets the time left until the exchange's deadline, so an exchange ends within its
deadline whatever the peer does; the reply body is read in chunks and refused past `max_bytes`.
https needs a pinned certificate fingerprint or the explicit insecure opt-out (ConfigError otherwise).
"""

from __future__ import annotations

import hashlib
import math
import ssl
import threading
import time

import httpcore
import httpx

from .camera import CameraError, ConfigError

MAX_REPLY_BYTES = 256 * 1024  # the largest reply the driver reads (a SOAP GetProfiles) is a few KiB


class _Deadline(threading.local):
    at = math.inf  # [s, time.monotonic] when the exchange in progress on this thread must be over


_DEADLINE = _Deadline()


def _remaining(timeout: float | None) -> float:
    left = _DEADLINE.at - time.monotonic()
    if left <= 0.0:
        raise httpcore.ReadTimeout("the exchange's total deadline has passed")
    return left if timeout is None else min(timeout, left)


class _DeadlineStream(httpcore.NetworkStream):
    def __init__(self, inner: httpcore.NetworkStream) -> None:
        self._inner = inner

    def read(self, max_bytes: int, timeout: float | None = None) -> bytes:
        return self._inner.read(max_bytes, _remaining(timeout))

    def write(self, buffer: bytes, timeout: float | None = None) -> None:
        self._inner.write(buffer, _remaining(timeout))

    def close(self) -> None:
        self._inner.close()

    def start_tls(self, ssl_context: ssl.SSLContext, server_hostname: str | None = None,
                  timeout: float | None = None) -> httpcore.NetworkStream:
        return _DeadlineStream(self._inner.start_tls(ssl_context, server_hostname, _remaining(timeout)))

    def get_extra_info(self, info: str):
        return self._inner.get_extra_info(info)


class _DeadlineBackend(httpcore.NetworkBackend):
    def __init__(self) -> None:
        self._inner = httpcore.SyncBackend()

    def connect_tcp(self, host: str, port: int, timeout: float | None = None, local_address: str | None = None,
                    socket_options=None) -> httpcore.NetworkStream:
        return _DeadlineStream(self._inner.connect_tcp(host, port, _remaining(timeout), local_address,
                                                       socket_options))

    def sleep(self, seconds: float) -> None:
        self._inner.sleep(seconds)


class DeadlineTransport(httpx.HTTPTransport):
    """httpx's own transport (request mapping, errors, keep-alive) over the deadline backend."""

    def __init__(self, verify: ssl.SSLContext | bool = True) -> None:
        super().__init__(verify=verify)
        context = verify if isinstance(verify, ssl.SSLContext) else httpx.create_ssl_context(verify=verify)
        self._pool = httpcore.ConnectionPool(ssl_context=context, network_backend=_DeadlineBackend())


def check_address(base_url: str, tls_fingerprint: str | None, insecure_tls: bool) -> None:
    """ConfigError unless the address can be used as configured."""
    url = httpx.URL(base_url)
    if url.scheme not in ("http", "https") or not url.host:
        raise ConfigError(f"address {base_url!r}: must be http://HOST[:PORT] or https://HOST[:PORT]")
    if url.scheme == "https" and not insecure_tls and not tls_fingerprint:
        raise ConfigError("https camera: give tls_fingerprint (sha256 of its certificate, `openssl x509 "
                          "-fingerprint -sha256`) or set insecure_tls to opt out of pinning")


def http_client(base_url: str, timeout: float, tls_fingerprint: str | None, insecure_tls: bool) -> httpx.Client:
    """httpx client for `exchange`. With a pinned fingerprint the camera's certificate is fetched first (no
    credentials sent), compared with the pin, and then made the only trust anchor: every later handshake
    fails unless the camera presents that very certificate, so a password is never sent to an impostor."""
    check_address(base_url, tls_fingerprint, insecure_tls)
    if not base_url.startswith("https://"):
        return httpx.Client(base_url=base_url, timeout=timeout, transport=DeadlineTransport())
    if insecure_tls:
        return httpx.Client(base_url=base_url, timeout=timeout, transport=DeadlineTransport(verify=False))
    url = httpx.URL(base_url)
    try:
        pem = ssl.get_server_certificate((url.host, url.port or 443), timeout=timeout)
    except OSError as exc:
        raise CameraError(f"TLS: cannot fetch the camera's certificate ({type(exc).__name__})") from None
    got = hashlib.sha256(ssl.PEM_cert_to_DER_cert(pem)).hexdigest()
    if got != tls_fingerprint.replace(":", "").lower():
        raise ConfigError("TLS certificate does not match the pinned fingerprint; refusing to talk to this camera")
    ctx = ssl.create_default_context(cadata=pem)
    ctx.check_hostname = False  # cameras are addressed by IP; the pinned certificate is the identity
    ctx.verify_flags |= ssl.VERIFY_X509_PARTIAL_CHAIN  # the leaf itself is the anchor, CA flag or not
    return httpx.Client(base_url=base_url, timeout=timeout, transport=DeadlineTransport(verify=ctx))


def exchange(http: httpx.Client, path: str, what: str, deadline: float, max_bytes: int = MAX_REPLY_BYTES,
             **request) -> tuple[int, bytes]:
    """POST within `deadline` seconds in total, reading at most `max_bytes`: (HTTP status, body)."""
    _DEADLINE.at = time.monotonic() + deadline
    try:
        with http.stream("POST", path, **request) as response:
            declared = response.headers.get("content-length", "")
            if declared.isdigit() and int(declared) > max_bytes:
                raise CameraError(f"{what}: reply of {declared} bytes refused (at most {max_bytes})")
            body = bytearray()
            for chunk in response.iter_bytes():
                body += chunk
                if len(body) > max_bytes:
                    raise CameraError(f"{what}: reply longer than {max_bytes} bytes refused")
            return response.status_code, bytes(body)
    except httpx.TimeoutException:
        raise CameraError(f"{what}: no complete answer within {deadline} s") from None
    except httpx.HTTPError as exc:
        raise CameraError(f"{what}: {type(exc).__name__}") from None
    finally:
        _DEADLINE.at = math.inf
