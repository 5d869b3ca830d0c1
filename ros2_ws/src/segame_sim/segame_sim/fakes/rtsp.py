"""RTSP video of a fake camera where an RLC-823A serves it: `rtsp://HOST:PORT/h264Preview_01_main` and `_sub`.

RTSP 1.0 (RFC 2326): OPTIONS, DESCRIBE (SDP), SETUP, PLAY, GET_PARAMETER (keep-alive), TEARDOWN, with
Digest authentication (RFC 2617, MD5, as the camera asks for it). H.264 goes in RTP (RFC 6184: single
NAL unit packets, FU-A fragments above MAX_PAYLOAD bytes, the marker bit on each frame's last packet,
a 90 kHz clock) interleaved on the RTSP connection (RTP/AVP/TCP); a SETUP asking for UDP gets 461 and
the client falls back to TCP, as FFmpeg does. The sub stream is the main one at half size. Every request
head is capped (MAX_HEAD_BYTES) and every connection has an idle deadline, so a stalled client costs
one thread for at most IDLE_TIMEOUT.
"""

from __future__ import annotations

import hashlib
import math
import re
import secrets
import socketserver
import struct
import threading
from dataclasses import dataclass
from fractions import Fraction

import cv2
import numpy as np

from .video import CameraVideo, h264_options

PATHS = {"/h264Preview_01_main": 1, "/h264Preview_01_sub": 2}  # path -> size divisor
REALM = "segame fake RLC-823A"
MAX_HEAD_BYTES = 8192
MAX_PAYLOAD = 1400  # [bytes] RTP payload, under a 1500-byte MTU
IDLE_TIMEOUT = 60.0  # [s] without a request from the client (RTCP counts)
PAYLOAD_TYPE = 96
CLOCK_RATE = 90_000  # [Hz] RTP clock of video
NTP_UNIX_OFFSET = 2_208_988_800  # [s] from the NTP era (1900) to the Unix epoch
SENDER_REPORT_PERIOD = 1.0  # [s] between RTCP sender reports


@dataclass
class Request:
    method: str
    uri: str
    headers: dict[str, str]  # lower-case names


def read_request(rfile) -> Request | None:
    """The next RTSP request on the connection (interleaved RTCP from the client is skipped); None at EOF."""
    while True:
        first = rfile.read(1)
        if not first:
            return None
        if first == b"$":  # interleaved binary data (the client's RTCP reports)
            head = rfile.read(3)
            if len(head) < 3:
                return None
            rfile.read(struct.unpack("!H", head[1:])[0])
            continue
        line = first + rfile.readline(MAX_HEAD_BYTES)
        if line.strip():
            break
    parts = line.decode("latin-1").split()
    if len(parts) != 3 or not parts[2].startswith("RTSP/"):
        raise ValueError("not an RTSP request line")
    headers: dict[str, str] = {}
    size = len(line)
    while True:
        raw = rfile.readline(MAX_HEAD_BYTES)
        size += len(raw)
        if size > MAX_HEAD_BYTES:
            raise ValueError("request head too large")
        if not raw or not raw.strip():
            break
        name, _, value = raw.decode("latin-1").partition(":")
        headers[name.strip().lower()] = value.strip()
    length = int(headers.get("content-length", "0") or 0)
    if length > MAX_HEAD_BYTES:
        raise ValueError("request body too large")
    rfile.read(length)
    return Request(parts[0], parts[1], headers)


def digest_ok(header: str, method: str, user: str, password: str, nonce: str) -> bool:
    """Whether an Authorization: Digest header answers our challenge (RFC 2617 without qop)."""
    if not header.lower().startswith("digest "):
        return False
    fields = dict(re.findall(r'(\w+)="?([^",]*)"?', header[7:]))
    if fields.get("username") != user or fields.get("nonce") != nonce or fields.get("realm") != REALM:
        return False

    def md5(text: str) -> str:
        return hashlib.md5(text.encode()).hexdigest()  # noqa: S324 - RFC 2617 digest, as the camera does

    ha1, ha2 = md5(f"{user}:{REALM}:{password}"), md5(f"{method}:{fields.get('uri', '')}")
    expected = md5(f"{ha1}:{nonce}:{ha2}")
    return secrets.compare_digest(expected, fields.get("response", ""))


def nal_units(annexb: bytes) -> list[bytes]:
    """The NAL units of an H.264 Annex B byte stream (start codes removed)."""
    units = re.split(b"\x00\x00\x01", annexb)
    return [u.rstrip(b"\x00") if i < len(units) - 1 else u for i, u in enumerate(units) if u.strip(b"\x00")]


def rtp_payloads(nal: bytes) -> list[bytes]:
    """RFC 6184 payloads of one NAL unit: itself, or FU-A fragments when it is too long."""
    if len(nal) <= MAX_PAYLOAD:
        return [nal]
    indicator = (nal[0] & 0xE0) | 28
    body = nal[1:]
    chunks = [body[i:i + MAX_PAYLOAD - 2] for i in range(0, len(body), MAX_PAYLOAD - 2)]
    out = []
    for k, chunk in enumerate(chunks):
        header = (0x80 if k == 0 else 0) | (0x40 if k == len(chunks) - 1 else 0) | (nal[0] & 0x1F)
        out.append(bytes((indicator, header)) + chunk)
    return out


class RtpStream:
    """Sequence numbers, timestamps and the SSRC of one client's RTP stream, and its RTCP sender reports.

    A frame's RTP timestamp is its render instant on the 90 kHz clock (a random origin at `start`, as
    RFC 3550 asks); each sender report pairs one instant's RTP timestamp with its NTP wall time, which is
    how a receiver maps every frame to the wall clock, as it does with a camera's capture instants."""

    def __init__(self, start: float) -> None:
        self.seq = secrets.randbelow(1 << 16)
        self.ts0 = secrets.randbelow(1 << 32)
        self.ssrc = secrets.randbelow(1 << 32)
        self.start = start  # [s] wall clock of RTP timestamp ts0
        self.packets_sent = self.octets_sent = 0

    def timestamp(self, t: float) -> int:
        return (self.ts0 + round((t - self.start) * CLOCK_RATE)) & 0xFFFFFFFF

    def packets(self, annexb: bytes, t: float) -> list[bytes]:
        """Interleaved ($, channel 0) RTP packets of the frame drawn at wall time t [s]."""
        ts = self.timestamp(t)
        payloads = [p for nal in nal_units(annexb) for p in rtp_payloads(nal)]
        out = []
        for k, payload in enumerate(payloads):
            marker = 0x80 if k == len(payloads) - 1 else 0
            header = struct.pack("!BBHII", 0x80, marker | PAYLOAD_TYPE, self.seq, ts, self.ssrc)
            self.seq = (self.seq + 1) & 0xFFFF
            packet = header + payload
            self.packets_sent += 1
            self.octets_sent += len(payload)
            out.append(b"$\x00" + struct.pack("!H", len(packet)) + packet)
        return out

    def sender_report(self, t: float) -> bytes:
        """Interleaved ($, channel 1) RTCP sender report (RFC 3550 6.4.1) for wall time t [s]."""
        ntp = round((t + NTP_UNIX_OFFSET) * (1 << 32))
        body = struct.pack("!IIIIII", self.ssrc, ntp >> 32, ntp & 0xFFFFFFFF, self.timestamp(t),
                           self.packets_sent & 0xFFFFFFFF, self.octets_sent & 0xFFFFFFFF)
        packet = struct.pack("!BBH", 0x80, 200, len(body) // 4) + body
        return b"$\x01" + struct.pack("!H", len(packet)) + packet


class RtspServer:
    """One camera's RTSP endpoint on 127.0.0.1, on its own threads."""

    def __init__(self, video: CameraVideo, credentials: tuple[str, str], port: int = 0) -> None:
        self.video, self.credentials = video, credentials
        self.stop_event = threading.Event()
        handler = type("Handler", (_Connection,), {"server_ref": self})
        self._server = socketserver.ThreadingTCPServer(("127.0.0.1", port), handler, bind_and_activate=False)
        self._server.daemon_threads = True
        self._server.allow_reuse_address = True
        try:
            self._server.server_bind()
            self._server.server_activate()
        except OSError:
            self._server.server_close()
            raise
        self._thread = threading.Thread(target=self._server.serve_forever, kwargs={"poll_interval": 0.1},
                                        name="rtsp", daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        return self._server.server_address[1]

    def url(self, path: str = "/h264Preview_01_main") -> str:
        return f"rtsp://127.0.0.1:{self.port}{path}"

    def stop(self) -> None:
        self.stop_event.set()
        self._server.shutdown()
        self._server.server_close()


class _Connection(socketserver.StreamRequestHandler):
    server_ref: RtspServer

    def setup(self) -> None:
        super().setup()
        self.request.settimeout(IDLE_TIMEOUT)
        self.nonce = secrets.token_hex(16)
        self.session = secrets.token_hex(8)
        self.write_lock = threading.Lock()
        self.divisor: int | None = None  # the stream DESCRIBEd / SET UP
        self.playing: threading.Thread | None = None
        self.ended = threading.Event()

    def reply(self, cseq: str, status: str, headers: dict[str, str] | None = None, body: bytes = b"") -> None:
        lines = [f"RTSP/1.0 {status}", f"CSeq: {cseq}", "Server: segame-fake-rlc823a"]
        lines += [f"{k}: {v}" for k, v in (headers or {}).items()]
        if body:
            lines.append(f"Content-Length: {len(body)}")
        with self.write_lock:
            self.wfile.write(("\r\n".join(lines) + "\r\n\r\n").encode() + body)

    def handle(self) -> None:
        try:
            while not self.server_ref.stop_event.is_set():
                request = read_request(self.rfile)
                if request is None:
                    break
                if not self.answer(request):
                    break
        except (OSError, ValueError):
            pass  # a client that stalls, hangs up or sends garbage loses its connection, nothing else
        finally:
            self.ended.set()
            if self.playing is not None:
                self.playing.join(timeout=5.0)

    def answer(self, req: Request) -> bool:
        """Reply to one request; False ends the connection."""
        cseq = req.headers.get("cseq", "0")
        if req.method == "OPTIONS":
            self.reply(cseq, "200 OK", {"Public": "OPTIONS, DESCRIBE, SETUP, PLAY, TEARDOWN, GET_PARAMETER"})
            return True
        user, password = self.server_ref.credentials
        if not digest_ok(req.headers.get("authorization", ""), req.method, user, password, self.nonce):
            self.reply(cseq, "401 Unauthorized", {"WWW-Authenticate": f'Digest realm="{REALM}", nonce="{self.nonce}"'})
            return True
        path = "/" + req.uri.split("://", 1)[-1].partition("/")[2].split("?")[0]
        stream_path = next((p for p in PATHS if path == p or path.startswith(p + "/")), None)
        if req.method in ("DESCRIBE", "SETUP") and stream_path is None:
            self.reply(cseq, "404 Not Found")
            return True
        if req.method == "DESCRIBE":
            self.divisor = PATHS[stream_path]
            base = req.uri.rstrip("/") + "/"
            self.reply(cseq, "200 OK", {"Content-Base": base, "Content-Type": "application/sdp"}, self.sdp())
        elif req.method == "SETUP":
            self.divisor = PATHS[stream_path]
            if "TCP" not in req.headers.get("transport", "").upper():
                self.reply(cseq, "461 Unsupported Transport")
                return True
            self.reply(cseq, "200 OK", {"Transport": "RTP/AVP/TCP;unicast;interleaved=0-1",
                                        "Session": f"{self.session};timeout={int(IDLE_TIMEOUT)}"})
        elif req.method == "PLAY" and self.divisor is not None:
            self.reply(cseq, "200 OK", {"Session": self.session, "Range": "npt=0.000-"})
            if self.playing is None:
                self.playing = threading.Thread(target=self.stream, name="rtsp_play", daemon=True)
                self.playing.start()
        elif req.method == "GET_PARAMETER":
            self.reply(cseq, "200 OK", {"Session": self.session})
        elif req.method == "TEARDOWN":
            self.reply(cseq, "200 OK", {"Session": self.session})
            return False
        else:
            self.reply(cseq, "455 Method Not Valid in This State")
        return True

    def sdp(self) -> bytes:
        lines = ["v=0", f"o=- {secrets.randbelow(1 << 31)} 1 IN IP4 127.0.0.1", f"s={REALM}", "c=IN IP4 0.0.0.0",
                 "t=0 0", "a=control:*", f"m=video 0 RTP/AVP {PAYLOAD_TYPE}",
                 f"a=rtpmap:{PAYLOAD_TYPE} H264/{CLOCK_RATE}", f"a=fmtp:{PAYLOAD_TYPE} packetization-mode=1",
                 f"a=framerate:{self.server_ref.video.config.fps:g}", "a=control:track1"]
        return ("\r\n".join(lines) + "\r\n").encode()

    def stream(self) -> None:
        """Encode and send frames until the connection ends."""
        import av

        video = self.server_ref.video
        c = video.config
        width, height = (c.width // self.divisor) & ~1, (c.height // self.divisor) & ~1
        encoder = av.CodecContext.create("libx264", "w")
        encoder.width, encoder.height, encoder.pix_fmt = width, height, "yuv420p"
        encoder.framerate = Fraction(round(c.fps))
        encoder.time_base = Fraction(1, round(c.fps))
        encoder.options = h264_options(c.fps)
        rtp = RtpStream(video.model.clock())
        reported = -math.inf
        try:
            for index, image, t in video.paced_frames(self.server_ref.stop_event, self.ended.is_set):
                if self.divisor != 1:
                    image = cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)
                frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="bgr24")
                frame.pts = index
                data = b""
                if t - reported >= SENDER_REPORT_PERIOD:  # before the frame: its receiver can map it at once
                    data, reported = rtp.sender_report(t), t
                for packet in encoder.encode(frame):  # zerolatency: the packet of the frame just given
                    data += b"".join(rtp.packets(bytes(packet), t))
                with self.write_lock:
                    self.wfile.write(data)
        except (OSError, av.error.FFmpegError):  # TimeoutError included
            self.ended.set()  # the client went away
