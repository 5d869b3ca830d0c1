"""`ptz_calibrate`: measure a camera's counts per degree, speed per level, overshoot and latency; save JSON.

  ptz_calibrate --camera-id ptzcam01 --backend reolink --address http://10.0.0.21 \\
                --credentials-file ~/.config/segame/ptzcam01.yaml --out ptzcam01.json
The camera pans across its whole range: clear the area around it first.

Commissioning (no camera needed): where pan 0 looks and which way the pan counts, from two landmarks
the camera was aimed at (map x, y [m] and the pan the camera showed [deg]), written as the camera's
block of the driver's params file (write `--landmark=-5,20,131` when a value starts with a minus sign):
  ptz_calibrate --camera-id ptzcam01 --position 35.2,20.0 --landmark 80,42,12.5 --landmark 10,75,131.0 \\
                --calibration-file /etc/segame/ptzcam01.json --params-out ptzcam01-params.yaml
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import yaml
from segame_common.credentials import CredentialsError, load_credentials

from .calibration import DEFAULT_UP_TO_SPEED, calibrate, save
from .camera import CameraError
from .commissioning import frame_from_landmarks, params_block
from .onvif import OnvifClient
from .reolink import ReolinkClient


def _within(lo: float, hi: float):
    """An argparse type: a finite number in [lo, hi]."""
    def parse(text: str) -> float:
        value = float(text)
        if not (math.isfinite(value) and lo <= value <= hi):
            raise argparse.ArgumentTypeError(f"{text!r} is not a number in [{lo:g}, {hi:g}]")
        return value
    return parse


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="ptz_calibrate", description=__doc__.splitlines()[0])
    ap.add_argument("--camera-id", required=True)
    ap.add_argument("--backend", choices=("reolink", "onvif"), default="reolink")
    ap.add_argument("--address", help="camera base URL (to measure the camera)")
    ap.add_argument("--credentials-file", help="YAML {username, password}, chmod 600")
    ap.add_argument("--tls-fingerprint", default=None)
    ap.add_argument("--insecure-tls", action="store_true")
    ap.add_argument("--levels", default="1,2,3,4,5", help="speed levels to measure (ONVIF: 1)")
    ap.add_argument("--up-to-speed", type=_within(0.0, 100.0), default=DEFAULT_UP_TO_SPEED,
                    help="then measure further levels until one pans at least this fast [deg/s]: at least twice "
                         "the plan's fastest sweep (the turns need levels well above it)")
    ap.add_argument("--run-seconds", type=_within(0.5, 60.0), default=3.0)
    ap.add_argument("--out", help="calibration JSON to write (with --address)")
    ap.add_argument("--position", help="the camera's map position x,y [m] (commissioning)")
    ap.add_argument("--landmark", action="append", default=[], metavar="X,Y,PAN_DEG",
                    help="a landmark's map position and the camera's pan aimed at it; give two")
    ap.add_argument("--calibration-file", default="", help="calibration JSON the params block names")
    ap.add_argument("--params-out", help="write the camera's params block (home_heading, pan_clockwise) here")
    args = ap.parse_args(argv)
    if args.position or args.landmark:
        return commission(args)
    if not (args.address and args.credentials_file and args.out):
        print("ptz_calibrate: error: measuring needs --address, --credentials-file and --out", file=sys.stderr)
        return 2
    try:
        user, password = load_credentials(args.credentials_file)
        client_type = OnvifClient if args.backend == "onvif" else ReolinkClient
        camera = client_type(args.address, user, password, timeout=2.0, tls_fingerprint=args.tls_fingerprint,
                             insecure_tls=args.insecure_tls)
        levels = [1] if args.backend == "onvif" else [int(x) for x in args.levels.split(",")]
        camera.connect()
        try:
            cal = calibrate(camera, args.camera_id, levels, args.run_seconds, up_to_speed=args.up_to_speed)
        finally:
            camera.stop()
            camera.close()
        save(cal, args.out)
    except (CredentialsError, CameraError, ValueError) as exc:
        print(f"ptz_calibrate: error: {exc}", file=sys.stderr)
        return 2
    print(f"ptz_calibrate: wrote {args.out}")
    return 0


def _numbers(text: str, count: int, flag: str) -> list[float]:
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{flag} {text!r}: expected {count} comma-separated numbers")
    return values


def commission(args: argparse.Namespace) -> int:
    """home_heading and pan_clockwise from two landmark sightings, printed and written as a params block."""
    try:
        if not (args.position and args.params_out):
            raise ValueError("commissioning needs --position, two --landmark and --params-out")
        x, y = _numbers(args.position, 2, "--position")
        sightings = [((lx, ly), pan) for lx, ly, pan in (_numbers(m, 3, "--landmark") for m in args.landmark)]
        frame = frame_from_landmarks((x, y), sightings)
        Path(args.params_out).write_text(yaml.safe_dump(params_block(args.camera_id, frame, args.calibration_file)))
    except (ValueError, OSError) as exc:
        print(f"ptz_calibrate: error: {exc}", file=sys.stderr)
        return 2
    print(f"ptz_calibrate: home_heading {frame.home_heading:.4f} rad ({math.degrees(frame.home_heading):.2f} deg), "
          f"pan_clockwise {frame.clockwise}; wrote {args.params_out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
