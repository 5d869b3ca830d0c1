"""ONVIF PTZ client (SOAP 1.2, WS-Security UsernameToken digest), written for this driver.

Why not onvif-zeep-async: it is asyncio-only and loads the full WSDL set at start; the driver
needs GetProfiles, ContinuousMove, Stop and GetStatus from a synchronous loop with strict
timeouts, so it builds those four envelopes itself. On Reolink cameras ContinuousMove's
velocity magnitude is ignored, so only one speed level exists here (`levels = (1,)`), and
AbsoluteMove is not used (accepted and ignored, or a fault, depending on the model).
Position: the generic pan space, x in [-1, 1].
Replies are parsed with defusedxml (no DTDs, no entity expansion, no external references), within
a total deadline and a size cap (link.py), and the fields read are checked against the schemas below.
"""

from __future__ import annotations

import base64
import hashlib
import os
import xml.etree.ElementTree as ET
from datetime import datetime, timezone
from typing import Annotated
from xml.sax.saxutils import escape

import defusedxml.ElementTree as SafeET
from defusedxml import DefusedXmlException
from pydantic import BaseModel, ConfigDict, Field
from segame_common.validation import SchemaError, validate

from .camera import AuthError, CameraError
from .link import exchange, http_client

NS = {
    "s": "http://www.w3.org/2003/05/soap-envelope",
    "tptz": "http://www.onvif.org/ver20/ptz/wsdl",
    "trt": "http://www.onvif.org/ver10/media/wsdl",
    "tt": "http://www.onvif.org/ver10/schema",
}
WSSE = "http://docs.oasis-open.org/wss/2004/01/oasis-200401-wss-wssecurity-secext-1.0.xsd"
WSU = "http://docs.oasis-open.org/wss/2004/01/oasis-200401-wss-wssecurity-utility-1.0.xsd"
DIGEST = "http://docs.oasis-open.org/wss/2004/01/oasis-200401-wss-username-token-profile-1.0#PasswordDigest"


def security_header(username: str, password: str) -> str:
    """WS-Security UsernameToken with PasswordDigest = Base64(SHA-1(nonce + created + password))."""
    nonce = os.urandom(16)
    created = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")
    digest = base64.b64encode(hashlib.sha1(nonce + created.encode() + password.encode()).digest()).decode()
    return (f'<wsse:Security xmlns:wsse="{WSSE}" xmlns:wsu="{WSU}"><wsse:UsernameToken>'
            f"<wsse:Username>{escape(username)}</wsse:Username>"
            f'<wsse:Password Type="{DIGEST}">{digest}</wsse:Password>'
            f"<wsse:Nonce>{base64.b64encode(nonce).decode()}</wsse:Nonce>"
            f"<wsu:Created>{created}</wsu:Created></wsse:UsernameToken></wsse:Security>")


class _Field(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ProfileToken(_Field):
    token: Annotated[str, Field(strict=True, min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.:-]+$")]


class PanTiltPosition(_Field):
    x: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-1.05, le=1.05)]  # generic pan space


def checked(schema: type[_Field], what: str, **values) -> _Field:
    try:
        return validate(schema, values, prefix=f"{what} reply")
    except SchemaError as exc:
        raise CameraError(str(exc)) from None


def parse_envelope(what: str, status: int, content: bytes) -> ET.Element:
    """The SOAP reply's root, or the error it is: AuthError for NotAuthorized, CameraError otherwise."""
    try:
        root = SafeET.fromstring(content)
    except (ET.ParseError, DefusedXmlException, ValueError):
        raise CameraError(f"{what}: HTTP {status}, not SOAP (or XML with entities/DTDs, refused)") from None
    fault = root.find(".//s:Fault", NS)
    if fault is not None:
        sub = fault.findtext(".//s:Subcode/s:Value", default="", namespaces=NS)
        if "NotAuthorized" in sub:
            raise AuthError(f"{what}: the camera rejected the user name or password (ONVIF NotAuthorized)")
        raise CameraError(f"{what}: SOAP fault {sub[:80] or 'unknown'}")
    if status != 200:
        raise CameraError(f"{what}: HTTP {status}")
    return root


def pan_position(root: ET.Element) -> float:
    """GetStatus reply -> generic-space pan x in [-1, 1]."""
    pt = root.find(".//tt:Position/tt:PanTilt", NS)
    if pt is None:
        raise CameraError("GetStatus: no pan position in the reply")
    try:
        x = float(pt.get("x", ""))
    except ValueError:
        raise CameraError(f"GetStatus reply.x: must be a number, got {pt.get('x', '')[:40]!r}") from None
    return checked(PanTiltPosition, "GetStatus", x=x).x


class OnvifClient:
    levels = (1,)

    def __init__(self, base_url: str, username: str, password: str, timeout: float = 1.0,
                 tls_fingerprint: str | None = None, insecure_tls: bool = False,
                 ptz_path: str = "/onvif/ptz_service", media_path: str = "/onvif/media_service") -> None:
        self._http = http_client(base_url, timeout / 2.0, tls_fingerprint, insecure_tls)
        self._deadline = timeout  # [s] total, per exchange
        self._user, self._password = username, password
        self._ptz, self._media = ptz_path, media_path
        self._profile: str | None = None

    def __repr__(self) -> str:
        return f"OnvifClient({self._http.base_url!s}, user={self._user!r})"

    def _call(self, path: str, body: str, what: str) -> ET.Element:
        envelope = (f'<?xml version="1.0" encoding="UTF-8"?><s:Envelope xmlns:s="{NS["s"]}" '
                    f'xmlns:tptz="{NS["tptz"]}" xmlns:trt="{NS["trt"]}" xmlns:tt="{NS["tt"]}">'
                    f"<s:Header>{security_header(self._user, self._password)}</s:Header>"
                    f"<s:Body>{body}</s:Body></s:Envelope>")
        status, content = exchange(self._http, path, what, self._deadline, content=envelope.encode(),
                                   headers={"Content-Type": "application/soap+xml; charset=utf-8"})
        return parse_envelope(what, status, content)

    def connect(self) -> None:
        root = self._call(self._media, "<trt:GetProfiles/>", "GetProfiles")
        profile = root.find(".//trt:Profiles", NS)
        if profile is None:
            raise CameraError("GetProfiles: the camera reports no media profile")
        self._profile = checked(ProfileToken, "GetProfiles", token=profile.get("token")).token

    def close(self) -> None:
        self._http.close()

    def _profile_token(self) -> str:
        if self._profile is None:
            self.connect()
        return str(self._profile)

    def move(self, direction: int, level: int) -> None:
        x = 1.0 if direction > 0 else -1.0
        self._call(self._ptz, f"<tptz:ContinuousMove><tptz:ProfileToken>{self._profile_token()}</tptz:ProfileToken>"
                   f'<tptz:Velocity><tt:PanTilt x="{x}" y="0"/></tptz:Velocity></tptz:ContinuousMove>',
                   "ContinuousMove")

    def halt(self) -> None:
        """Stop before the link is given up (ONVIF has no session to lose: the same as stop)."""
        if self._profile is not None:
            self.stop()

    def stop(self) -> None:
        self._call(self._ptz, f"<tptz:Stop><tptz:ProfileToken>{self._profile_token()}</tptz:ProfileToken>"
                   "<tptz:PanTilt>true</tptz:PanTilt><tptz:Zoom>false</tptz:Zoom></tptz:Stop>", "Stop")

    def position(self) -> float:
        root = self._call(self._ptz, f"<tptz:GetStatus><tptz:ProfileToken>{self._profile_token()}"
                          "</tptz:ProfileToken></tptz:GetStatus>", "GetStatus")
        return pan_position(root)
