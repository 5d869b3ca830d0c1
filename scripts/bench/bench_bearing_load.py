"""Live bearing error against truth, at idle and with both cores loaded by other work: `sim`, `ptz_driver`
and `detector` as processes (bench_detector_live.py's facility: the drone crosses 5 m in front of a camera
panning by the plan), the detector on the camera's HTTP-FLV or RTSP stream, each frame stamped with the
capture instant the stream carries. Each phase runs the same flight; the loaded one beside `--load` busy
processes (one per core by default; `--load 0` runs the idle phase alone). Printed per phase: the drone's
sightings, their bearing error against the sim's Odometry truth at each sighting's stamp (RMS, median,
max) [deg], the part of it that is the pan the detector placed the frame at (each sighting's pan_at_capture
against the sim's true pan at its stamp, from /segame/sim/<camera>/truth), the frame-to-sighting delay, the load
average, and what the detector's /diagnostics counted over the phase's measured seconds (frames taken, frames
skipped for want of a pan, frames the reader dropped).

  python scripts/bench/bench_bearing_load.py [--input flv|rtsp] [--seconds 40] [--load 2] [--warm-up 12]

Run from the repository after `source scripts/env.sh`.
"""

from __future__ import annotations

import argparse
import bisect
import math
import multiprocessing
import os
import tempfile
import time
from pathlib import Path
from urllib.parse import quote

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from live_facility import (
    CAMERA,
    HFOV,
    MOUNT,
    NodeProcesses,
    RosTestNode,
    publish_plan,
    seconds_of,
    start_sim,
    write_credentials,
    write_params,
)
from nav_msgs.msg import Odometry
from segame_common.qos import EVENT_QOS, STATE_QOS
from segame_msgs.msg import CameraTruth, SightingArray

DRONE_GATE = 2.0  # [deg] a track whose median error is under this is the drone's (others are clutter)


def busy(stop) -> None:
    while not stop.is_set():
        sum(i * i for i in range(10_000))


def pan_error(camera_truth: list, sightings: list) -> np.ndarray:
    """[deg] each sighting's pan at capture less the sim's true pan at its stamp (interpolated between frames)."""
    frames = sorted((seconds_of(m.header.stamp), m.pan) for m in camera_truth)
    times = [t for t, _ in frames]
    out = []
    for t, pan in ((t, pan) for t, _, _, pan in sightings):
        i = bisect.bisect_left(times, t)
        if 0 < i < len(times):
            (t0, p0), (t1, p1) = frames[i - 1], frames[i]
            p1 = p0 + (p1 - p0 + math.pi) % (2 * math.pi) - math.pi
            true = p0 + (p1 - p0) * (t - t0) / max(t1 - t0, 1e-9)
            out.append(math.degrees((pan - true + math.pi) % (2 * math.pi) - math.pi))
    return np.array(out)


def bearing_error(odometry: list, sightings: list) -> np.ndarray:
    times = [seconds_of(m.header.stamp) for m in odometry]
    tracks: dict[int, list[float]] = {}
    for t, bearing, track, _ in sightings:
        i = min(max(bisect.bisect_left(times, t), 1), len(times) - 1)
        a, b = odometry[i - 1].pose.pose.position, odometry[i].pose.pose.position
        s = (t - times[i - 1]) / max(times[i] - times[i - 1], 1e-9)
        truth = math.atan2(a.y + s * (b.y - a.y) - MOUNT[1], a.x + s * (b.x - a.x) - MOUNT[0])
        tracks.setdefault(track, []).append(math.degrees((bearing - truth + math.pi) % (2 * math.pi) - math.pi))
    return np.array([e for errors in tracks.values() if np.median(np.abs(errors)) < DRONE_GATE for e in errors])


COUNTS = ("frames", "skipped_no_pan", "dropped")  # the detector's running totals on /diagnostics


def detector_counts(ros) -> dict[str, int]:
    """The detector's newest running totals (COUNTS), kept up to date from /diagnostics."""
    counts: dict[str, int] = {}

    def on_diagnostics(msg) -> None:
        for status in msg.status:
            if status.name == f"segame detector {CAMERA}":
                values = {v.key: v.value for v in status.values}
                counts.update({k: int(values[k]) for k in COUNTS if values.get(k, "").isdigit()})

    ros.node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, EVENT_QOS)
    return counts


def dump(folder: Path, odometry: list, camera_truth: list, sightings: list, received: list) -> None:
    """The phase's records as CSV in `folder`: each sighting (stamp, bearing, track, pan at capture, error against
    Odometry truth at its stamp [deg], wall-clock arrival), each frame's CameraTruth, each Odometry sample."""
    folder.mkdir(parents=True, exist_ok=True)
    times = [seconds_of(m.header.stamp) for m in odometry]
    with (folder / "sightings.csv").open("w") as f:
        f.write("stamp,bearing_deg,track,pan_at_capture_deg,error_deg,received\n")
        for (t, bearing, track, pan), arrived in zip(sightings, received, strict=True):
            i = min(max(bisect.bisect_left(times, t), 1), len(times) - 1)
            a, b = odometry[i - 1].pose.pose.position, odometry[i].pose.pose.position
            k = (t - times[i - 1]) / max(times[i] - times[i - 1], 1e-9)
            truth = math.atan2(a.y + k * (b.y - a.y) - MOUNT[1], a.x + k * (b.x - a.x) - MOUNT[0])
            error = math.degrees((bearing - truth + math.pi) % (2 * math.pi) - math.pi)
            f.write(f"{t:.6f},{math.degrees(bearing):.4f},{track},{math.degrees(pan):.4f},{error:.4f},{arrived:.6f}\n")
    with (folder / "camera_truth.csv").open("w") as f:
        f.write("stamp,stream,frame,pan_deg,status,u,v\n")
        for m in camera_truth:
            f.write(f"{seconds_of(m.header.stamp):.6f},{m.stream},{m.frame},{math.degrees(m.pan):.4f},{m.status},"
                    f"{m.u:.3f},{m.v:.3f}\n")
    with (folder / "odometry.csv").open("w") as f:
        f.write("stamp,x,y\n")
        for t, m in zip(times, odometry, strict=True):
            f.write(f"{t:.6f},{m.pose.pose.position.x:.4f},{m.pose.pose.position.y:.4f}\n")


def phase(args, loaded: bool) -> None:
    stop = multiprocessing.Event()
    hogs = [multiprocessing.Process(target=busy, args=(stop,), daemon=True) for _ in range(args.load if loaded else 0)]
    for hog in hogs:
        hog.start()
    sightings: list[tuple[float, float, int, float]] = []  # stamp, bearing, track, pan at capture
    delays: list[float] = []
    received: list[float] = []  # [s] wall clock when each sighting arrived
    with tempfile.TemporaryDirectory(prefix="bench_bearing_") as tmpdir:
        tmp = Path(tmpdir)
        procs, ros = NodeProcesses(tmp), RosTestNode("bench_bearing_load")
        try:
            plan = publish_plan(ros, float(int(time.time())) + 3.0, args.warm_up + args.seconds + 10.0)  # noqa: F841
            creds = write_credentials(tmp)
            password = yaml.safe_load(creds.read_text())["password"]
            sim, url, home = start_sim(procs, tmp, creds, video_width=640, video_height=360, video_fps=15.0)
            procs.start("segame_ptz", "ptz_driver", params_file=write_params(tmp, "ptz_driver", {
                "camera_id": CAMERA, "backend": "reolink", "address": url, "credentials_file": str(creds),
                "home_heading": home, "schedule_source": "plan"}))
            if args.input == "flv":
                video = url + "/flv?port=1935&app=bcs&stream=channel0_main.bcs&user={user}&password={password}"
            else:
                port = int(sim.wait_for_output(rf"camera {CAMERA} on \S+ rtsp rtsp://127\.0\.0\.1:(\d+)").group(1))
                video = f"rtsp://admin:{quote(password, safe='')}@127.0.0.1:{port}/h264Preview_01_main"
            intrinsics = tmp / "intrinsics.yaml"
            intrinsics.write_text(yaml.safe_dump({"width": 640, "height": 360, "hfov_by_zoom": [HFOV]}))
            procs.start("segame_detector", "detector", params_file=write_params(tmp, "detector", {
                "camera_id": CAMERA, "credentials_file": str(creds), "intrinsics_file": str(intrinsics),
                "video_url": video}))
            odometry = ros.collect(Odometry, "/segame/sim/truth", STATE_QOS)
            camera_truth = ros.collect(CameraTruth, f"/segame/sim/{CAMERA}/truth", EVENT_QOS)

            def on_sightings(msg) -> None:
                delays.append(time.time() - seconds_of(msg.header.stamp))
                sightings.extend((seconds_of(s.header.stamp), s.bearing, s.track_id, s.pan_at_capture)
                                 for s in msg.sightings)
                received.extend(time.time() for _ in msg.sightings)

            ros.node.create_subscription(SightingArray, "/segame/sightings", on_sightings, EVENT_QOS)
            counts = detector_counts(ros)
            ros.spin_until(lambda: False, timeout=args.warm_up)
            sightings.clear()
            delays.clear()
            received.clear()
            before = dict(counts)
            ros.spin_until(lambda: False, timeout=args.seconds)
            counted = {k: counts.get(k, 0) - before.get(k, 0) for k in COUNTS}
            errors = bearing_error(list(odometry), sightings)
            pans = pan_error(list(camera_truth), sightings)
            if args.dump:
                dump(Path(args.dump) / ("loaded" if loaded else "idle"), list(odometry), list(camera_truth),
                     sightings, received)
        finally:
            ros.close()
            procs.stop_all()
            stop.set()
            for hog in hogs:
                hog.join(2.0)
    name = f"loaded ({args.load} busy processes)" if loaded else "idle (nothing of ours beside it)"
    print(f"{name}: {len(errors)} drone sightings of {len(sightings)}; bearing error RMS "
          f"{np.sqrt(np.mean(errors ** 2)) if len(errors) else math.nan:.3f} deg, median "
          f"{np.median(np.abs(errors)) if len(errors) else math.nan:.3f}, max "
          f"{np.max(np.abs(errors)) if len(errors) else math.nan:.3f}; pan at capture against the true pan RMS "
          f"{np.sqrt(np.mean(pans ** 2)) if len(pans) else math.nan:.3f}, max "
          f"{np.max(np.abs(pans)) if len(pans) else math.nan:.3f} deg; frame to sighting median "
          f"{1e3 * np.median(delays) if delays else math.nan:.0f} ms; load average {os.getloadavg()[0]:.2f}; detector "
          f"{counted['frames'] / args.seconds:.1f} frames/s taken, {counted['skipped_no_pan']} skipped without a pan, "
          f"{counted['dropped']} dropped by the reader")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--input", choices=("flv", "rtsp"), default="flv")
    ap.add_argument("--seconds", type=float, default=40.0)
    ap.add_argument("--load", type=int, default=os.cpu_count() or 2,
                    help="busy processes in the loaded phase (0: no loaded phase)")
    ap.add_argument("--warm-up", type=float, default=12.0,
                    help="[s] per phase before the figures start: discovery, the driver's login, the first frames")
    ap.add_argument("--dump", default="", help="write each phase's sightings, CameraTruth and Odometry as CSV here")
    args = ap.parse_args()
    print(f"{args.input}, 640x360 at 15 fps, {args.seconds:g} s per phase, {os.cpu_count()} cores")
    phase(args, loaded=False)
    if args.load > 0:
        phase(args, loaded=True)


if __name__ == "__main__":
    main()
