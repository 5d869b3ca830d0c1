"""Reolink HTTP API client (POST /cgi-bin/api.cgi?cmd=X&token=T, JSON arrays), written for this driver.

Why not a library: the maintained Python wrappers (reolink_aio) are asyncio-only and cover
hundreds of commands; the driver needs four (Login, Logout, PtzCtrl, GetPtzCurPos) from a
synchronous control loop with strict timeouts. Behaviour:
- the token is renewed before its lease ends (at 80 % of leaseTime), the old one logged out;
- a command answered with rspCode -6 (please login first) logs in again and is retried once;
- -7 raises AuthError, -105 RateLimited, every other failure CameraError; every call has a timeout;
- close() logs out. The password is held in memory only, never logged;
- every exchange has a total deadline and a size cap (link.py), and every reply is checked against
  its schema below before a field of it is used: a broken or hostile camera costs a CameraError.
Replies may carry fields this driver does not read (firmware versions add them): those are ignored.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field
from segame_common.bounded_load import LoadError, load_json
from segame_common.validation import SchemaError, validate

from .camera import AuthError, CameraError, LoginDeferred, RateLimited, SessionLimit
from .link import MAX_REPLY_BYTES, exchange, http_client

RENEW_FRACTION = 0.8  # renew the token at this fraction of its lease
Int = Annotated[int, Field(strict=True)]
Real = Annotated[float, Field(strict=True, allow_inf_nan=False)]


class _Reply(BaseModel):
    model_config = ConfigDict(extra="ignore", frozen=True)


class ReplyError(_Reply):
    rspCode: Int  # noqa: N815 - the camera's spelling
    detail: Annotated[str, Field(strict=True, max_length=512)] = ""


class CommandReply(_Reply):
    """One element of the JSON array the camera answers: code 0 with a value, or an error."""

    cmd: Annotated[str, Field(strict=True, max_length=64)] = ""
    code: Int
    value: dict = {}
    error: ReplyError | None = None

    @property
    def rsp_code(self) -> int:
        if self.code == 0:
            return 0
        return self.error.rspCode if self.error is not None else -1


class Token(_Reply):
    name: Annotated[str, Field(strict=True, min_length=1, max_length=128)]
    leaseTime: Annotated[int, Field(strict=True, ge=1, le=86_400)] = 3600  # noqa: N815 - [s]


class LoginValue(_Reply):
    Token: Token  # noqa: N815


class PanPosition(_Reply):
    Ppos: Real  # noqa: N815 - [counts]


class PositionValue(_Reply):
    PtzCurPos: PanPosition  # noqa: N815


def parse_reply(cmd: str, status: int, body: bytes) -> CommandReply:
    """The one reply of a single-command request, checked against its schema; CameraError otherwise."""
    if status != 200:
        raise CameraError(f"{cmd}: HTTP {status}")
    try:
        data = load_json(body, f"{cmd} reply", MAX_REPLY_BYTES)
        if not isinstance(data, list) or len(data) != 1:
            raise SchemaError(f"{cmd} reply", "must be a JSON array of one command result")
        return validate(CommandReply, data[0], prefix=f"{cmd} reply")
    except (LoadError, SchemaError) as exc:
        raise CameraError(str(exc)) from None


def reply_value(cmd: str, schema: type[_Reply], value: dict) -> _Reply:
    try:
        return validate(schema, value, prefix=f"{cmd} reply.value")
    except SchemaError as exc:
        raise CameraError(str(exc)) from None


class LoginBudget:
    """At most `logins` login attempts in any `window` seconds, counted across every client of one driver;
    the last one is kept for a login whose only purpose is to send Stop.

    An RLC-823A answers -105 and refuses logins for a while after about six in a minute, counting every
    client's. A driver that kept within its own backoff could still be the one that trips it, beside a
    viewer app or an NVR logging in; this budget keeps the driver's share well under the threshold. When
    the session is lost while the camera pans and the budget is spent, the reserved login still stops it.
    """

    def __init__(self, logins: int = 4, window: float = 60.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.logins, self.window, self._clock = logins, window, clock
        self._attempts: deque[float] = deque()

    def _expire(self, now: float) -> None:
        while self._attempts and self._attempts[0] <= now - self.window:
            self._attempts.popleft()

    def available(self, to_stop: bool = False) -> bool:
        self._expire(self._clock())
        return len(self._attempts) < self.logins - (0 if to_stop else 1)

    def check(self, to_stop: bool = False) -> None:
        """LoginDeferred (with the wait) when the budget is spent (`to_stop`: the reserved login may be used)."""
        if not self.available(to_stop):
            wait = self._attempts[0] + self.window - self._clock()
            raise LoginDeferred(f"login budget spent ({self.logins} in {self.window:.0f} s, kept under the "
                                f"camera's -105 lockout): next login in {wait:.1f} s", wait)

    def spend(self) -> None:
        """Count one login the camera answered. A refused connection or a timeout is not counted: the
        camera cannot have counted a login it never answered, and counting them would keep a camera that
        comes back on its port waiting for the budget instead of the backoff."""
        self._attempts.append(self._clock())


class ReolinkClient:
    levels = tuple(range(1, 65))

    def __init__(self, base_url: str, username: str, password: str, timeout: float = 1.0,
                 tls_fingerprint: str | None = None, insecure_tls: bool = False, channel: int = 0,
                 login_budget: LoginBudget | None = None) -> None:
        self._http = http_client(base_url, timeout / 2.0, tls_fingerprint, insecure_tls)
        self._deadline = timeout  # [s] total, per exchange
        self._user, self._password = username, password
        self._channel = channel
        self._token: str | None = None
        self._renew_at = 0.0
        self.logins = 0
        self.budget = login_budget or LoginBudget()

    def __repr__(self) -> str:  # never show the password
        return f"ReolinkClient({self._http.base_url!s}, user={self._user!r})"

    # ------------------------------------------------------------ transport
    def _post(self, cmd: str, body: list[dict], token: str | None) -> CommandReply:
        params = {"cmd": cmd} | ({"token": token} if token else {})
        status, raw = exchange(self._http, "/cgi-bin/api.cgi", cmd, self._deadline, params=params, json=body)
        if cmd == "Login":
            self.budget.spend()  # the camera answered (whatever it said): it has counted this login
        return parse_reply(cmd, status, raw)

    # ------------------------------------------------------------ session
    def connect(self) -> None:
        self._login()

    def _login(self, to_stop: bool = False) -> None:
        self.budget.check(to_stop)
        body = [{"cmd": "Login", "param": {"User": {"Version": "0", "userName": self._user,
                                                     "password": self._password}}}]
        reply = self._post("Login", body, None)
        code = reply.rsp_code
        if code == -7:
            raise AuthError("login failed: the camera rejected the user name or password (-7)")
        if code == -105:
            raise RateLimited("login refused: too many logins, the camera is locked for a while (-105)")
        if code == -5 and self._token:
            # our own previous session may be what fills the cap: end it, then try once more
            self._logout(self._token)
            self._token = None
            self.budget.check(to_stop)
            reply = self._post("Login", body, None)
            code = reply.rsp_code
        if code == -5:
            raise SessionLimit("login refused: the camera's session limit is reached (-5)")
        if code:
            raise CameraError(f"login failed (rspCode {code})")
        token = reply_value("Login", LoginValue, reply.value).Token
        old = self._token
        self._token = token.name
        self._renew_at = time.monotonic() + RENEW_FRACTION * token.leaseTime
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

    def _command(self, cmd: str, param: dict, renew: bool = True) -> dict:
        """Run one command (logging in first when the token is due, unless `renew` is off; a renewal waits
        while the login budget is spent, the token being still valid); its reply's value."""
        if self._token is None or (renew and time.monotonic() >= self._renew_at and self.budget.available()):
            self._login()
        body = [{"cmd": cmd, "action": 0, "param": param}]
        reply = self._post(cmd, body, self._token)
        if reply.rsp_code == -6:  # token expired or camera rebooted: log in again, retry once
            self._token = None
            self._login(to_stop=not renew)
            reply = self._post(cmd, body, self._token)
        code = reply.rsp_code
        if code:
            detail = reply.error.detail if reply.error is not None else ""
            raise CameraError(f"{cmd} failed (rspCode {code}: {detail})")
        return reply.value

    # ------------------------------------------------------------ PTZ
    def move(self, direction: int, level: int) -> None:
        op = "Right" if direction > 0 else "Left"
        self._command("PtzCtrl", {"channel": self._channel, "op": op, "speed": int(min(max(level, 1), 64))})

    def halt(self) -> None:
        """Stop on the session as it is: the last command before the link is given up (a token refused
        renewal by a lockout is still valid until its lease ends). Only a session the camera has ended is
        logged in again, on the login the budget keeps for this."""
        if self._token is None:
            self._login(to_stop=True)
        self._command("PtzCtrl", {"channel": self._channel, "op": "Stop", "speed": 32}, renew=False)

    def stop(self) -> None:
        self._command("PtzCtrl", {"channel": self._channel, "op": "Stop", "speed": 32})

    def position(self) -> float:
        value = self._command("GetPtzCurPos", {"PtzCurPos": {"channel": self._channel}})
        return reply_value("GetPtzCurPos", PositionValue, value).PtzCurPos.Ppos
