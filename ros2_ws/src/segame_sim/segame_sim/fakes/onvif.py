"""`fake_onvif`: an ONVIF PTZ service (SOAP 1.2 over HTTP) on 127.0.0.1, as a Reolink camera answers it.

Operations: GetProfiles (media), ContinuousMove, Stop, AbsoluteMove, GetStatus (PTZ). Every request
must carry a WS-Security UsernameToken with a password digest
(Base64(SHA-1(nonce + created + password)), created within 5 minutes); otherwise a
ter:NotAuthorized fault. Reolink quirks: the velocity magnitude of ContinuousMove is ignored
(the camera pans at one fixed speed tier), AbsoluteMove is accepted and does nothing.
GetStatus reports the pan in the generic position space: x = 2 pan / 355 - 1.
Faults and counters: faults.py hooks (/__fault, /__stats), as fake_reolink.
"""

from __future__ import annotations

import base64
import hashlib
import json
import secrets
import sys
import threading
import time
import xml.etree.ElementTree as ET
from datetime import datetime, timezone
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import urlparse

from .common import build_parser, load_credentials, pan_model, serve
from .faults import Faults, send_dribbled, send_huge
from .pan_model import PanModel

NS = {
    "s": "http://www.w3.org/2003/05/soap-envelope",
    "wsse": "http://docs.oasis-open.org/wss/2004/01/oasis-200401-wss-wssecurity-secext-1.0.xsd",
    "wsu": "http://docs.oasis-open.org/wss/2004/01/oasis-200401-wss-wssecurity-utility-1.0.xsd",
    "tptz": "http://www.onvif.org/ver20/ptz/wsdl",
    "trt": "http://www.onvif.org/ver10/media/wsdl",
    "tt": "http://www.onvif.org/ver10/schema",
}
PAN_RANGE_DEG = 355.0


def envelope(body: str) -> bytes:
    return (f'<?xml version="1.0" encoding="UTF-8"?><s:Envelope xmlns:s="{NS["s"]}" xmlns:tptz="{NS["tptz"]}" '
            f'xmlns:trt="{NS["trt"]}" xmlns:tt="{NS["tt"]}"><s:Body>{body}</s:Body></s:Envelope>').encode()


def fault(code: str, reason: str) -> bytes:
    return envelope(f'<s:Fault><s:Code><s:Value>s:Sender</s:Value><s:Subcode><s:Value>{code}</s:Value>'
                    f'</s:Subcode></s:Code><s:Reason><s:Text xml:lang="en">{reason}</s:Text></s:Reason></s:Fault>')


def digest_ok(header: ET.Element | None, username: str, password: str) -> bool:
    if header is None:
        return False
    token = header.find(".//wsse:UsernameToken", NS)
    if token is None:
        return False
    user = token.findtext("wsse:Username", default="", namespaces=NS)
    pwd = token.findtext("wsse:Password", default="", namespaces=NS)
    nonce = token.findtext("wsse:Nonce", default="", namespaces=NS)
    created = token.findtext("wsu:Created", default="", namespaces=NS)
    try:
        expected = base64.b64encode(hashlib.sha1(base64.b64decode(nonce) + created.encode() + password.encode())
                                    .digest()).decode()
        when = datetime.fromisoformat(created.replace("Z", "+00:00"))
    except ValueError:
        return False
    fresh = abs((datetime.now(timezone.utc) - when).total_seconds()) < 300
    return user == username and fresh and secrets.compare_digest(pwd, expected)


class OnvifCamera:
    def __init__(self, username: str, password: str, model: PanModel, level: int = 4) -> None:
        self.username, self.password, self.model = username, password, model
        self.level = level  # the HTTP API speed level a ContinuousMove pans at, whatever its velocity
        self.faults = Faults(on_reboot_start=model.reset, on_reboot_end=lambda: model.reset(model.config.start_pan))
        self.lock = threading.Lock()
        self.stats = {"requests": 0, "auth_failures": 0, "commands": 0, "absolute_moves_ignored": 0}

    def handle(self, raw: bytes) -> tuple[int, bytes]:
        try:
            root = ET.fromstring(raw)
        except ET.ParseError:
            return 400, fault("ter:InvalidArgVal", "malformed XML")
        body = root.find("s:Body", NS)
        if body is None or len(body) == 0:
            return 400, fault("ter:InvalidArgVal", "no SOAP body")
        if not digest_ok(root.find("s:Header", NS), self.username, self.password):
            with self.lock:
                self.stats["auth_failures"] += 1
            return 400, fault("ter:NotAuthorized", "Sender not Authorized")
        op = body[0]
        name = op.tag.split("}")[-1]
        with self.lock:
            self.stats["commands"] += name in ("ContinuousMove", "Stop", "AbsoluteMove")
        if name == "GetProfiles":
            return 200, envelope('<trt:GetProfilesResponse><trt:Profiles token="profile_000" fixed="true">'
                                 '<tt:Name>mainStream</tt:Name></trt:Profiles></trt:GetProfilesResponse>')
        if name == "ContinuousMove":
            pt = op.find(".//tt:PanTilt", NS)
            x = float(pt.get("x", "0")) if pt is not None else 0.0
            # magnitude ignored, like Reolink firmware: only the sign counts (camera Right = +x)
            self.model.command(0 if x == 0 else (1 if x > 0 else -1), self.level)
            return 200, envelope("<tptz:ContinuousMoveResponse/>")
        if name == "Stop":
            self.model.command(0, 1)
            return 200, envelope("<tptz:StopResponse/>")
        if name == "AbsoluteMove":
            with self.lock:
                self.stats["absolute_moves_ignored"] += 1
            return 200, envelope("<tptz:AbsoluteMoveResponse/>")
        if name == "GetStatus":
            x = 2.0 * self.model.pan_degrees() / PAN_RANGE_DEG - 1.0
            moving = "MOVING" if self.model.moving() else "IDLE"
            now = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
            return 200, envelope(
                f'<tptz:GetStatusResponse><tptz:PTZStatus><tt:Position><tt:PanTilt x="{x:.6f}" y="0" '
                'space="http://www.onvif.org/ver10/tptz/PanTiltSpaces/PositionGenericSpace"/></tt:Position>'
                f'<tt:MoveStatus><tt:PanTilt>{moving}</tt:PanTilt></tt:MoveStatus><tt:UtcTime>{now}</tt:UtcTime>'
                '</tptz:PTZStatus></tptz:GetStatusResponse>')
        return 400, fault("ter:ActionNotSupported", f"{name} not supported")


def make_handler(cam: OnvifCamera):
    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"
        # headers and body go out in two writes: with Nagle's algorithm the body waits for the client's delayed ACK
        # of the headers on a kept-alive connection, 40 ms an exchange (a driver's tick is two exchanges)
        disable_nagle_algorithm = True

        def log_message(self, fmt: str, *args) -> None:
            pass

        def _send(self, status: int, data: bytes, ctype: str = "application/soap+xml; charset=utf-8") -> None:
            self.send_response(status)
            self.send_header("Content-Type", ctype)
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def do_GET(self) -> None:  # noqa: N802
            if urlparse(self.path).path == "/__stats":
                with cam.lock:
                    stats = dict(cam.stats, reboots=cam.faults.reboots)
                stats["pan_deg"] = cam.model.pan_degrees()
                stats["pan_time"] = time.time()  # [s, UTC] of that reading (a test times truth by it)
                self._send(200, json.dumps(stats).encode(), "application/json")
            else:
                self._send(404, b"not found", "text/plain")

        def do_POST(self) -> None:  # noqa: N802
            length = int(self.headers.get("Content-Length", "0") or 0)
            raw = self.rfile.read(length) if length else b""
            if urlparse(self.path).path == "/__fault":
                req = json.loads(raw or b"{}")
                cam.faults.set(req.get("mode", "none"), float(req.get("seconds", 0.0)), float(req.get("delay", 2.0)))
                self._send(200, b'{"ok": true}', "application/json")
                return
            mode = cam.faults.active()
            with cam.lock:
                cam.stats["requests"] += 1
            if mode in ("drop", "reboot"):
                self.close_connection = True
                try:
                    self.connection.shutdown(2)
                except OSError:
                    pass
                return
            if mode == "http500":
                self._send(500, fault("ter:Action", "internal error"))
                return
            if mode == "slow":
                time.sleep(cam.faults.delay)
            status, data = cam.handle(raw)
            if mode == "bad_shape":
                self._send(200, cam.faults.next_bad(BAD_REPLIES))
            elif mode == "dribble":
                self.close_connection = True
                send_dribbled(self.wfile, status, data, "application/soap+xml; charset=utf-8", cam.faults.delay)
            elif mode == "huge":
                self.close_connection = True
                send_huge(self.wfile, "application/soap+xml; charset=utf-8", cam.faults.until - time.monotonic())
            else:
                self._send(status, data)

    return Handler


_ENV = '<s:Envelope xmlns:s="http://www.w3.org/2003/05/soap-envelope" xmlns:tt="http://www.onvif.org/ver10/schema">'
# Malformed replies a client must survive: entity expansion, external entities, junk, missing or absurd values.
BAD_REPLIES = (
    b'<?xml version="1.0"?><!DOCTYPE l [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
    b'<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">]>' + _ENV.encode() + b"<s:Body>&c;</s:Body></s:Envelope>",
    b'<?xml version="1.0"?><!DOCTYPE x [<!ENTITY e SYSTEM "file:///etc/passwd">]>' + _ENV.encode()
    + b"<s:Body>&e;</s:Body></s:Envelope>",
    (_ENV + '<s:Body><tt:Position><tt:PanTilt x="abc" y="0"/></tt:Position></s:Body></s:Envelope>').encode(),
    (_ENV + '<s:Body><tt:Position><tt:PanTilt x="1e400" y="0"/></tt:Position></s:Body></s:Envelope>').encode(),
    (_ENV + '<s:Body><tt:Position><tt:PanTilt x="17" y="0"/></tt:Position></s:Body></s:Envelope>').encode(),
    (_ENV + '<s:Body><Profiles token="a b\'&lt;"/></s:Body></s:Envelope>').encode(),
    b"<not-closed",
    b"\xff\xfe",
)


def main(argv: list[str] | None = None) -> None:
    ap = build_parser("fake_onvif")
    ap.add_argument("--fixed-level", type=int, default=4, help="speed tier ContinuousMove always uses")
    args = ap.parse_args(argv if argv is not None else sys.argv[1:])
    user, password = load_credentials(args.credentials_file)
    model = pan_model(args)
    server = ThreadingHTTPServer(("127.0.0.1", args.port),
                                 make_handler(OnvifCamera(user, password, model, args.fixed_level)))
    server.daemon_threads = True
    serve(server, "fake_onvif", args.tls_cert, args.tls_key)


if __name__ == "__main__":
    main()
