#!/usr/bin/env python3
"""Simulated camera benchmark.

Per core: frames rendered, and rendered + H.264-encoded (libx264 through PyAV), per second at 640x360,
1280x720 and 1920x1080, a busy scene (clutter on, panning 6 deg/s):
  python scripts/bench/bench_sim.py [--frames 60] [--cpu 0]
Live (`--live`): fake cameras (segame_sim.plan_cameras.SimCamera) all in this one process, every core it may
use, each read over RTSP by its own decoding process (OpenCV's FFmpeg, as a detector reads it); frames per
second each client receives, and the CPU the camera process used (the sim node gives each camera a process of
its own: bench_sim_truth.py measures that):
  python scripts/bench/bench_sim.py --live [--cameras 3] [--size 1280x720] [--fps 15] [--seconds 30]
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np
from segame_sim.render.frame import Exposure, render_frame
from segame_sim.render.pinhole import PinholeCamera
from segame_sim.world.objects import Clutter, Drone, Prism
from segame_testing.render_scenes import busy_buildings

RESOLUTIONS = ((640, 360), (1280, 720), (1920, 1080))


def scene() -> tuple[list[Prism], Clutter]:
    buildings = busy_buildings()
    return buildings, Clutter(seed=11, area=(0.0, 100.0, 0.0, 100.0))


def encoder(width: int, height: int):
    """An in-memory libx264 stream at 15 fps (what a Reolink main stream carries), ultrafast, zero latency."""
    import io

    import av

    container = av.open(io.BytesIO(), mode="w", format="mp4")
    stream = container.add_stream("libx264", rate=15, options={"preset": "ultrafast", "tune": "zerolatency"})
    stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
    return container, stream


def run(width: int, height: int, frames: int, encode: bool, hfov: float = math.radians(80.0)) -> tuple[float, float]:
    """(frames per second of wall time, CPU [ms] per frame of this process): the CPU figure is what a frame costs
    whatever else the core runs."""
    buildings, clutter = scene()
    cam = PinholeCamera(width, height, hfov, (50.0, 0.5, 6.0), yaw=math.radians(90), tilt=0.08)
    rate = math.radians(6.0)
    container, stream = encoder(width, height) if encode else (None, None)
    import av

    t0, cpu0 = time.perf_counter(), time.process_time()
    for k in range(frames):
        t = k / 15.0
        view = cam.with_pose(cam.yaw + rate * t)
        drone = Drone(np.array([50.0 + 10 * math.sin(0.2 * t), 40.0, 9.0]))
        img, _ = render_frame(view, t, buildings, drone, clutter, Exposure(1 / 60, rate), frame_seed=k)
        if encode:
            for packet in stream.encode(av.VideoFrame.from_ndarray(img, format="bgr24")):
                container.mux(packet)
    if encode:
        for packet in stream.encode():
            container.mux(packet)
        container.close()
    return frames / (time.perf_counter() - t0), 1e3 * (time.process_time() - cpu0) / max(frames, 1)


READER = """
import os, sys, time
os.environ["OPENCV_FFMPEG_CAPTURE_OPTIONS"] = "rtsp_transport;tcp|fflags;nobuffer|flags;low_delay"
import cv2
cap = cv2.VideoCapture(sys.argv[1], cv2.CAP_FFMPEG)
frames, start, seconds = 0, None, float(sys.argv[2])
while cap.isOpened():
    ok, _ = cap.read()
    if not ok:
        break
    start = start or time.monotonic()
    frames += 1
    if time.monotonic() - start >= seconds:
        break
print(frames / max(time.monotonic() - (start or time.monotonic()), 1e-9))
"""


def live(cameras: int, width: int, height: int, fps: float, seconds: float) -> None:
    import subprocess
    import sys
    from pathlib import Path

    from segame_sim.plan_cameras import CameraSetup, SimCamera
    from segame_sim.world.site import load_world

    site = Path(__file__).resolve().parents[2] / "ros2_ws/src/segame_planner/sites/airfield.yaml"
    world = load_world(str(site))
    served = [SimCamera(CameraSetup(f"cam{i}", (47.5 + 10 * i, 52.0, 4.0), math.radians(-90.0 + 20 * i),
                                    math.radians(25.0), width, height, fps, seed=i), world, ("admin", "bench"),
                        lambda t: Drone(np.array([48.0, 47.0, 3.0])))
              for i in range(cameras)]
    cpu0 = os.times()
    readers = [subprocess.Popen([sys.executable, "-c", READER, cam.rtsp.url().replace("rtsp://", "rtsp://admin:bench@"),
                                 str(seconds)], stdout=subprocess.PIPE, text=True) for cam in served]
    rates = [float(r.communicate(timeout=seconds + 60)[0].strip() or 0.0) for r in readers]
    cpu1 = os.times()
    for cam in served:
        cam.stop()
    used = (cpu1.user - cpu0.user + cpu1.system - cpu0.system) / (cpu1.elapsed - cpu0.elapsed)
    print(f"{cameras} cameras at {width}x{height}, {fps:g} fps asked, each read over RTSP by its own process for "
          f"{seconds:g} s: received {' / '.join(f'{r:.1f}' for r in rates)} fps; the camera process used "
          f"{used:.2f} cores (of {os.cpu_count()})")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--cpu", type=int, default=0, help="pin to this core")
    ap.add_argument("--live", action="store_true", help="serve the facility's cameras and read them over RTSP")
    ap.add_argument("--cameras", type=int, default=3)
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--fps", type=float, default=15.0)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--hfov", type=float, default=80.0, help="[deg] the camera's view (the trial's sites: 30)")
    args = ap.parse_args()
    if args.live:
        width, height = (int(x) for x in args.size.split("x"))
        live(args.cameras, width, height, args.fps, args.seconds)
        return
    os.sched_setaffinity(0, {args.cpu})
    print(f"one core (cpu {args.cpu}), {args.frames} frames each, clutter on, panning 6 deg/s, hfov {args.hfov:g} deg")
    print(f"{'resolution':>11} {'render fps':>11} {'render+H.264 fps':>17} {'render CPU [ms]':>16} "
          f"{'render+H.264 CPU [ms]':>22}")
    for w, h in RESOLUTIONS:
        hfov = math.radians(args.hfov)
        (fps, cpu), (fps_h264, cpu_h264) = run(w, h, args.frames, False, hfov), run(w, h, args.frames, True, hfov)
        print(f"{w:>5}x{h:<5} {fps:11.1f} {fps_h264:17.1f} {cpu:16.1f} {cpu_h264:22.1f}", flush=True)


if __name__ == "__main__":
    main()
