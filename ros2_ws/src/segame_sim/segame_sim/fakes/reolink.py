"""`fake_reolink`: a Reolink camera's HTTP API on 127.0.0.1, with its pan axis and its quirks.

POST /cgi-bin/api.cgi?cmd=X[&token=T] with a JSON array body, as the real firmware:
Login (token with leaseTime), Logout, PtzCtrl (Left / Right / Stop / ToPos, speed 1-64),
GetPtzCurPos (raw Ppos / Tpos counts). Errors are code 1 with error.rspCode: -6 please login
first (unknown or expired token), -7 login failed, -4 param error, -9 not supported (ToPos to an
unknown preset: there is no absolute pan), -5 max session, -105 frequent logins.

Test hooks (not on a real camera): POST /__fault (faults.py) and GET /__stats (counters). Credentials come from a
YAML file ({username, password}), never from argv.
"""

from __future__ import annotations

import json
import secrets
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlparse

from .common import RequestLog, build_parser, load_credentials, pan_model, serve
from .faults import Faults, send_dribbled, send_huge
from .pan_model import PanModel


class CameraState:
    """Sessions, login throttling, faults and the pan axis of one fake camera."""

    def __init__(self, username: str, password: str, model: PanModel, lease: float, max_sessions: int,
                 login_burst: int, login_window: float, login_cooldown: float) -> None:
        self.username, self.password = username, password
        self.model = model
        self.lease, self.max_sessions = lease, max_sessions
        self.login_burst, self.login_window, self.login_cooldown = login_burst, login_window, login_cooldown
        self.lock = threading.Lock()
        self.sessions: dict[str, float] = {}  # token -> expiry (monotonic)
        self.login_times: list[float] = []
        self.locked_until = 0.0
        self.faults = Faults(on_reboot_start=self.model.reset, on_reboot_end=self._rebooted,
                             on_expire=self._expire_all)
        self.stats = {"logins": 0, "failed_logins": 0, "throttled_logins": 0, "logouts": 0, "commands": 0,
                      "requests": 0}
        self.video = None  # video.CameraVideo when the camera renders video
        self.stopping = threading.Event()  # set at shutdown: video streams end
        self.request_log: RequestLog | None = None  # --request-log

    def _rebooted(self) -> None:
        with self.lock:
            self.sessions.clear()
        self.model.reset(self.model.config.start_pan)

    def _expire_all(self) -> None:
        with self.lock:
            self.sessions.clear()

    def login(self, user: str, password: str) -> tuple[int, dict]:
        now = time.monotonic()
        with self.lock:
            self.login_times = [t for t in self.login_times if now - t < self.login_window]
            if now < self.locked_until:
                self.stats["throttled_logins"] += 1
                return -105, {}
            self.login_times.append(now)
            if len(self.login_times) > self.login_burst:
                self.locked_until = now + self.login_cooldown
                self.stats["throttled_logins"] += 1
                return -105, {}
            if user != self.username or not secrets.compare_digest(password, self.password):
                self.stats["failed_logins"] += 1
                return -7, {}
            self.sessions = {t: e for t, e in self.sessions.items() if e > now}
            if len(self.sessions) >= self.max_sessions:
                return -5, {}
            token = secrets.token_hex(8)
            self.sessions[token] = now + self.lease
            self.stats["logins"] += 1
            return 0, {"Token": {"leaseTime": int(self.lease), "name": token}}

    def valid(self, token: str | None) -> bool:
        with self.lock:
            exp = self.sessions.get(token or "")
            return exp is not None and exp > time.monotonic()

    def logout(self, token: str | None) -> None:
        with self.lock:
            if self.sessions.pop(token or "", None) is not None:
                self.stats["logouts"] += 1


def _error(cmd: str, code: int, detail: str) -> dict:
    return {"cmd": cmd, "code": 1, "error": {"detail": detail, "rspCode": code}}


def make_handler(state: CameraState):
    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"
        # headers and body go out in two writes: with Nagle's algorithm the body waits for the client's delayed ACK
        # of the headers on a kept-alive connection, 40 ms an exchange (a driver's tick is two exchanges)
        disable_nagle_algorithm = True

        def log_message(self, fmt: str, *args) -> None:  # quiet: no request lines (they carry tokens)
            pass

        def _send(self, status: int, body: object) -> None:
            data = json.dumps(body).encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def _drop(self) -> None:
            self.close_connection = True
            try:
                self.connection.shutdown(2)
            except OSError:
                pass

        def do_GET(self) -> None:  # noqa: N802
            url = urlparse(self.path)
            if url.path in ("/flv", "/cgi-bin/api.cgi") and state.video is not None:
                self._video(url)
                return
            if url.path == "/__stats":
                with state.lock:
                    stats = dict(state.stats, sessions=len(state.sessions), reboots=state.faults.reboots)
                stats["pan_deg"] = state.model.pan_degrees()
                stats["pan_time"] = time.time()  # [s, UTC] of that reading (a test times truth by it)
                self._send(200, stats)
            else:
                self._send(404, {"error": "not found"})

        def do_POST(self) -> None:  # noqa: N802
            url = urlparse(self.path)
            length = int(self.headers.get("Content-Length", "0") or 0)
            raw = self.rfile.read(length) if length else b""
            if url.path == "/__fault":
                req = json.loads(raw or b"{}")
                state.faults.set(req.get("mode", "none"), float(req.get("seconds", 0.0)), float(req.get("delay", 2.0)))
                self._send(200, {"ok": True})
                return
            if url.path == "/__password":  # the admin changes the password: sessions already open stay valid
                with state.lock:
                    state.password = str(json.loads(raw or b"{}").get("password", state.password))
                self._send(200, {"ok": True})
                return
            fault = state.faults.active()
            with state.lock:
                state.stats["requests"] += 1
            if fault in ("drop", "reboot"):
                self._drop()
                return
            if fault == "http500":
                self._send(500, {"error": "internal"})
                return
            if fault == "slow":
                time.sleep(state.faults.delay)
            if fault in ("bad_shape", "dribble", "huge"):
                self._hostile(fault)
                return
            if url.path != "/cgi-bin/api.cgi":
                self._send(404, {"error": "not found"})
                return
            query = parse_qs(url.query)
            token = query.get("token", [None])[0]
            try:
                body = json.loads(raw)
                assert isinstance(body, list)
            except (ValueError, AssertionError):
                self._send(200, [_error(query.get("cmd", ["?"])[0], -4, "param error")])
                return
            self._send(200, [self._one(item, token) for item in body])

        def _video(self, url) -> None:
            """HTTP-FLV and Snap, authenticated by user and password in the query as on the camera."""
            query = parse_qs(url.query)
            user, password = query.get("user", [""])[0], query.get("password", [""])[0]
            if state.faults.active() in ("drop", "reboot"):
                self._drop()
                return
            if (user, password) != (state.username, state.password):
                self._send(401, {"error": "unauthorized"})
                return
            if url.path == "/cgi-bin/api.cgi":
                if query.get("cmd", [""])[0] != "Snap":
                    self._send(400, [_error(query.get("cmd", ["?"])[0], -4, "param error")])
                    return
                data = state.video.snapshot_jpeg()
                self.send_response(200)
                self.send_header("Content-Type", "image/jpeg")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)
                return
            self.close_connection = True
            self.send_response(200)
            self.send_header("Content-Type", "video/x-flv")
            self.send_header("Connection", "close")
            self.end_headers()
            state.video.stream_flv(self.wfile, state.stopping)

        def _hostile(self, fault: str) -> None:
            self.close_connection = True
            if fault == "bad_shape":
                body = state.faults.next_bad(BAD_REPLIES)
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)
            elif fault == "dribble":
                body = json.dumps([{"cmd": "GetPtzCurPos", "code": 0, "value": {"PtzCurPos": {
                    "channel": 0, "Ppos": state.model.counts(), "Tpos": 0}}}]).encode()
                send_dribbled(self.wfile, 200, body, "application/json", state.faults.delay)
            else:
                sent = send_huge(self.wfile, "application/json", state.faults.until - time.monotonic())
                with state.lock:
                    state.stats["huge_bytes_sent"] = state.stats.get("huge_bytes_sent", 0) + sent

        def _one(self, item: dict, token: str | None) -> dict:
            cmd = item.get("cmd", "")
            if state.request_log is not None and isinstance(cmd, str) and cmd.isalnum():
                state.request_log(cmd)
            param = item.get("param", {}) or {}
            if cmd == "Login":
                user = param.get("User", {})
                code, value = state.login(str(user.get("userName", "")), str(user.get("password", "")))
                if code:
                    detail = {-7: "login failed", -5: "max session", -105: "login frequently"}[code]
                    return _error(cmd, code, detail)
                return {"cmd": cmd, "code": 0, "value": value}
            if not state.valid(token):
                return _error(cmd, -6, "please login first")
            if cmd == "Logout":
                state.logout(token)
                return {"cmd": cmd, "code": 0, "value": {"rspCode": 200}}
            if cmd == "GetPtzCurPos":
                return {"cmd": cmd, "code": 0,
                        "value": {"PtzCurPos": {"channel": 0, "Ppos": state.model.counts(), "Tpos": 0}}}
            if cmd == "PtzCtrl":
                op = param.get("op")
                speed = param.get("speed", 32)
                if not isinstance(speed, int) or not 1 <= speed <= 64:
                    return _error(cmd, -4, "param error")
                with state.lock:
                    state.stats["commands"] += 1
                if op in ("Left", "Right", "Stop"):
                    state.model.command({"Left": -1, "Right": 1, "Stop": 0}[op], speed)
                    return {"cmd": cmd, "code": 0, "value": {"rspCode": 200}}
                if op == "ToPos":
                    return _error(cmd, -9, "not support")  # presets only; none are set on this camera
                return _error(cmd, -4, "param error")
            return _error(cmd, -9, "not support")

    return Handler


# What broken firmware has been seen to answer, and what a fuzzer would try: every one must cost the
# client a CameraError and nothing more.
BAD_REPLIES = (
    b"[5]",
    b'[{"code": 0}]',
    b'[{"cmd": "Login", "code": 1, "error": {"rspCode": "abc"}}]',
    b'{"cmd": "Login", "code": 0}',
    b"[]",
    b'[{"cmd": "GetPtzCurPos", "code": 0, "value": {"PtzCurPos": {"Ppos": "12"}}}]',
    b'[{"cmd": "Login", "code": 0, "value": {"Token": {"name": ["x"], "leaseTime": 3600}}}]',
    b'[{"cmd": "Login", "code": 0, "value": {"Token": {"name": "t", "leaseTime": 1e400}}}]',
    b"\xff\xfe\x00",
    b"[" * 5000 + b"]" * 5000,
    b'[{"code": 0, "code": 1}]',
    b"not json at all",
)


def add_video_arguments(ap) -> None:
    v = ap.add_argument_group("video (rendered at this camera's pan; HTTP-FLV, Snap and RTSP)")
    v.add_argument("--video-site", help="site YAML of the world to render; omit for a camera without video")
    v.add_argument("--video-mount", default="0,0,4", help="camera centre x,y,z in the map frame [m]")
    v.add_argument("--video-home-heading", type=float, default=0.0, help="map heading of pan 0 [rad]")
    v.add_argument("--video-size", default="640x360", help="WIDTHxHEIGHT [px]")
    v.add_argument("--video-fps", type=float, default=15.0)
    v.add_argument("--video-hfov-deg", type=float, default=87.0)
    v.add_argument("--video-seed", type=int, default=0, help="clutter and noise seed")
    v.add_argument("--video-drone", help="a hovering drone at x,y,z [m] (the sim node flies one instead)")
    v.add_argument("--video-truth-log", help="CSV of every frame's truth (video.TRUTH_COLUMNS)")
    v.add_argument("--rtsp-port", type=int, default=None,
                   help="also serve RTSP (rtsp://127.0.0.1:PORT/h264Preview_01_main, _sub) here; 0 = any free port")


def camera_video(args, model: PanModel):
    import math
    from pathlib import Path

    import numpy as np

    from ..world.objects import Drone
    from ..world.site import load_world
    from .video import CameraVideo, VideoConfig

    width, height = (int(x) for x in args.video_size.lower().split("x"))
    mount = tuple(float(x) for x in args.video_mount.split(","))
    config = VideoConfig(mount=mount, home_heading=args.video_home_heading, width=width, height=height,
                         fps=args.video_fps, hfov=math.radians(args.video_hfov_deg), seed=args.video_seed)
    hover = None if not args.video_drone else Drone(np.array([float(x) for x in args.video_drone.split(",")]))
    log = Path(args.video_truth_log) if args.video_truth_log else None
    return CameraVideo(config, load_world(args.video_site), model, lambda t: hover, log)


def main(argv: list[str] | None = None) -> None:
    ap = build_parser("fake_reolink")
    ap.add_argument("--lease", type=float, default=3600.0, help="token lease [s]")
    ap.add_argument("--max-sessions", type=int, default=5)
    ap.add_argument("--login-burst", type=int, default=5, help="logins allowed per window before -105")
    ap.add_argument("--login-window", type=float, default=60.0)
    ap.add_argument("--login-cooldown", type=float, default=30.0)
    ap.add_argument("--request-log", help="append every API command answered to this file (time, command)")
    add_video_arguments(ap)
    args = ap.parse_args(argv if argv is not None else sys.argv[1:])
    user, password = load_credentials(args.credentials_file)
    model = pan_model(args)
    state = CameraState(user, password, model, args.lease, args.max_sessions, args.login_burst, args.login_window,
                        args.login_cooldown)
    if args.request_log:
        state.request_log = RequestLog(args.request_log)
    if args.video_site:
        state.video = camera_video(args, model)
        if args.rtsp_port is not None:
            from .rtsp import RtspServer

            rtsp = RtspServer(state.video, (user, password), args.rtsp_port)
            print(f"fake_reolink rtsp on rtsp://127.0.0.1:{rtsp.port}", flush=True)
    server = ThreadingHTTPServer(("127.0.0.1", args.port), make_handler(state))
    server.daemon_threads = True
    serve(server, "fake_reolink", args.tls_cert, args.tls_key)


if __name__ == "__main__":
    main()
