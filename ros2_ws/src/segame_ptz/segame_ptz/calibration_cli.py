"""`ptz_calibrate`: measure a camera's counts per degree, speed per level, overshoot and latency; save JSON.

  ptz_calibrate --camera-id ptzcam01 --backend reolink --address http://10.0.0.21 \\
                --credentials-file ~/.config/segame/ptzcam01.yaml --out ptzcam01.json
The camera pans across its whole range: clear the area around it first.
"""

from __future__ import annotations

import argparse
import sys

from .calibration import calibrate, save
from .camera import CameraError
from .credentials import CredentialsError, load_credentials
from .onvif import OnvifClient
from .reolink import ReolinkClient


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="ptz_calibrate", description=__doc__.splitlines()[0])
    ap.add_argument("--camera-id", required=True)
    ap.add_argument("--backend", choices=("reolink", "onvif"), default="reolink")
    ap.add_argument("--address", required=True, help="camera base URL")
    ap.add_argument("--credentials-file", required=True, help="YAML {username, password}, chmod 600")
    ap.add_argument("--tls-fingerprint", default=None)
    ap.add_argument("--insecure-tls", action="store_true")
    ap.add_argument("--levels", default="1,2,3,4,5", help="speed levels to measure (ONVIF: 1)")
    ap.add_argument("--run-seconds", type=float, default=3.0)
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    try:
        user, password = load_credentials(args.credentials_file)
        client_type = OnvifClient if args.backend == "onvif" else ReolinkClient
        camera = client_type(args.address, user, password, timeout=2.0, tls_fingerprint=args.tls_fingerprint,
                             insecure_tls=args.insecure_tls)
        levels = [1] if args.backend == "onvif" else [int(x) for x in args.levels.split(",")]
        camera.connect()
        try:
            cal = calibrate(camera, args.camera_id, levels, args.run_seconds)
        finally:
            camera.stop()
            camera.close()
        save(cal, args.out)
    except (CredentialsError, CameraError, ValueError) as exc:
        print(f"ptz_calibrate: error: {exc}", file=sys.stderr)
        return 2
    print(f"ptz_calibrate: wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
