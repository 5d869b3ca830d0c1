#!/usr/bin/env python3
"""Why a live detector missed the drone: one camera of a saved bench_tracker_live run (`--save`) rendered again frame
by frame at the sim's true pans (its CameraTruth), judged by the detector core at the pans its PtzState readings place
(segame_detector.pan_history, as the node does), and each frame's stages printed: the foreground blobs touching the
drone's projection, the drone's detector track (confirmed, acquired, score, its flapping cue's parts) and whether it
was reported; `--probe` adds the model's mean and sigma along the drone's row, `--crops` a PNG of the drone and its
foreground frame by frame.

    python scripts/bench/replay_live_camera.py RUN.npz CAMERA T0 T1 --site SITE.yaml --seed S [--probe] [--crops F]
           [--model FILE|none]
    python scripts/bench/replay_live_camera.py --demo DIR      # a run of its own (a hovering drone, 3 s), replayed

The world is the site file and seed the run's sim was given (bench_tracker_live keeps the site in its temporary
folder); the frames go through libx264 (segame_sim.render.clips), not the sim's own stream, and every frame the sim drew
is judged (the live detector judged those it had CPU for), so a score near its limit may land either side of it.
The detector's clutter test is the node's (the shipped model; --model FILE another, --model none the hand-set cues).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import cv2
import numpy as np
from segame_common.pan_schedule import wrap_angle
from segame_detector.clutter_model import chosen_clutter_model
from segame_detector.detector import Detector, DetectorConfig
from segame_detector.intrinsics import CameraGeometry, load_intrinsics
from segame_detector.pan_history import PanHistory
from segame_detector.tracks import ASPECT_WEIGHT, _std
from segame_sim.render.clips import _codec, _roundtrip
from segame_sim.render.frame import Exposure, render_frame
from segame_sim.render.pinhole import PinholeCamera
from segame_sim.world.objects import Drone
from segame_sim.world.site import load_world

REPO = Path(__file__).resolve().parents[2]
INTRINSICS = REPO / "ros2_ws/src/segame_detector/config/intrinsics_sim_640x360_30deg.yaml"  # the facility's


def flap_parts(track, settle: int) -> str:
    """The flapping cue's three swings (tracks._score) of a detector track."""
    sil, size, aspect = (list(d)[settle:] for d in (track.log_silhouettes, track.log_sizes, track.log_aspects))
    return (f"flap {track.flap:.2f} (silhouette {_std(sil):.2f}, size {2 * _std(size):.2f}, aspect "
            f"{_std(aspect) * ASPECT_WEIGHT:.2f}), sky rate {math.degrees(track.sky_rate):.2f} deg/s")


def on_drone(u: float, v: float, truth) -> bool:
    """Within max(3 px, the drone's span) of its projection (bench_detector's rule)."""
    return math.hypot(u - truth.u, v - truth.v) <= max(3.0, truth.size)


def blobs_at(foreground: np.ndarray | None, truth) -> str:
    if foreground is None:
        return "no model"
    r, u, v = int(max(3, math.ceil(truth.size))), int(round(truth.u)), int(round(truth.v))
    _, labels, stats, _ = cv2.connectedComponentsWithStats(foreground.view("uint8"), connectivity=8)
    touching = sorted({int(k) for k in labels[max(v - r, 0):v + r + 1, max(u - r, 0):u + r + 1].ravel() if k})
    return ", ".join(f"{stats[k][2]}x{stats[k][3]} ({stats[k][4]} px)" for k in touching) or "no blob"


def demo_run(folder: Path) -> list[str]:
    """A saved run of its own in `folder`: bench_tracker_live's two-camera site, cam_west holding a drone that hovers
    3.8 m out, 3 s of frames at 10 fps and PtzState at 20 Hz; the arguments that replay it."""
    import yaml
    from bench_tracker_live import two_camera_site  # this folder is sys.path[0] when the script runs

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "site.yaml").write_text(yaml.safe_dump(two_camera_site()))
    mount, drone = np.array([17.0, 17.0, 4.0]), np.array([20.0, 14.75, 4.0])
    pan = math.atan2(drone[1] - mount[1], drone[0] - mount[0])
    t = np.arange(0.0, 3.0, 0.1)
    frames = np.column_stack([t, np.zeros_like(t), np.full_like(t, pan), np.zeros((len(t), 4))])
    readings = np.arange(-0.5, 3.5, 0.05)
    states = np.column_stack([readings, np.zeros_like(readings), np.full_like(readings, pan),
                              np.full_like(readings, 1e-3), np.full_like(readings, pan), np.zeros_like(readings)])
    np.savez(folder / "run.npz", cameras=np.array(["cam_west"]), mounts=mount[None, :], frames=frames,
             states=states, truth_t=np.array([-1.0, 4.0]), truth_p=np.array([drone, drone]))
    return [str(folder / "run.npz"), "cam_west", "2.0", "3.0", "--site", str(folder / "site.yaml"), "--seed", "0",
            "--warm", "2"]


def main() -> int:
    if len(sys.argv) == 3 and sys.argv[1] == "--demo":
        sys.argv[1:] = demo_run(Path(sys.argv[2]))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run")
    ap.add_argument("camera")
    ap.add_argument("t0", type=float, help="[s] first frame printed (the run's stamps)")
    ap.add_argument("t1", type=float)
    ap.add_argument("--site", required=True, help="the run's site file")
    ap.add_argument("--seed", type=int, required=True, help="the run's sim seed (its clutter)")
    ap.add_argument("--warm", type=float, default=15.0, help="[s] judged before t0 (the model learns, tracks form)")
    ap.add_argument("--width", type=int, default=320, help="[px] the run's --width")
    ap.add_argument("--height", type=int, default=180)
    ap.add_argument("--hfov", type=float, default=30.0, help="[deg] the plan's view (the facility serves it)")
    ap.add_argument("--shapes", action="store_true", help="the track's last silhouettes, sizes and aspects (ln)")
    ap.add_argument("--probe", action="store_true")
    ap.add_argument("--model", default="", help="clutter model file ('' the shipped one, the node's default; none: "
                    "the hand-set cues)")
    ap.add_argument("--crops", default="")
    a = ap.parse_args()
    d = np.load(a.run)
    if "states" not in d:
        print(f"{a.run}: no PtzState readings (saved before bench_tracker_live kept them)", file=sys.stderr)
        return 2
    cameras = [str(c) for c in d["cameras"]]
    ci = cameras.index(a.camera)
    mount = tuple(float(x) for x in d["mounts"][ci])
    frames = d["frames"][d["frames"][:, 1] == ci]
    frames = frames[np.argsort(frames[:, 0])]
    history = PanHistory(max_gap=1.0, max_lead=0.15, keep=math.inf)  # the node's max_state_gap default
    for row in sorted(d["states"][d["states"][:, 1] == ci].tolist()):
        history.add(row[0], row[2], row[3])
    world, geometry = load_world(a.site), CameraGeometry.from_file(load_intrinsics(str(INTRINSICS)), 0)
    clutter = world.clutter(a.seed)
    detector = Detector(geometry, DetectorConfig(), chosen_clutter_model(a.model))
    width, height = a.width, a.height
    codec = _codec(type("Spec", (), {"width": width, "height": height, "fps": 10})())
    rate = np.gradient(np.unwrap(frames[:, 2]), frames[:, 0])
    crops = []
    for n, k in enumerate(np.flatnonzero((frames[:, 0] >= a.t0 - a.warm) & (frames[:, 0] <= a.t1))):
        t, yaw = float(frames[k, 0]), float(frames[k, 2])
        position = np.array([np.interp(t, d["truth_t"], d["truth_p"][:, i]) for i in range(3)])
        camera = PinholeCamera(width, height, math.radians(a.hfov), mount, yaw, 0.0)
        image, truth = render_frame(camera, t, list(world.buildings), Drone(position), clutter,
                                    Exposure(1.0 / 60.0, float(rate[k])), frame_seed=n)
        image = _roundtrip(*codec, image, n)
        placed = history.placed(t)
        pan = None if placed is None else placed.pan
        result = detector.process(image, t, pan, 0.0)
        if t < a.t0 or truth is None or truth.status != "in_view" or pan is None:
            continue
        on = [p for p in result.proposals if on_drone(p.u, p.v, truth)]
        bearing = float(detector.geometry.bearing_elevation([[on[0].u, on[0].v]], pan)[0][0]) if on else math.nan
        mine = [tr for tr in detector.tracker.tracks if tr.last_hit == t and abs(wrap_angle(tr.x[0] - bearing)) < 3e-3]
        track = (f"track {mine[0].track_id}: confirmed {mine[0].confirmed}, acquired {mine[0].acquired}, score "
                 f"{mine[0].score:.2f}, {flap_parts(mine[0], detector.config.tracker.settle_hits)}, unreported: "
                 f"{detector.tracker.unreported_reason(mine[0])}") if mine else "no track hit"
        reported = any(on_drone(s.u, s.v, truth) for s in result.sightings)
        print(f"{t:.2f} u {truth.u:6.1f} pan rate {math.degrees(rate[k]):6.2f} deg/s, pan placed "
              f"{math.degrees(wrap_angle(pan - yaw)):+.3f} deg off; blobs at the drone "
              f"{blobs_at(detector.background.foreground, truth)}; {track}; "
              f"{'REPORTED' if reported else 'not reported'}", flush=True)
        if a.shapes and mine:
            for name in ("log_silhouettes", "log_sizes", "log_aspects", "within"):
                print(f"    {name} " + " ".join(f"{x:+.2f}" for x in list(getattr(mine[0], name))[-8:]))
        u, v = int(round(truth.u)), int(round(truth.v))
        if a.probe:
            gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(float)
            cols = slice(max(u - 14, 0), u + 14)
            for name, values in (("frame", gray[v, cols]), ("mean", detector.background._mean[v, cols]),
                                 ("sigma", np.sqrt(detector.background._var[v, cols]))):
                print(f"    {name:5s} " + " ".join(f"{x:3.0f}" for x in values))
        if a.crops:
            gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
            box = (slice(max(v - 12, 0), v + 12), slice(max(u - 24, 0), u + 24))
            fg = detector.background.foreground
            mask = (fg[box] * 255).astype(np.uint8) if fg is not None else np.zeros_like(gray[box])
            crops.append(cv2.resize(np.concatenate([gray[box], mask]), None, fx=4, fy=4,
                                    interpolation=cv2.INTER_NEAREST))
    if a.crops and crops:
        w = min(c.shape[1] for c in crops)
        cv2.imwrite(a.crops, np.concatenate([c[:, :w] for c in crops], axis=1))
        print(f"crops of {len(crops)} frames (the frame above, its foreground below) in {a.crops}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
