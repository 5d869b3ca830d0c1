"""Pieces both fake cameras share: credentials file, command line, HTTP(S) serving."""

from __future__ import annotations

import argparse
import ssl
import threading
import time
from http.server import ThreadingHTTPServer
from pathlib import Path

import yaml

from .pan_model import PanModel, PanModelConfig


def axis_config(args: argparse.Namespace, **extra: object) -> PanModelConfig:
    """The pan axis the command line describes."""
    return PanModelConfig(counts_per_degree=args.counts_per_degree, latency=args.latency,
                          overshoot=not args.no_overshoot, start_pan=args.start_pan, coast_time=args.coast_time,
                          speed_per_level=args.speed_per_level, coast_shape=args.coast_shape, **extra)


class CommandLog:
    """Every pan command the camera receives, one line each: wall time [s, UTC], op (Left | Right | Stop), level.
    What a test reads to tell which command came last (the axis' own trace cannot tell a Stop from silence)."""

    OPS = {-1: "Left", 0: "Stop", 1: "Right"}

    def __init__(self, path: str) -> None:
        self._file = open(path, "a", buffering=1)  # noqa: SIM115 - open for the life of the process
        self._lock = threading.Lock()

    def __call__(self, direction: int, level: int) -> None:
        with self._lock:
            self._file.write(f"{time.time():.6f} {self.OPS[direction]} {level}\n")


class RequestLog:
    """Every API command the camera answers, one line each: wall time [s, UTC] and the command's name. What a test
    reads to tell when a client was talking to the camera (its control loop live) in the camera's own time."""

    def __init__(self, path: str) -> None:
        self._file = open(path, "a", buffering=1)  # noqa: SIM115 - open for the life of the process
        self._lock = threading.Lock()

    def __call__(self, cmd: str) -> None:
        with self._lock:
            self._file.write(f"{time.time():.6f} {cmd}\n")


PAN_TRACE_RATE = 50.0  # [Hz] rows of --pan-trace


def trace_pan(model: PanModel, path: str, rate: float = PAN_TRACE_RATE) -> threading.Thread:
    """Write the axis' true pan, one row per 1/rate s from a thread of its own: wall time [s, UTC] of the reading,
    pan [deg]. A test's truth timed by the camera itself, at a rate that does not depend on the test's requests
    (a loaded host serves those late and few)."""
    out = open(path, "a", buffering=1)  # noqa: SIM115 - open for the life of the process

    def run() -> None:
        while True:
            out.write(f"{time.time():.6f} {model.pan_degrees():.5f}\n")
            time.sleep(1.0 / rate)

    thread = threading.Thread(target=run, name="pan-trace", daemon=True)
    thread.start()
    return thread


def pan_model(args: argparse.Namespace, **extra: object) -> PanModel:
    """The pan axis the command line describes, logging its commands and tracing its pan when asked to. Its clock
    is the wall clock, as a camera's is set by NTP: the instants its video states (RTCP sender reports, the FLV's
    stated start) are then on the clock of a detector's PtzState stamps."""
    log = CommandLog(args.command_log) if args.command_log else None
    model = PanModel(axis_config(args, **extra), clock=time.time, on_command=log)
    if getattr(args, "pan_trace", None):
        trace_pan(model, args.pan_trace)
    return model


def load_credentials(path: str) -> tuple[str, str]:
    data = yaml.safe_load(Path(path).read_text())
    return str(data["username"]), str(data["password"])


def build_parser(prog: str) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=prog, description=f"{prog}: a fake PTZ camera on 127.0.0.1")
    ap.add_argument("--port", type=int, default=0, help="0 = any free port (printed)")
    ap.add_argument("--credentials-file", required=True, help="YAML {username, password}")
    axis = PanModelConfig()
    ap.add_argument("--counts-per-degree", type=float, default=axis.counts_per_degree)
    ap.add_argument("--latency", type=float, default=axis.latency, help="command latency [s]")
    ap.add_argument("--no-overshoot", action="store_true")
    ap.add_argument("--coast-time", type=float, default=axis.coast_time,
                    help="[s] of travel at the current speed after a Stop or before a reversal")
    ap.add_argument("--coast-shape", choices=("hold", "linear", "fast"), default=axis.coast_shape,
                    help="how the coast slows: at the commanded speed then a halt, a linear decay, or a fast "
                         "(exponential) stop, all over --coast-time")
    ap.add_argument("--speed-per-level", type=float, default=None,
                    help="[deg/s per level] speeds linear in the level instead of the RLC-823A table")
    ap.add_argument("--start-pan", type=float, default=axis.start_pan, help="[deg]")
    ap.add_argument("--command-log", help="append every pan command received to this file (time, op, level)")
    ap.add_argument("--pan-trace", help="append the axis' true pan to this file at 50 Hz (wall time, deg)")
    ap.add_argument("--tls-cert", help="PEM certificate: serve HTTPS (the real default)")
    ap.add_argument("--tls-key")
    return ap


def serve(server: ThreadingHTTPServer, name: str, tls_cert: str | None, tls_key: str | None) -> None:
    scheme = "http"
    if tls_cert:
        ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
        ctx.load_cert_chain(tls_cert, tls_key)
        server.socket = ctx.wrap_socket(server.socket, server_side=True)
        scheme = "https"
    print(f"{name} listening on {scheme}://127.0.0.1:{server.server_address[1]}", flush=True)
    try:
        server.serve_forever(poll_interval=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
