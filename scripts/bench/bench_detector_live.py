#!/usr/bin/env python3
"""Detector latency and load in the running system: `sim`, `ptz_driver` and `detector` as processes.

The sim serves the camera of a plan this script publishes (live_facility.py: the drone crosses 5 m in
front of it), the driver pans it by the plan's schedule, and the detector reads either the sim's
sensor_msgs/Image topic or the camera's HTTP-FLV stream. Printed:
- frame to sighting [ms]: arrival of each SightingArray here less its frame's stamp. On the image topic
  the stamp is the sim's render instant, so this is the whole way from the frame through DDS and
  detection to a subscriber. On a stream the stamp is the detector's capture-time estimate (arrival at
  the detector less `frame_latency`), so the figure holds that model's error too;
- decode to publish [ms], from the detector's own diagnostics (mean and max per 1 s window);
- frames per second the detector judged, and the CPU each process used [cores].

  python scripts/bench/bench_detector_live.py [--input image|flv] [--size 1280x720] [--fps 15] [--seconds 60]
      [--warm-up 10]

Run from the repository after `source scripts/env.sh` (the nodes come from ros2_ws/install).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from live_facility import (
    CAMERA,
    HFOV,
    NodeProcesses,
    RosTestNode,
    cpu_seconds,
    publish_plan,
    seconds_of,
    start_sim,
    write_credentials,
    write_params,
)
from segame_common.qos import EVENT_QOS
from segame_msgs.msg import SightingArray


def start_nodes(procs: NodeProcesses, tmp: Path, args, width: int, height: int) -> dict:
    creds = write_credentials(tmp)
    sim, url, home = start_sim(procs, tmp, creds, video_width=width, video_height=height, video_fps=args.fps,
                               publish_images=args.input == "image")
    driver = procs.start("segame_ptz", "ptz_driver", params_file=write_params(tmp, "ptz_driver", {
        "camera_id": CAMERA, "backend": "reolink", "address": url, "credentials_file": str(creds),
        "home_heading": home, "schedule_source": "plan"}))
    intrinsics = tmp / "intrinsics.yaml"
    intrinsics.write_text(yaml.safe_dump({"width": width, "height": height, "hfov_by_zoom": [HFOV]}))
    source = {"image_topic": f"/segame/sim/{CAMERA}/image"} if args.input == "image" else {
        "video_url": url + "/flv?port=1935&app=bcs&stream=channel0_main.bcs&user={user}&password={password}"}
    detector = procs.start("segame_detector", "detector", params_file=write_params(tmp, "detector", {
        "camera_id": CAMERA, "credentials_file": str(creds), "intrinsics_file": str(intrinsics), **source}))
    return {"sim": sim, "ptz_driver": driver, "detector": detector}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--input", choices=("image", "flv"), default="image")
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--fps", type=float, default=15.0)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--warm-up", type=float, default=10.0,
                    help="[s] before the figures start: discovery, the driver's login, link calibration, frames")
    args = ap.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    arrivals: list[tuple[float, float, int]] = []  # (arrival [s], frame stamp [s], sightings)
    windows: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="bench_live_") as tmpdir:
        procs = NodeProcesses(Path(tmpdir))
        ros = RosTestNode("bench_detector_live")
        try:
            plan = publish_plan(ros, float(int(time.time())) + 3.0, args.warm_up + args.seconds + 10.0)  # noqa: F841
            nodes = start_nodes(procs, Path(tmpdir), args, width, height)
            ros.node.create_subscription(SightingArray, "/segame/sightings", lambda m: arrivals.append(
                (time.time(), seconds_of(m.header.stamp), len(m.sightings))), EVENT_QOS)
            ros.node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: windows.extend(
                {v.key: v.value for v in s.values} for s in m.status if s.name == f"segame detector {CAMERA}"), 10)
            ros.spin_until(lambda: False, timeout=args.warm_up)
            arrivals.clear()
            windows.clear()
            pids = {name: proc.popen.pid for name, proc in nodes.items()}
            cpu0, t0 = {n: cpu_seconds(p) for n, p in pids.items()}, time.monotonic()
            ros.spin_until(lambda: False, timeout=args.seconds)
            cpu = {n: (cpu_seconds(p) - cpu0[n]) / (time.monotonic() - t0) for n, p in pids.items()}
        finally:
            ros.close()
            procs.stop_all()
    report(args, width, height, arrivals, windows, cpu)


def report(args, width: int, height: int, arrivals: list, windows: list, cpu: dict) -> None:
    print(f"{args.input} input, {width}x{height} at {args.fps:g} fps asked, {args.seconds:g} s, "
          f"{os.cpu_count()} cores, 1-min load average at the end {os.getloadavg()[0]:.2f}")
    latency = np.array([(a - s) * 1000.0 for a, s, _ in arrivals])  # the detector publishes only arrays with sightings
    if len(latency):
        print(f"frame to sighting ({len(latency)} arrays, {sum(n for *_, n in arrivals)} sightings): median "
              f"{np.median(latency):.1f} ms, p95 {np.percentile(latency, 95):.1f}, max {latency.max():.1f}")
    else:
        print("no sightings")
    if windows:
        mean = np.array([float(w.get("latency_mean_s", "nan")) for w in windows]) * 1000.0
        worst = np.array([float(w.get("latency_max_s", "nan")) for w in windows]) * 1000.0
        fps = np.array([float(w.get("fps", "nan")) for w in windows])
        print(f"detector diagnostics ({len(windows)} windows): decode to publish mean {np.nanmean(mean):.1f} ms, "
              f"worst window max {np.nanmax(worst):.1f} ms; {np.nanmedian(fps):.1f} fps judged (median window)")
    print("CPU [cores]: " + ", ".join(f"{n} {c:.2f}" for n, c in cpu.items()))


if __name__ == "__main__":
    main()
