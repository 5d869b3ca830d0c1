#!/usr/bin/env python3
"""Puts clips of both scene sources through the detector's proposal stage once and keeps the result
(segame_detector.proposal_log: one .npz per clip), so that the tracker and the clutter classifier are
trained and compared on them in seconds (`segame detect-train`).

  python scripts/bench/record_proposals.py --out DIR [--scenegen CLIP_DIR ...]
         [--sim-passes FIRST COUNT] [--sim-motion MOTION] [--sim-range MIN MAX] [--sim-still]
         [--sim-camera W H HFOV_DEG] [--sim-wall]
         [--sim-clutter FIRST COUNT] [--sim-record DIR] [--quick]

--scenegen: segame_scenegen clip folders (docs/scenegen.md), read as `segame detect` reads a recording (video,
pan log, intrinsics, truth). --sim-passes / --sim-clutter: bench_detector's encounter passes and clutter clips
(segame_sim's renderer), rendered, or read back from bench_detector's own --record folder (--sim-record).
--sim-range redraws each pass's range (log-uniform, metres) so that the drone is near (bench_detector's 6-40 m
put it at 1-10 px: a model fitted on those never sees a drone 10-40 px across); --sim-still holds the camera on
the drone's side of the sweep (a cued camera's view: the background still, the drone the only mover);
--sim-camera sets the passes' camera (the live bench's cued camera is 320x180 at 30 deg); --sim-wall stands a plain
wall behind each pass's drone (the live bench's drone hovers before one; the site's buildings are seldom behind a
near drone, so a model fitted without it never sees an evenly dark blob on an even grey).
Each log names its source, kind, seed and split (segame_scenegen.splits); a log already in DIR is kept.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_detector as bd  # noqa: E402
from segame_detector.detect_cli import Recording, read_pan_log  # noqa: E402
from segame_detector.detector import Detector  # noqa: E402
from segame_detector.intrinsics import CameraGeometry, load_intrinsics  # noqa: E402
from segame_detector.proposal_log import write_log  # noqa: E402
from segame_detector.scoring import Truth, read_truth  # noqa: E402
from segame_scenegen.splits import split_of  # noqa: E402
from segame_sim.world.objects import Prism  # noqa: E402


def motion_tag(motion: str) -> str:
    """The log name's part for the drone's flight: none for the straight flights every log before had."""
    return "" if motion == "line" else f"{motion}_"


def record_scenegen(clip: Path, out: Path) -> Path:
    meta = json.loads((clip / "meta.json").read_text())
    kind, seed = meta["params"]["kind"], int(meta["params"]["seed"])
    motion = meta["params"].get("motion", "line")
    path = out / f"scenegen_{kind}_{motion_tag(motion)}{seed:06d}.npz"
    if path.exists():
        return path
    geometry = CameraGeometry.from_file(load_intrinsics(clip / "intrinsics.yaml"))
    history = read_pan_log(str(clip / "pan.csv"))
    truth = read_truth(str(clip / "truth.csv"))
    recording = Recording(str(clip / "video.mp4"), float(meta["video_start_s"]), float(meta["params"]["fps"]))
    detector = Detector(geometry)
    times, yaws, proposals = [], [], []
    for _k, t, image in recording.frames():
        yaw = history.at(t)
        found, _ = detector.propose(image, t, yaw)
        times.append(t)
        yaws.append(math.nan if yaw is None else yaw)
        proposals.append(found)
    recording.release()
    about = {"source": "segame_scenegen", "kind": kind, "seed": seed, "split": split_of("segame_scenegen", kind, seed),
             "duration": float(meta["params"]["duration"]), "motion": motion}
    write_log(path, times, yaws, proposals, geometry, float(meta["params"]["fps"]), truth, about)
    return path


def sim_truth(frames: list, spec) -> Truth:
    """bench_detector's frame truth as scoring.Truth: in view, pixel, span; bearing from the mount."""
    n = len(frames)
    bearing, u, v, span, in_view = (np.full(n, np.nan) for _ in range(5))
    for k, f in enumerate(frames):
        if f.truth is not None and f.drone is not None:
            d = np.asarray(f.drone) - np.asarray(spec.mount)
            bearing[k] = math.atan2(d[1], d[0])
            if f.truth.status == "in_view":
                u[k], v[k], span[k], in_view[k] = f.truth.u, f.truth.v, f.truth.size, 1.0
    in_view = np.nan_to_num(in_view) == 1.0
    return Truth(np.array([f.time for f in frames]), bearing, u, v, span, in_view)


def nearer(spec: bd.ClipSpec, index: int, near: tuple[float, float] | None, still: bool,
           camera: tuple[float, float, float] | None = None) -> bd.ClipSpec:
    """The pass with its range redrawn in `near` [m] and its altitude within 17 deg of the mount's height (a
    stream of their own: the scene, time and motion stay) and, when `still`, the camera held at the drone's
    bearing (a sweep of a thousandth of a degree)."""
    drone = spec.drone
    if near is not None:
        rng = np.random.default_rng([index, 406])
        distance = float(math.exp(rng.uniform(*np.log(near))))
        # within 17 deg of the mount's height: the pass's 1.5-9 m altitudes would put a near drone above the view
        height = spec.mount[2] + distance * float(rng.uniform(-0.3, 0.3))
        drone = bd.PassSpec(**{**drone.__dict__, "range": distance, "altitude": height})
    if camera is not None:  # the camera's width, height [px] and hfov [deg]
        spec = bd.ClipSpec(**{**spec.__dict__, "width": int(camera[0]), "height": int(camera[1]),
                              "hfov": math.radians(camera[2])})
    if still:
        return bd.ClipSpec(**{**spec.__dict__, "drone": drone, "psi0": drone.bearing,
                              "half_sweep": math.radians(1e-3), "pan_rate": math.radians(1e-3)})
    return bd.ClipSpec(**{**spec.__dict__, "drone": drone})


def view_tag(near: tuple[float, float] | None, still: bool, camera: tuple[float, float, float] | None = None,
             wall: bool = False) -> str:
    size = f"{int(camera[0])}x{int(camera[1])}_{camera[2]:g}deg_" if camera is not None else ""
    return ("near_" if near is not None else "") + ("still_" if still else "") + ("wall_" if wall else "") + size


def wall_behind(spec: bd.ClipSpec, index: int) -> Prism:
    """A plain wall 16 m wide, 2 m deep and 10 m tall across the pass's ray, 4-12 m beyond the drone (a stream of
    its own: the pass's scene and motion stay)."""
    gap = float(np.random.default_rng([index, 407]).uniform(4.0, 12.0))
    b = spec.drone.bearing
    normal, along = np.array([math.cos(b), math.sin(b)]), np.array([-math.sin(b), math.cos(b)])
    centre = np.asarray(spec.mount[:2]) + (spec.drone.range + gap + 1.0) * normal
    corners = [centre + sa * 8.0 * along + sn * 1.0 * normal for sa, sn in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return Prism(np.array(corners), 10.0)


def record_sim(bench: bd.Bench, kind: str, index: int, out: Path, motion: str = "line",
               near: tuple[float, float] | None = None, still: bool = False,
               camera: tuple[float, float, float] | None = None, wall: bool = False) -> Path:
    tag = motion_tag(motion) + view_tag(near, still, camera, wall) if kind == "encounter" else ""
    path = out / f"sim_{kind}_{tag}{index:04d}.npz"
    if path.exists():
        return path
    if kind == "encounter":
        name, spec = f"pass_{tag}{index}", nearer(bd.encounter_spec(index, 1280, 720, motion), index, near, still,
                                                  camera)
    else:
        spec = bd.encounter_spec(1000 + index, 1280, 720)
        spec = bd.ClipSpec(**{**spec.__dict__, "drone": None, "duration": spec.duration if bd.QUICK["on"] else 60.0})
        name = f"clutter_{index}"
    if wall and kind == "encounter":
        bench = bd.Bench([*bench.buildings, wall_behind(spec, index)], bench.area, record=bench.record)
    frames = list(bench.frames(name, spec))
    about = {"source": "bench_detector", "kind": kind, "seed": index, "split": split_of("bench_detector", kind, index),
             "motion": motion if kind == "encounter" else "none",
             "view": view_tag(near, still, camera, wall).rstrip("_") or "sweep"}
    write_log(path, [f.time for f in frames], [f.yaw for f in frames], [f.proposals for f in frames],
              bd.geometry(spec), spec.fps, sim_truth(frames, spec), about)
    return path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--scenegen", nargs="*", default=[])
    ap.add_argument("--sim-passes", nargs=2, type=int, default=(0, 0), metavar=("FIRST", "COUNT"))
    ap.add_argument("--sim-motion", choices=bd.MOTIONS, default="line",
                    help="the drone's flight in the --sim-passes (bench_detector.MOTIONS)")
    ap.add_argument("--sim-range", nargs=2, type=float, default=None, metavar=("MIN", "MAX"),
                    help="redraw the --sim-passes' ranges log-uniform in [MIN, MAX] m (a near drone)")
    ap.add_argument("--sim-still", action="store_true", help="the camera held on the drone's side (no sweep)")
    ap.add_argument("--sim-camera", nargs=3, type=float, default=None, metavar=("WIDTH", "HEIGHT", "HFOV_DEG"),
                    help="the --sim-passes' camera (default 1280 720 87: bench_detector's); 320 180 30 is the live "
                         "bench's cued camera")
    ap.add_argument("--sim-wall", action="store_true", help="a plain wall behind each --sim-passes drone")
    ap.add_argument("--sim-clutter", nargs=2, type=int, default=(0, 0), metavar=("FIRST", "COUNT"))
    ap.add_argument("--sim-record", default="", help="bench_detector's --record folder to read clips back from")
    ap.add_argument("--quick", action="store_true", help="sim clips of 4 s at 320x180 (the smoke test)")
    args = ap.parse_args()
    if args.sim_range is not None and not 0.5 <= args.sim_range[0] <= args.sim_range[1] <= 1000.0:
        ap.error("--sim-range: MIN and MAX must satisfy 0.5 <= MIN <= MAX <= 1000 (m)")
    if args.sim_camera is not None and not (64 <= args.sim_camera[0] <= 4096 and 36 <= args.sim_camera[1] <= 4096
                                            and 5.0 <= args.sim_camera[2] <= 120.0):
        ap.error("--sim-camera: WIDTH 64-4096, HEIGHT 36-4096 px, HFOV_DEG 5-120")
    import cv2

    cv2.setNumThreads(1)
    bd.QUICK["on"] = args.quick
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    buildings, area = bd.site()
    bench = bd.Bench(buildings, area, record=Path(args.sim_record) if args.sim_record else None)
    jobs = [("scenegen", Path(c)) for c in args.scenegen]
    jobs += [("encounter", i) for i in range(args.sim_passes[0], sum(args.sim_passes))]
    jobs += [("clutter", i) for i in range(args.sim_clutter[0], sum(args.sim_clutter))]
    for kind, what in jobs:
        t0 = time.process_time()
        path = (record_scenegen(what, out) if kind == "scenegen"
                else record_sim(bench, kind, what, out, args.sim_motion,
                                args.sim_range and tuple(args.sim_range), args.sim_still,
                                args.sim_camera and tuple(args.sim_camera), args.sim_wall))
        print(f"record_proposals: {path} ({time.process_time() - t0:.1f} CPU s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
