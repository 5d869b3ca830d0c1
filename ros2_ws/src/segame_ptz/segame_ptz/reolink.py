"""Reolink HTTP API client (POST /cgi-bin/api.cgi?cmd=X&token=T, JSON arrays), written for this driver.

Why not a library: the maintained Python wrappers (reolink_aio) are asyncio-only and cover
hundreds of commands; the driver needs four (Login, Logout, PtzCtrl, GetPtzCurPos) from a
synchronous control loop with strict timeouts. Behaviour:
- the token is renewed before its lease ends (at 80 % of leaseTime), the old one logged out;
- a command answered with rspCode -6 (please login first) logs in again and is retried once;
- -7 raises AuthError, -105 RateLimited, every other failure CameraError; every call has a timeout;
- close() logs out. The password is held in memory only, never logged.
"""

from __future__ import annotations

import time

import httpx

from .camera import AuthError, CameraError, RateLimited, SessionLimit, http_client

RENEW_FRACTION = 0.8  # renew the token at this fraction of its lease


class ReolinkClient:
    levels = tuple(range(1, 65))

    def __init__(self, base_url: str, username: str, password: str, timeout: float = 1.0,
                 tls_fingerprint: str | None = None, insecure_tls: bool = False, channel: int = 0) -> None:
        self._http = http_client(base_url, timeout, tls_fingerprint, insecure_tls)
        self._user, self._password = username, password
        self._channel = channel
        self._token: str | None = None
        self._renew_at = 0.0
        self.logins = 0

    def __repr__(self) -> str:  # never show the password
        return f"ReolinkClient({self._http.base_url!s}, user={self._user!r})"

    # ------------------------------------------------------------ transport
    def _post(self, cmd: str, body: list[dict], token: str | None) -> dict:
        params = {"cmd": cmd} | ({"token": token} if token else {})
        try:
            response = self._http.post("/cgi-bin/api.cgi", params=params, json=body)
        except httpx.TimeoutException:
            raise CameraError(f"{cmd}: no answer within {self._http.timeout.read} s") from None
        except httpx.HTTPError as exc:
            raise CameraError(f"{cmd}: {type(exc).__name__}") from None
        if response.status_code != 200:
            raise CameraError(f"{cmd}: HTTP {response.status_code}")
        try:
            reply = response.json()[0]
        except (ValueError, IndexError, KeyError, TypeError):
            raise CameraError(f"{cmd}: malformed reply") from None
        return reply

    @staticmethod
    def _rsp_code(reply: dict) -> int:
        return int(reply.get("error", {}).get("rspCode", -1)) if reply.get("code", 0) else 0

    # ------------------------------------------------------------ session
    def connect(self) -> None:
        self._login()

    def _login(self) -> None:
        body = [{"cmd": "Login", "param": {"User": {"Version": "0", "userName": self._user,
                                                     "password": self._password}}}]
        reply = self._post("Login", body, None)
        code = self._rsp_code(reply)
        if code == -7:
            raise AuthError("login failed: the camera rejected the user name or password (-7)")
        if code == -105:
            raise RateLimited("login refused: too many logins, the camera is locked for a while (-105)")
        if code == -5 and self._token:
            # our own previous session may be what fills the cap: end it, then try once more
            self._logout(self._token)
            self._token = None
            reply = self._post("Login", body, None)
            code = self._rsp_code(reply)
        if code == -5:
            raise SessionLimit("login refused: the camera's session limit is reached (-5)")
        if code:
            raise CameraError(f"login failed (rspCode {code})")
        token = reply["value"]["Token"]
        old = self._token
        self._token = str(token["name"])
        self._renew_at = time.monotonic() + RENEW_FRACTION * float(token.get("leaseTime", 3600))
        self.logins += 1
        if old:
            self._logout(old)

    def _logout(self, token: str) -> None:
        try:
            self._post("Logout", [{"cmd": "Logout", "param": {}}], token)
        except CameraError:
            pass  # best effort: the old lease ends on its own

    def close(self) -> None:
        if self._token:
            self._logout(self._token)
            self._token = None
        self._http.close()

    def _command(self, cmd: str, param: dict) -> dict:
        if self._token is None or time.monotonic() >= self._renew_at:
            self._login()
        body = [{"cmd": cmd, "action": 0, "param": param}]
        reply = self._post(cmd, body, self._token)
        if self._rsp_code(reply) == -6:  # token expired or camera rebooted: log in again, retry once
            self._token = None
            self._login()
            reply = self._post(cmd, body, self._token)
        code = self._rsp_code(reply)
        if code:
            raise CameraError(f"{cmd} failed (rspCode {code}: {reply.get('error', {}).get('detail', '')})")
        return reply.get("value", {})

    # ------------------------------------------------------------ PTZ
    def move(self, direction: int, level: int) -> None:
        op = "Right" if direction > 0 else "Left"
        self._command("PtzCtrl", {"channel": self._channel, "op": op, "speed": int(min(max(level, 1), 64))})

    def stop(self) -> None:
        self._command("PtzCtrl", {"channel": self._channel, "op": "Stop", "speed": 32})

    def position(self) -> float:
        value = self._command("GetPtzCurPos", {"PtzCurPos": {"channel": self._channel}})
        try:
            return float(value["PtzCurPos"]["Ppos"])
        except (KeyError, TypeError, ValueError):
            raise CameraError("GetPtzCurPos: no Ppos in the reply") from None
