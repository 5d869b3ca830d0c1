#!/usr/bin/env python3
"""One recorded trial flight's frames drawn again offline and judged by the detector, frame by frame: why a flight the
truth had in view gave no sighting (or did).

  python scripts/bench/replay_trial_flight.py TRIAL_DIR FLIGHT [--camera cam1] [--from S] [--to S] [--pan true|log]
      [--no-codec] [--quiet] [--model FILE|none]

From the flight's folder of a `segame trial` (docs/trial.md): the sim's truth CSV gives each frame the camera drew
(its instant and true pan), the bag's /segame/sim/truth the drone's position (interpolated to each instant), the
sim's parameters its clutter seed, frame size and view, the facility's cameras file the mount. Each frame is
rendered by the sim's own `render_frame`, through libx264 and back as the stream sends it, and judged by a fresh
`Detector` with the trial's intrinsics and the node's default settings and clutter test (--model), at the true pan
(`--pan true`) or at the pan the live node would have placed it at from the driver's PtzState in the bag (`--pan log`).
Printed per frame (times from launch): the drone's truth pixel, whether a proposal lies on it, and the track on the
drone (its hits, confirmation, hold, score and why it is not reported); at the end the sightings, matched or not.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np
import yaml

MATCH_PX = 3.0  # [px] a proposal or track on the drone: within max(this, its span) of the truth pixel


def read_frames(path: Path) -> list[dict]:
    """The truth CSV's frames, one per frame index (the first stream's when several clients were served)."""
    rows = list(csv.DictReader(path.open()))
    first = rows[0]["stream"] if rows else ""
    return [r for r in rows if r["stream"] == first]


def drone_track(bag: Path) -> tuple[np.ndarray, np.ndarray]:
    from mcap_ros2.reader import read_ros2_messages

    times, positions = [], []
    for m in read_ros2_messages(str(bag), topics=["/segame/sim/truth"]):
        s, p = m.ros_msg.header.stamp, m.ros_msg.pose.pose.position
        times.append(s.sec + 1e-9 * s.nanosec)
        positions.append((p.x, p.y, p.z))
    order = np.argsort(times)
    return np.asarray(times)[order], np.asarray(positions)[order]


def pan_log(bag: Path):
    from mcap_ros2.reader import read_ros2_messages
    from segame_detector.pan_history import PanHistory

    history = PanHistory(max_gap=1.0, max_lead=0.15, keep=1e9)
    for m in read_ros2_messages(str(bag), topics=[t for t in ("/segame/ptz/cam1/state",)]):
        msg = m.ros_msg
        if msg.link_status == 0 and msg.measured_valid:
            s = msg.header.stamp
            history.add(s.sec + 1e-9 * s.nanosec, msg.measured_pan, msg.measured_pan_stddev)
    return history


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trial", type=Path)
    ap.add_argument("flight")
    ap.add_argument("--camera", default="cam1")
    ap.add_argument("--from", dest="t0", type=float, default=-1e9, help="[s from launch] first frame printed")
    ap.add_argument("--to", dest="t1", type=float, default=1e9)
    ap.add_argument("--pan", choices=("true", "log"), default="true")
    ap.add_argument("--no-codec", action="store_true")
    ap.add_argument("--from-launch", action="store_true", help="no drone drawn before the plan's launch (as the sim "
                    "does where the flight's sim.yaml sets drone_from_launch)")
    ap.add_argument("--every", type=int, default=1, help="judge every N-th frame only (a reader that keeps up with "
                    "1/N of the stream, as on a loaded machine)")
    ap.add_argument("--quiet", action="store_true", help="the summary only")
    ap.add_argument("--model", default="", help="clutter model file ('' the shipped one, the node's default; none: "
                    "the hand-set cues)")
    args = ap.parse_args()

    import json

    from segame_detector.clutter_model import chosen_clutter_model
    from segame_detector.detector import Detector, DetectorConfig
    from segame_detector.intrinsics import CameraGeometry, load_intrinsics
    from segame_sim.fakes.video import h264_options
    from segame_sim.render.frame import Exposure, render_frame
    from segame_sim.render.pinhole import PinholeCamera
    from segame_sim.world.objects import Drone
    from segame_sim.world.site import load_world

    folder = args.trial / "flights" / args.flight
    plan = json.loads((folder / "plan.json").read_text())
    sim = yaml.safe_load((folder / "sim.yaml").read_text())["/**"]["ros__parameters"]
    launch = plan["launch_time"]
    from_launch = args.from_launch or bool(sim.get("drone_from_launch", False))
    world = load_world(sim["site_file"])
    clutter = world.clutter(int(sim["seed"]))
    frames = read_frames(folder / "truth" / f"{args.camera}.csv")[::args.every]
    times, positions = drone_track(folder / "flight.mcap")
    history = pan_log(folder / "flight.mcap") if args.pan == "log" else None
    index = list(world.mount_heights).index(args.camera)  # the plan's positions are in the site's sensor order
    mount = (*plan["positions"][index], world.mount_heights[args.camera])
    hfov = float(sim["video_hfov"])
    width, height, fps = int(sim["video_width"]), int(sim["video_height"]), float(sim["video_fps"])
    spec = load_intrinsics(args.trial / "intrinsics.yaml")
    detector = Detector(CameraGeometry.from_file(spec, 0), DetectorConfig(), chosen_clutter_model(args.model))
    codec = None
    if not args.no_codec:
        import av

        encoder = av.CodecContext.create("libx264", "w")
        encoder.width, encoder.height, encoder.pix_fmt = width, height, "yuv420p"
        encoder.framerate = round(fps)
        encoder.options = h264_options(fps)
        codec = (encoder, av.CodecContext.create("h264", "r"))
    sightings, prev_yaw, prev_t = [], None, None
    for k, row in enumerate(frames):
        t, yaw = float(row["time_s"]), float(row["yaw_rad"])
        if not times[0] <= t <= times[-1]:
            prev_yaw, prev_t = yaw, t
            continue
        position = np.array([np.interp(t, times, positions[:, i]) for i in range(3)])
        step = np.array([np.interp(t + 0.05, times, positions[:, i]) for i in range(2)]) - position[:2]
        drone = Drone(position, math.atan2(step[1], step[0]) if np.hypot(*step) > 1e-4 else 0.0)
        if from_launch and t < launch:
            drone = None
        rate = 0.0 if prev_t is None or t <= prev_t else (yaw - prev_yaw) / (t - prev_t)
        cam = PinholeCamera(width, height, hfov, mount, yaw, 0.0)
        img, truth = render_frame(cam, t, list(world.buildings), drone, clutter, Exposure(1.0 / 60.0, rate),
                                  frame_seed=k)
        if codec is not None:
            import av

            frame = av.VideoFrame.from_ndarray(img, format="bgr24")
            frame.pts = k
            decoded = [d for p in codec[0].encode(frame) for d in codec[1].decode(p)]
            img = decoded[-1].to_ndarray(format="bgr24") if decoded else img
        prev_yaw, prev_t = yaw, t
        judged_yaw = yaw
        if history is not None:
            placed = history.placed(t)
            judged_yaw = None if placed is None else placed.pan
        result = detector.process(img, t, judged_yaw)
        sightings += [(t, s) for s in result.sightings]
        if args.quiet or not args.t0 <= t - launch <= args.t1:
            continue
        line = f"{t - launch:7.3f} pan {math.degrees(yaw):8.3f}"
        if judged_yaw is not None and judged_yaw != yaw:
            line += f" (log {math.degrees(judged_yaw - yaw):+.2f})"
        if truth is not None and truth.status == "in_view":
            near = [p for p in result.proposals if math.hypot(p.u - truth.u, p.v - truth.v) <= max(MATCH_PX,
                                                                                                 truth.size)]
            line += f" drone u {truth.u:6.1f} v {truth.v:5.1f} {truth.size:4.1f}px"
            line += "".join(f" prop {p.width}x{p.height} a {p.area} c {p.contrast:.0f} sil {p.mass / p.contrast:.1f}"
                            f"{' within' if p.within_change else ''}" for p in near) or " prop -"
            g = detector.geometry
            for tr in detector.tracker.tracks:
                uv, _ = g.pixels(np.array([tr.x[0]]), np.array([tr.x[1]]), judged_yaw or yaw)
                if math.hypot(uv[0, 0] - truth.u, uv[0, 1] - truth.v) <= max(MATCH_PX, 2 * truth.size):
                    why = detector.tracker.unreported_reason(tr) or "reported"
                    line += (f" | track {tr.track_id} hits {sum(tr.hits)}/{len(tr.hits)} score {tr.score:.2f} "
                             f"cues {tr.cues:.2f} flap {tr.flap:.2f} rate {math.degrees(tr.sky_rate):.1f} deg/s {why}")
        else:
            line += f" drone {truth.status if truth else '-'}"
        line += f" [{len(result.proposals)} proposals]"
        print(line)
    print(f"frames {len(frames)}, sightings {len(sightings)}")
    for t, s in sightings:
        print(f"  {t - launch:7.3f} track {s.track_id} bearing {math.degrees(s.bearing):.2f} deg u {s.u:.1f}")


if __name__ == "__main__":
    main()
