#!/usr/bin/env python3
"""A `bench_bearing_load.py --dump` phase drawn again offline and judged by the detector as the node judges it (the
shipped clutter model, the node's default settings): where a reported sighting lies off the drone, which track made
it and what that track took in the frames before.

  python scripts/bench/replay_bearing_dump.py DUMP_PHASE_DIR [--every N] [--gate DEG] [--no-codec] [--history K]

From the phase's folder (camera_truth.csv: each frame the sim drew, its instant and true map pan; odometry.csv: the
drone's track): each frame is rendered by the sim's own `render_frame` on the bench's facility (the airfield, its
clutter of seed 0, the camera on the hangar's wall, the drone at the plan's 3 m), through libx264 and back, and
judged at its true pan. Printed: the sightings, their bearing error against the drone at their instant (RMS, median,
max), and for each sighting more than --gate off the drone the last --history frames of its track (the bearing it was
predicted at, its gate's 1-sigma, the measurement it took and how far that lay off the drone).
"""

from __future__ import annotations

import argparse
import copy
import csv
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from live_facility import CAMERA, HFOV, MOUNT, SITE  # noqa: E402

DRONE_HEIGHT = 3.0  # [m] the bench's plan flies the drone at this height


def read_phase(folder: Path) -> tuple[list[tuple[float, float]], np.ndarray, np.ndarray]:
    """The frames of the first stream (instant [s], map pan [rad]), the odometry's instants and (x, y) [m]."""
    rows = list(csv.DictReader((folder / "camera_truth.csv").open()))
    first = rows[0]["stream"]
    frames = [(float(r["stamp"]), math.radians(float(r["pan_deg"]))) for r in rows if r["stream"] == first]
    odo = np.loadtxt(folder / "odometry.csv", delimiter=",", skiprows=1)
    return sorted(frames), odo[:, 0], odo[:, 1:3]


def drone_at(t: float, times: np.ndarray, xy: np.ndarray) -> np.ndarray:
    return np.array([np.interp(t, times, xy[:, 0]), np.interp(t, times, xy[:, 1]), DRONE_HEIGHT])


def true_bearing(t: float, times: np.ndarray, xy: np.ndarray) -> float:
    p = drone_at(t, times, xy)
    return math.atan2(p[1] - MOUNT[1], p[0] - MOUNT[0])


def wrapped_deg(a: float) -> float:
    return math.degrees((a + math.pi) % (2 * math.pi) - math.pi)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("phase", type=Path)
    ap.add_argument("--every", type=int, default=1, help="judge every N-th frame the sim drew (a slower reader)")
    ap.add_argument("--gate", type=float, default=2.0, help="[deg] a sighting further off the drone is shown")
    ap.add_argument("--history", type=int, default=12, help="frames of the bad sighting's track shown")
    ap.add_argument("--no-codec", action="store_true")
    ap.add_argument("--tracks", type=int, nargs="*", default=[], help="also show these tracks' whole history")
    args = ap.parse_args()

    import av
    from segame_detector.clutter_model import chosen_clutter_model
    from segame_detector.detector import Detector, DetectorConfig
    from segame_detector.intrinsics import CameraGeometry, IntrinsicsFile
    from segame_detector.tracks import predict_all
    from segame_sim.fakes.video import h264_options
    from segame_sim.render.frame import Exposure, render_frame
    from segame_sim.render.pinhole import PinholeCamera
    from segame_sim.world.objects import Drone
    from segame_sim.world.site import load_world

    width, height, fps = 640, 360, 15
    frames, times, xy = read_phase(args.phase)
    frames = frames[::args.every]
    world = load_world(SITE)
    clutter = world.clutter(0)
    mount = (*MOUNT, world.mount_heights[CAMERA])
    spec = IntrinsicsFile(width=width, height=height, hfov_by_zoom=[HFOV])
    detector = Detector(CameraGeometry.from_file(spec, 0), DetectorConfig(), chosen_clutter_model(""))
    encoder = av.CodecContext.create("libx264", "w")
    encoder.width, encoder.height, encoder.pix_fmt, encoder.framerate = width, height, "yuv420p", fps
    encoder.options = h264_options(fps)
    decoder = av.CodecContext.create("h264", "r")
    history: dict[int, list[str]] = {}
    errors, bad = [], []
    prev = None
    for k, (t, yaw) in enumerate(frames):
        if not times[0] <= t <= times[-1]:
            continue
        position = drone_at(t, times, xy)
        ahead = drone_at(t + 0.05, times, xy) - position
        drone = Drone(position, math.atan2(ahead[1], ahead[0]) if np.hypot(*ahead[:2]) > 1e-4 else 0.0)
        rate = 0.0 if prev is None or t <= prev[0] else (yaw - prev[1]) / (t - prev[0])
        prev = (t, yaw)
        cam = PinholeCamera(width, height, HFOV, mount, yaw, 0.0)
        img, seen = render_frame(cam, t, list(world.buildings), drone, clutter, Exposure(1.0 / 60.0, rate),
                                 frame_seed=k)
        if not args.no_codec:
            frame = av.VideoFrame.from_ndarray(img, format="bgr24")
            frame.pts = k
            decoded = [d for p in encoder.encode(frame) for d in decoder.decode(p)]
            if not decoded:
                continue
            img = decoded[-1].to_ndarray(format="bgr24")
        ahead_tracks = copy.deepcopy(detector.tracker.tracks)
        predict_all(ahead_tracks, t, detector.config.tracker)
        predicted = {tr.track_id: (tr.x[0], math.sqrt(tr.p[0, 0])) for tr in ahead_tracks}
        result = detector.process(img, t, yaw)
        truth = true_bearing(t, times, xy)
        taken = {id(tr): m for tr, m, _ in detector.tracker.features}
        holder = {id(m.proposal): tr.track_id for tr, m, _ in detector.tracker.features}
        drone_line = "drone not in view"
        if seen is not None and seen.status == "in_view":
            near = [p for p in result.proposals if math.hypot(p.u - seen.u, p.v - seen.v) <= max(3.0, seen.size)]
            drone_line = f"drone at u {seen.u:.0f} v {seen.v:.0f}: " + (", ".join(
                f"proposal {p.width}x{p.height} taken by {holder.get(id(p), 'none')}" for p in near) or "no proposal")
        for tr in detector.tracker.tracks:
            m = taken.get(id(tr))
            before = predicted.get(tr.track_id)
            line = f"{t - frames[0][0]:8.3f} track {tr.track_id:4d} hits {sum(tr.hits):2d}/{len(tr.hits):2d} "
            line += f"p {tr.score:.2f} {'acq' if tr.acquired else '   '} "
            if before is not None:
                line += f"predicted {math.degrees(before[0]):8.2f} sd {math.degrees(before[1]):6.2f} "
            line += (f"took {math.degrees(m.bearing):8.2f} ({wrapped_deg(m.bearing - truth):+7.2f} off drone) "
                     f"{m.proposal.width}x{m.proposal.height}" if m is not None else "missed")
            history.setdefault(tr.track_id, []).append(line + f" | {drone_line}")
        for s in result.sightings:
            error = wrapped_deg(s.bearing - truth)
            errors.append(error)
            if abs(error) > args.gate:
                bad.append((t, s, error))
    e = np.abs(np.array(errors))
    print(f"{args.phase}: {len(frames)} frames (every {args.every}), {len(e)} sightings; bearing error RMS "
          f"{math.sqrt(np.mean(e ** 2)) if len(e) else math.nan:.3f} deg, median "
          f"{np.median(e) if len(e) else math.nan:.3f}, max {np.max(e) if len(e) else math.nan:.3f}; "
          f"{len(bad)} off the drone by more than {args.gate:g} deg")
    shown = set()
    for t, s, error in bad:
        print(f"\n{t - frames[0][0]:.3f} s: track {s.track_id} reported {math.degrees(s.bearing):.2f} deg, "
              f"{error:+.2f} deg off the drone, score {s.score:.2f}")
        if s.track_id in shown:
            continue
        shown.add(s.track_id)
        lines = history[s.track_id]
        upto = next(i for i, line in enumerate(lines) if line.startswith(f"{t - frames[0][0]:8.3f}"))
        print("\n".join(lines[max(0, upto - args.history):upto + 1]))

    for track_id in args.tracks:
        print(f"\ntrack {track_id}:\n" + "\n".join(history.get(track_id, [])))


if __name__ == "__main__":
    main()
