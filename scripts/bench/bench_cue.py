#!/usr/bin/env python3
"""Cue-to-track on the fake camera's pan axis: how well a cued driver holds a drone in the central
third of its frame, and how soon it is back on its sweep after the cue.

The axis is segame_sim's PanModel (the fake RLC-823A's: speeds 1.5-7.8 deg/s at levels 1-5, 1.09 s
coast after a Stop or before a reversal, 50 ms latency) on a simulated clock; the driver
(segame_ptz.driver, its planner and the cue of segame_ptz.cue) runs at 20 Hz with the RLC-823A's
nominal calibration, its sweep the case study's d1 schedule shape (half-sweep 60 deg, period 40 s:
6 deg/s). The track it follows is the drone's truth at 10 Hz with white noise of `--noise` m on
position and `--noise` m/s on velocity (the fused tracks' own spread is 0.1-0.3 m: bench_tracker.py).
The drone crosses the view 25 m out (15 m with --near) at each speed; the cue starts 2 s in and
lasts `cue_max_time`. With `--rays own|other|drop` the track is a ray (one camera alone sees it, range unknown) for
`--ray-time` s after every `--fused-time` s of 3-D track: this camera's own ray or another camera's (20 m south of
this one), the true direction with 0.1 deg of noise, or nothing offered at all (how the driver took a ray before it
followed one: it dropped them). Central third: |bearing of the drone - pan| <= 87 / 6 deg. Back on schedule:
the first instant after the cue's end from which |pan - psi(t)| stays within 1 deg for 2 s.

    python scripts/bench/bench_cue.py                # ~1 min of CPU
    python scripts/bench/bench_cue.py --chain --fps 1.25 --coast-frames 1 6

`--chain`: the loop closed through the tracker. The cued camera and a second one fixed 20 m south, facing the
drone's crossing, judge `--fps` frames a second each (a loaded detector on the sim: 1-2), every frame in which the
drone is inside the camera's view (its true pan on the axis) reported with probability `--p-detect`, at the
detector's stated 1-sigmas (segame_tracker.synthetic), `--latency` s after capture; segame_tracker's core filters
them (its defaults, `coast_frames` as given) and its tracks, predicted to now at 10 Hz, are what the driver cues on.
The cue starts when the tracker confirms the track and names this camera; its time runs until it ends (its
`cue_max_time`, the track's end, or the tracker moving it). Central third of the cue's time, as above, and how
each cue ended.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import yaml
from segame_common.pan_schedule import PanSchedule, wrap_angle
from segame_ptz.calibration import reolink_default
from segame_ptz.cue import ON_CONFIRM, Cue, CueConfig, CueRay, CueTrack, bearing
from segame_ptz.driver import MountFrame, PtzDriver
from segame_sim.fakes.pan_model import PanModel, PanModelConfig
from segame_testing.rejoin import Rejoin
from segame_tracker.config import TrackerConfig
from segame_tracker.synthetic import detector_sigmas
from segame_tracker.tracker import FUSED, FusedTracker, Sighting, TrackState

HFOV = math.radians(87.0)  # --hfov
VFOV = math.radians(49.0)
RATE = 20.0  # [Hz] the driver's control loop
EARLY = 1.5  # [s] --live: the frames outside the central third in each cue's first EARLY s are counted apart
HELD = 2.0  # [s]


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class AxisCamera:
    """The driver's PanCamera over a PanModel: what the fake Reolink serves over HTTP, without HTTP."""

    def __init__(self, model: PanModel, counts_per_degree: float) -> None:
        self.model, self.cpd = model, counts_per_degree

    def connect(self) -> None:
        pass

    def close(self) -> None:
        pass

    def move(self, direction: int, level: int) -> None:
        self.model.command(direction, level)

    def stop(self) -> None:
        self.model.command(0)

    def halt(self) -> None:
        self.stop()

    def position(self) -> float:
        return float(self.model.counts())


OTHER_MOUNT = np.array([0.0, -20.0, 4.0])  # [m] the camera whose ray `--rays other` offers


def offered(position: np.ndarray, v: np.ndarray, t: float, rays: str, ray_at: bool, noise: float,
            rng: np.random.Generator) -> CueTrack | None:
    """The track as the tracker publishes it at t: 3-D with `noise`, or (`ray_at`) a ray of kind `rays`."""
    if not ray_at or rays == "none":
        return CueTrack(1, t, position + rng.normal(0, noise, 3), v + rng.normal(0, noise, 3), True, "cam")
    if rays == "drop":
        return None
    origin = np.array([0.0, 0.0, 4.0]) if rays == "own" else OTHER_MOUNT
    d = position - origin
    sigma = math.radians(0.1)
    ray = CueRay(origin, math.atan2(d[1], d[0]) + rng.normal(0, sigma),
                 math.atan2(d[2], math.hypot(d[0], d[1])) + rng.normal(0, sigma))
    return CueTrack(1, t, np.zeros(3), np.zeros(3), True, "cam" if rays == "own" else "", ray)


def swept_driver(clock: Clock, period: float) -> tuple[PtzDriver, PanModel, MountFrame, PanSchedule]:
    """A Reolink-like camera at the origin on the simulated `clock`, sweeping 0 +- 60 deg every `period` [s]."""
    cal = reolink_default("cam")
    model = PanModel(PanModelConfig(counts_per_degree=cal.counts_per_degree, start_pan=180.0), clock=clock)
    frame = MountFrame(home_heading=math.pi, clockwise=True)
    schedule = PanSchedule(0.0, math.radians(60.0), period, 0.0)
    driver = PtzDriver(lambda: AxisCamera(model, cal.counts_per_degree), cal, frame, lambda level, msg: None)
    driver.set_schedule(schedule)
    return driver, model, frame, schedule


def run(speed: float, distance: float, cue_time: float, noise: float, seed: int,
        period: float = 40.0, cue_start: float = 2.0, rays: str = "none", fused_time: float = 3.0,
        ray_time: float = 5.0) -> tuple[float, float, float, float]:
    """(central-third fraction, worst |drone - pan| [deg] during the cue, seconds back to psi(t), RMS [deg]
    over the 10 s from then)."""
    rng = np.random.default_rng(seed)
    clock = Clock()
    driver, model, frame, schedule = swept_driver(clock, period)
    driver.cue = Cue("cam", CueConfig(mode=ON_CONFIRM, max_time=cue_time))
    driver.cue.set_mount((0.0, 0.0, 4.0))
    start_bearing = math.radians(20.0)
    p0 = np.array([distance * math.cos(start_bearing), distance * math.sin(start_bearing), 12.0])
    v = speed * np.array([-math.sin(start_bearing), math.cos(start_bearing), 0.0])
    off, rejoin = [], Rejoin(held=HELD)
    end = cue_start + cue_time
    for k in range(int((end + period + 10.0) * RATE)):
        t = clock.t = k / RATE
        position = p0 + v * (t - cue_start)
        if k % 2 == 0 and cue_start <= t < end:
            ray_at = (t - cue_start) % (fused_time + ray_time) >= fused_time
            track = offered(position, v, t, rays, ray_at, noise, rng)
            if track is not None:
                driver.cue.offer(track, t)
        driver.tick(t)
        pan = frame.to_map(model.pan_degrees())
        if cue_start + 0.5 <= t < end:
            off.append(abs(wrap_angle(math.atan2(position[1], position[0]) - pan)))
        elif t >= end:
            rejoin.add(t, abs(wrap_angle(pan - float(schedule.angle(t)))))
            if t >= rejoin.back_at + 10.0:
                break
    off = np.array(off)
    return float(np.mean(off <= HFOV / 6)), math.degrees(float(off.max())), rejoin.back_at - end, rejoin.rms_degrees()


def as_cue_track(state: TrackState) -> CueTrack:
    """A published track as the driver reads it (segame_ptz.cue.cue_track_from_msg without the message)."""
    if state.kind == FUSED:
        return CueTrack(state.track_id, state.t, state.position, state.velocity, state.confirmed, state.cue_camera)
    ray = state.ray
    return CueTrack(state.track_id, state.last_update, np.zeros(3), np.zeros(3), state.confirmed, state.cue_camera,
                    CueRay(ray.origin, ray.bearing, ray.elevation))


def sighted(origin: np.ndarray, pan: float, position: np.ndarray, t: float, camera: str,
            rng: np.random.Generator) -> Sighting | None:
    """The drone as `camera` at `origin` panned to `pan` [rad, map] reports it at `t`, or None when out of view."""
    d = position - origin
    bearing, elevation = math.atan2(d[1], d[0]), math.atan2(d[2], math.hypot(d[0], d[1]))
    if abs(wrap_angle(bearing - pan)) > HFOV / 2 or abs(elevation) > VFOV / 2:
        return None
    sb, se = detector_sigmas()
    return Sighting(t, camera, "bench", wrap_angle(bearing + sb * rng.normal()), elevation + se * rng.normal(), sb,
                    se, 1)


def run_chain(speed: float, distance: float, fps: float, coast_frames: int, p_detect: float, latency: float,
              seed: int, seconds: float = 60.0, period: float = 40.0) -> tuple[float, list[tuple[float, str]]]:
    """(central-third fraction over every cue's time, [(duration [s], why it ended)] per cue) with the tracker in
    the loop (`--chain`)."""
    rng = np.random.default_rng(seed)
    clock = Clock()
    driver, model, frame, schedule = swept_driver(clock, period)
    mounts = {"cam": np.array([0.0, 0.0, 4.0]), "other": OTHER_MOUNT}
    driver.cue = Cue("cam", CueConfig(mode=ON_CONFIRM))
    driver.cue.set_mount(mounts["cam"])
    tracker = FusedTracker(TrackerConfig(coast_frames=coast_frames))
    tracker.set_plan("bench", mounts, {c: HFOV for c in mounts})
    start_bearing = math.radians(20.0)
    height = 4.0 + distance * math.tan(VFOV / 4)  # inside the vertical view (half way up its upper half)
    p0 = np.array([distance * math.cos(start_bearing), distance * math.sin(start_bearing), height])
    v = speed * np.array([-math.sin(start_bearing), math.cos(start_bearing), 0.0])
    other_heading = math.atan2(p0[1] - OTHER_MOUNT[1], p0[0] - OTHER_MOUNT[0])
    next_frame = {"cam": 0.0, "other": 0.37 / fps}
    queue: list[tuple[float, Sighting]] = []
    inside, cues, started = [], [], None
    for k in range(int(seconds * RATE)):
        t = clock.t = k / RATE
        position = p0 + v * t
        pan = frame.to_map(model.pan_degrees())
        for camera, heading in (("cam", pan), ("other", other_heading)):
            if t >= next_frame[camera]:
                next_frame[camera] += 1.0 / fps
                s = sighted(mounts[camera], heading, position, t, camera, rng)
                if s is not None and rng.random() < p_detect:
                    queue.append((t + latency, s))
        if k % 2 == 0:
            for _, s in [q for q in queue if q[0] <= t]:
                tracker.add(s, t)
            queue = [q for q in queue if q[0] > t]
            tracker.advance(t)
            states, ended = tracker.snapshot(t)
            for state in states:
                driver.cue.offer(as_cue_track(state), t)
            for track_id in ended:
                driver.cue.track_ended(track_id, t, period)
        driver.tick(t)
        if driver.cue.active is not None:
            started = t if started is None else started
            inside.append(abs(wrap_angle(math.atan2(position[1], position[0]) - pan)) <= HFOV / 6)
        elif started is not None:
            cues.append((t - started, driver.cue.last_end))
            started = None
    if started is not None:
        cues.append((seconds - started, "the flight's end"))
    return (float(np.mean(inside)) if inside else math.nan), cues


LIVE_MOUNTS = {"cam_west": np.array([-3.0, 0.0, 2.0]), "cam_east": np.array([3.0, 0.0, 2.0])}  # --live
LIVE_CENTRE = np.array([0.0, -math.sqrt(3.8 ** 2 - 9.0), 2.0])  # [m] 3.8 m from both, at their height


def live_drone(t: float, args: argparse.Namespace) -> np.ndarray:
    """`--live`: the drone on the live bench's circle (`--radius`, `--circle-period`) about LIVE_CENTRE, or with
    `--crossing` crossing it west to east at `--crossing` m/s (through the centre at t = `--seconds` / 2)."""
    if args.crossing:
        return LIVE_CENTRE + np.array([args.crossing * (t - 0.5 * args.seconds), 0.0, 0.0])
    a = 2.0 * math.pi * t / args.circle_period
    return LIVE_CENTRE + args.radius * np.array([math.cos(a), math.sin(a), 0.0])


def live_driver(clock: Clock, camera: str, args: argparse.Namespace) -> tuple[PtzDriver, PanModel, MountFrame]:
    """One camera of the live bench's site: a fake RLC-823A's axis sweeping +-10 deg at 2 deg/s (20 s period)
    about the circle's centre, its driver cueing (`cue_mode: on_confirm`, shipped cue settings)."""
    cal = reolink_default(camera)
    model = PanModel(PanModelConfig(counts_per_degree=cal.counts_per_degree, start_pan=180.0), clock=clock)
    d = LIVE_CENTRE - LIVE_MOUNTS[camera]
    psi0 = math.atan2(d[1], d[0])
    frame = MountFrame(home_heading=wrap_angle(psi0 + math.pi), clockwise=True)
    driver = PtzDriver(lambda: AxisCamera(model, cal.counts_per_degree), cal, frame, lambda level, msg: None)
    driver.set_schedule(PanSchedule(psi0, math.radians(10.0), 20.0, 0.37 * 20.0 * (camera == "cam_east")))
    starts = {k: v for k, v in (("start_wait", args.start_wait), ("start_within", args.start_within)) if v is not None}
    driver.cue = Cue(camera, CueConfig(mode=ON_CONFIRM, **starts))
    driver.cue.set_mount(LIVE_MOUNTS[camera])
    return driver, model, frame


class LiveScore:
    """Per camera, every sim frame of its cues: the drone's true bearing, the bearing the cue follows, the pan, the
    time since the cue started; each cue's wait for the axis before it started (`cue_start_wait`)."""

    def __init__(self) -> None:
        self.frames: dict[str, list[tuple[float, float, float]]] = {c: [] for c in LIVE_MOUNTS}
        self.cues: dict[str, list[tuple[float, float, str]]] = {c: [] for c in LIVE_MOUNTS}
        self.both = 0.0  # [s] both cameras cueing one track at once
        self.waits: list[float] = []  # [s]

    def lines(self, half: float) -> list[str]:
        out, inside, total = [], 0, 0
        for camera, frames in self.frames.items():
            if not frames:
                out.append(f"  {camera}: no cue")
                continue
            f = np.array(frames)
            off, behind = np.abs(wrap_angle(f[:, 0] - f[:, 2])), np.abs(wrap_angle(f[:, 1] - f[:, 2]))
            ref_off = np.abs(wrap_angle(f[:, 0] - f[:, 1]))
            outside = off > half
            early = outside & (f[:, 3] < EARLY)
            inside, total = inside + int(np.sum(~outside)), total + len(f)
            cues = ", ".join(f"{b - a:.1f} s ({why})" for a, b, why in self.cues[camera])
            out.append(f"  {camera}: cues {cues}; {np.sum(~outside)} of {len(f)} frames in the central third; "
                       f"outside it: the camera off the cue's bearing by more than +-{math.degrees(half):.1f} deg in "
                       f"{np.sum(outside & (behind > half))}, the cue's bearing off the drone in "
                       f"{np.sum(outside & (ref_off > half))}; median |pan - cue| {math.degrees(np.median(behind)):.1f}"
                       f" deg, |cue - drone| {math.degrees(np.median(ref_off)):.1f} deg; {np.sum(early)} outside it "
                       f"in the cues' first {EARLY:g} s")
        out.append(f"  all cues: {inside} of {total} frames in the central third, "
                   f"{100 * inside / max(total, 1):.1f} %; both cameras cueing one track {self.both:.1f} s; "
                   f"waits before the cues' starts " + (", ".join(f"{w:.1f}" for w in self.waits) or "none") + " s")
        return out


def live_sightings(t: float, drone: np.ndarray, pans: dict, args: argparse.Namespace, state: dict,
                   rng: np.random.Generator) -> None:
    """Each camera's detector judging `--fps` frames a second: the drone in its true view reported with
    probability `--p-detect` at the detector's sigmas, `--latency` s after capture (into state["queue"])."""
    for camera, origin in LIVE_MOUNTS.items():
        if t < state["next_frame"][camera]:
            continue
        state["next_frame"][camera] += 1.0 / args.fps
        s = sighted(origin, pans[camera], drone, t, camera, rng)
        if s is not None and rng.random() < args.p_detect:
            state["queue"].append((t + args.latency, s))


def run_live(args: argparse.Namespace, seed: int) -> LiveScore:
    """`--live`: the live bench's two cameras, both driven and cueing, the tracker in the loop (tracker.yaml)."""
    rng, clock = np.random.default_rng(seed), Clock()
    drivers = {c: live_driver(clock, c, args) for c in LIVE_MOUNTS}
    tracker = FusedTracker(shipped_tracker_config())
    tracker.set_plan("bench", LIVE_MOUNTS, {c: HFOV for c in LIVE_MOUNTS})
    state = {"next_frame": {"cam_west": 0.0, "cam_east": 0.37 / args.fps}, "queue": []}
    score, started = LiveScore(), {c: None for c in LIVE_MOUNTS}
    for k in range(int(args.seconds * RATE)):
        t = clock.t = k / RATE
        drone = live_drone(t, args)
        pans = {c: frame.to_map(model.pan_degrees()) for c, (_, model, frame) in drivers.items()}
        live_sightings(t, drone, pans, args, state, rng)
        if k % 2 == 0:
            publish_tracks(tracker, state, t, [d.cue for d, _, _ in drivers.values()])
        for camera, (driver, model, frame) in drivers.items():
            driver.tick(t)
            cue = driver.cue
            if cue.active is not None:
                if started[camera] is None:
                    started[camera] = t
                    score.waits.append(cue.started - cue.pending_since)
                if k % 2 == 0:  # the sim's frames: 10 a second
                    d = drone - LIVE_MOUNTS[camera]
                    score.frames[camera].append((math.atan2(d[1], d[0]), float(bearing(cue.active, cue.mount, t)),
                                                 frame.to_map(model.pan_degrees()), t - cue.started))
            elif started[camera] is not None:
                score.cues[camera].append((started[camera], t, cue.last_end))
                started[camera] = None
        active = [d.cue.active.track_id for d, _, _ in drivers.values() if d.cue.active is not None]
        score.both += (len(active) == 2 and active[0] == active[1]) / RATE
    for camera, s0 in started.items():
        if s0 is not None:
            score.cues[camera].append((s0, args.seconds, "the flight's end"))
    return score


def publish_tracks(tracker: FusedTracker, state: dict, t: float, cues: list[Cue]) -> None:
    """The tracker node's 10 Hz tick: the sightings that have arrived filtered, every track offered to each cue."""
    for _, s in [q for q in state["queue"] if q[0] <= t]:
        tracker.add(s, t)
    state["queue"] = [q for q in state["queue"] if q[0] > t]
    tracker.advance(t)
    states, ended = tracker.snapshot(t)
    for cue in cues:
        for track_state in states:
            cue.offer(as_cue_track(track_state), t)
        for track_id in ended:
            cue.track_ended(track_id, t, 20.0)


def shipped_tracker_config() -> TrackerConfig:
    """segame_tracker/config/tracker.yaml's settings (the node's, on the live bench)."""
    path = Path(__file__).resolve().parents[2] / "ros2_ws/src/segame_tracker/config/tracker.yaml"
    params = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
    names = {f.name for f in dataclasses.fields(TrackerConfig)}
    return TrackerConfig(**{k: v for k, v in params.items() if k in names})


def main_live(args: argparse.Namespace) -> None:
    half = math.atan(math.tan(0.5 * HFOV) / 3.0)
    what = f"crossing at {args.crossing:g} m/s" if args.crossing else \
        f"on a {args.radius:g} m circle of {args.circle_period:g} s"
    print(f"live bench's geometry: two cameras 6 m apart, the drone 3.8 m from both {what}; view "
          f"{math.degrees(HFOV):.0f} deg; detectors {args.fps:g} frames/s, p_detect {args.p_detect:g}, sightings "
          f"{args.latency:g} s after capture; {args.seconds:g} s")
    for seed in range(args.seeds):
        print(f"seed {seed}:")
        for line in run_live(args, seed).lines(half):
            print(line, flush=True)


def main_chain(args: argparse.Namespace) -> None:
    distance = 15.0 if args.near else 25.0
    print(f"tracker in the loop: drone {distance:.0f} m out, both cameras judging {args.fps:g} frames/s, p_detect "
          f"{args.p_detect:g}, sightings {args.latency:g} s after capture, view {math.degrees(HFOV):.0f} deg")
    for coast in args.coast_frames:
        for speed in args.speeds:
            shares, cues = [], []
            for seed in range(args.seeds):
                share, these = run_chain(speed, distance, args.fps, coast, args.p_detect, args.latency, seed)
                if these:
                    shares.append((share, sum(d for d, _ in these)))
                cues += these
            total = sum(w for _, w in shares)
            share = sum(s * w for s, w in shares) / total if total else math.nan
            ends: dict[str, int] = {}
            for _, why in cues:
                ends[why] = ends.get(why, 0) + 1
            print(f"coast_frames {coast}, {speed:.1f} m/s: {len(cues)} cues over {args.seeds} flights, {total:.1f} s "
                  f"cued, {100 * share:.1f}% of it in the central third; mean cue {total / max(len(cues), 1):.1f} s; "
                  f"ended: " + "; ".join(f"{n} x {why}" for why, n in sorted(ends.items())), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cue-time", type=float, default=15.0)
    ap.add_argument("--noise", type=float, default=0.3)
    ap.add_argument("--near", action="store_true", help="the drone crosses 15 m out instead of 25 m")
    ap.add_argument("--speeds", type=float, nargs="+", default=[1.0, 2.0, 2.5], help="[m/s] the drone's speeds")
    ap.add_argument("--rays", choices=("none", "own", "other", "drop"), default="none",
                    help="the track a ray for --ray-time s after every --fused-time s: whose ray, or none offered")
    ap.add_argument("--fused-time", type=float, default=3.0, help="[s]")
    ap.add_argument("--ray-time", type=float, default=5.0, help="[s]")
    ap.add_argument("--chain", action="store_true", help="the tracker in the loop (the docstring's --chain)")
    ap.add_argument("--fps", type=float, default=1.25, help="[Hz] --chain: frames each detector judges a second")
    ap.add_argument("--p-detect", type=float, default=0.8, help="--chain: a frame with the drone in view reports it")
    ap.add_argument("--latency", type=float, default=0.5, help="[s] --chain: sightings come this long after capture")
    ap.add_argument("--coast-frames", type=int, nargs="+", default=[1, 6], help="--chain: the tracker's coast_frames")
    ap.add_argument("--seeds", type=int, default=5, help="--chain: flights per speed and coast_frames")
    ap.add_argument("--hfov", type=float, default=None, help="[deg] the cameras' horizontal view (87; --live 30)")
    ap.add_argument("--live", action="store_true", help="the live bench's geometry, both cameras cueing (--chain's "
                    "tracker; --fps, --p-detect, --latency, --seeds)")
    ap.add_argument("--seconds", type=float, default=100.0, help="[s] --live: the flight")
    ap.add_argument("--radius", type=float, default=0.6, help="[m] --live: the drone's circle")
    ap.add_argument("--circle-period", type=float, default=16.0, help="[s] --live")
    ap.add_argument("--crossing", type=float, default=0.0, help="[m/s] --live: a straight crossing instead")
    ap.add_argument("--start-wait", type=float, default=None, help="[s] --live: the drivers' cue_start_wait")
    ap.add_argument("--start-within", type=float, default=None, help="[deg] --live: the drivers' cue_start_within")
    args = ap.parse_args()
    global HFOV, VFOV
    hfov = args.hfov if args.hfov is not None else 30.0 if args.live else 87.0
    HFOV, VFOV = math.radians(hfov), math.radians(hfov) * 9 / 16
    t0 = time.process_time()
    if args.live:
        main_live(args)
        print(f"CPU {time.process_time() - t0:.1f} s")
        return
    if args.chain:
        main_chain(args)
        print(f"CPU {time.process_time() - t0:.1f} s")
        return
    distance = 15.0 if args.near else 25.0
    print(f"drone {distance:.0f} m out, cue {args.cue_time:.0f} s, track noise {args.noise} m, m/s; sweep period 40 s"
          + (f"; a ray ({args.rays}) {args.ray_time:g} s after every {args.fused_time:g} s of 3-D track"
             if args.rays != "none" else ""))
    print(f"{'speed':>6} {'central third':>14} {'worst off':>10} {'back after':>11} {'RMS then':>9}")
    for speed in args.speeds:
        central, worst, back, rms = run(speed, distance, args.cue_time, args.noise, seed=int(10 * speed),
                                        rays=args.rays, fused_time=args.fused_time, ray_time=args.ray_time)
        print(f"{speed:4.1f} m/s {100 * central:12.1f}% {worst:8.1f} deg {back:9.1f} s {rms:7.2f} deg")
    print(f"CPU {time.process_time() - t0:.1f} s")


if __name__ == "__main__":
    main()
