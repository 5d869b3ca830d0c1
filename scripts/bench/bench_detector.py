#!/usr/bin/env python3
"""Detector benchmark on rendered scenes (segame_sim's renderer, H.264 through libx264 and back).

Encounters: drone passes through a sweeping camera's view at seeded ranges, altitudes, bearings and
pan rates; scored per frame against the renderer's truth. Clutter: the same scenes without a drone,
every reported track a false track. Throughput: the detector alone on pre-rendered frames.

  python scripts/bench/bench_detector.py [--passes 12] [--first-pass 0] [--clutter-minutes 5] [--clutter-first 0]
                                   [--figure recall.png] [--record DIR] [--tracker key=value,...] [--model FILE|none]
                                   [--quick]

The detector is the one the node runs: the shipped clutter model scores the tracks (--model FILE another model file,
--model none the hand-set cues).

--record DIR keeps each clip's frames as the tracker sees them (time, pan, proposals, truth) in DIR and reads
them back on later runs, so that tracker settings (--tracker, fields of tracks.TrackerConfig) are compared
on the same clips in seconds instead of rendering them again. A recording belongs to the renderer and the
proposal stage that made it: empty DIR after changing either.

Matching: a sighting is the drone's when its centroid is within max(3 px, the drone's span) of the
drone's projection. Frame recall counts frames where the drone is in view and spans >= 4 px. An
encounter is a run of >= 1 s of such frames; it is detected if any of its frames is, and its first
sighting delay is from the run's start. A pass through the view (in view from entering until leaving)
that holds an encounter is detected by any sighting while in view, its delay from entering the view
(issue 14's "first sighting within 3 s of entering view"). The pan fed to the detector is the camera's
true pan.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import pickle
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from segame_detector.background import Proposal
from segame_detector.clutter_model import ClutterModel, chosen_clutter_model
from segame_detector.detector import Detector, DetectorConfig
from segame_detector.intrinsics import CameraGeometry
from segame_detector.synthetic import PanoramaClip
from segame_detector.synthetic import frames as synthetic_frames
from segame_detector.tracks import BLOB_RIM, TrackerConfig
from segame_sim.render.clips import ClipSpec, PassSpec, render_clip
from segame_sim.render.frame import FrameTruth
from segame_sim.world.objects import Prism

MIN_SPAN = 4.0  # [px]
SIGHTING_WITHIN = 3.0  # [s] issue 14: a first sighting within this long of entering the view


def site() -> tuple[list[Prism], tuple[float, float, float, float]]:
    rng = np.random.default_rng(11)
    buildings = []
    for cx, cy in ((30, 20), (62, 18), (25, 58), (55, 48), (82, 54), (50, 82), (15, 85), (88, 88)):
        r, n = rng.uniform(5, 9), int(rng.integers(4, 7))
        a = np.sort(rng.uniform(0, 2 * math.pi, n))
        buildings.append(Prism(np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)]), rng.uniform(6, 18)))
    return buildings, (0.0, 100.0, 0.0, 100.0)


def geometry(spec: ClipSpec) -> CameraGeometry:
    return CameraGeometry(spec.width, spec.height, 0.5 * spec.width / math.tan(0.5 * spec.hfov),
                          0.5 * (spec.width - 1), 0.5 * (spec.height - 1), spec.tilt)


QUICK = {"on": False}  # --quick: every clip 4 s at 320x180, so the smoke test runs each part in seconds


# The drone's flight in an encounter pass: "line" straight at 0.4-1 m/s (every figure before the others), "slow"
# straight at 0.02-0.3 m/s, "hover" still, "turning" circling at 0.3-2.5 m/s on a radius of 1-6 m
MOTIONS = ("line", "slow", "hover", "turning")


def with_motion(drone: PassSpec, motion: str, rng: np.random.Generator) -> PassSpec:
    """The pass with its speed (and turn) redrawn for `motion`, through the same point at the same time."""
    if motion == "line":
        return drone
    speed, turn = 0.0, 0.0
    if motion == "slow":
        speed = float(math.exp(rng.uniform(math.log(0.02), math.log(0.3))))
    elif motion == "turning":
        speed = float(math.exp(rng.uniform(math.log(0.3), math.log(2.5))))
        turn = speed / float(rng.uniform(1.0, 6.0)) * float(rng.choice([-1, 1]))
    elif motion != "hover":
        raise ValueError(f"motion: {motion!r} is none of {', '.join(MOTIONS)}")
    return PassSpec(**{**drone.__dict__, "speed": speed, "turn_rate": turn})


def encounter_spec(i: int, width: int, height: int, motion: str = "line") -> ClipSpec:
    if QUICK["on"]:
        width, height = 320, 180
    rng = np.random.default_rng([i, 404])
    psi0 = math.radians(90.0)
    drone = PassSpec(bearing=psi0 + rng.uniform(-0.4, 0.4), range=float(rng.uniform(6.0, 40.0)),
                     altitude=float(rng.uniform(1.5, 9.0)), speed=float(rng.uniform(0.4, 1.0)),
                     crossing=float(rng.choice([1, -1]) * rng.uniform(0.8, 2.3)), t_mid=2.0 if QUICK["on"] else 15.0)
    drone = with_motion(drone, motion, np.random.default_rng([i, 405]))
    return ClipSpec(width=width, height=height, duration=4.0 if QUICK["on"] else 30.0, mount=(50.0, 0.5, 4.0),
                    psi0=psi0,
                    half_sweep=math.radians(float(rng.uniform(25, 45))),
                    pan_rate=math.radians(float(rng.uniform(1.5, 8.0))),
                    sweep_phase=float(rng.uniform(0, 10)), seed=100 + i, drone=drone)


@dataclass
class Tally:
    frames: int = 0
    eligible: int = 0
    hits: int = 0
    encounters: int = 0
    detected: int = 0
    delays: list = field(default_factory=list)
    bearing_errors: list = field(default_factory=list)
    false_tracks: int = 0
    seconds: float = 0.0
    per_frame: list = field(default_factory=list)  # (span px, range m, hit)
    views: int = 0  # passes through the view with an encounter in them
    # per view detected: (pass, first sighting after entering the view [s], after the drone first spans MIN_SPAN
    # in it [s], 0 when it was seen before)
    view_firsts: list = field(default_factory=list)
    unreported: Counter = field(default_factory=Counter)  # frames at >= MIN_SPAN without a sighting, by reason
    span_ratios: list = field(default_factory=list)  # the drone's blob span / its rotor-to-rotor span, >= MIN_SPAN
    centroid_errors: list = field(default_factory=list)  # (du, dv [px], span [px]) of each sighting on the drone


@dataclass
class ViewPass:
    """One pass of the drone through the camera's view (in view from `start` until it leaves or the clip ends):
    it counts when it holds an encounter (>= 1 s of frames at >= 4 px) and is detected by any sighting of the
    drone while in view, whatever its span then."""

    pass_index: int
    start: float  # [s]
    run: int = 0  # [frames] at >= MIN_SPAN, up to now
    longest: int = 0
    first_hit: float | None = None  # [s]
    resolved: float | None = None  # [s] when the drone first spans MIN_SPAN in this view

    def frame(self, t: float, eligible: bool, hit: bool) -> None:
        self.run = self.run + 1 if eligible else 0
        if eligible and self.resolved is None:
            self.resolved = t
        self.longest = max(self.longest, self.run)
        if hit and self.first_hit is None:
            self.first_hit = t

    def close(self, tally: Tally, fps: float) -> None:
        if self.longest >= fps:
            tally.views += 1
            if self.first_hit is not None:
                tally.view_firsts.append((self.pass_index, self.first_hit - self.start,
                                          max(self.first_hit - self.resolved, 0.0)))


@dataclass(frozen=True)
class TrackerInput:
    """One frame as the tracking stage sees it, with its truth."""

    time: float  # [s]
    yaw: float  # [rad] the camera's true pan
    proposals: list[Proposal]
    truth: FrameTruth | None
    drone: np.ndarray | None  # [m] the drone's position, map frame


@dataclass(frozen=True)
class Bench:
    buildings: list
    area: tuple
    tracker: TrackerConfig = TrackerConfig()
    record: Path | None = None
    model: ClutterModel | None = None  # the tracks' clutter test (clutter_model.chosen_clutter_model)

    def frames(self, name: str, spec: ClipSpec) -> Iterator[TrackerInput]:
        """The clip rendered and put through the proposal stage, or read back from its recording."""
        path = self.record / f"{name}.pkl" if self.record is not None else None
        if path is not None and path.exists():
            with path.open("rb") as f:
                yield from (TrackerInput(*fields) for fields in pickle.load(f))
            return
        stage = Detector(geometry(spec))
        kept = []
        for f in render_clip(spec, self.buildings, self.area):
            frame = TrackerInput(f.time, f.yaw, stage.propose(f.image, f.time, f.yaw)[0], f.truth, f.drone)
            kept.append(frame)
            yield frame
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open("wb") as f:  # plain tuples: readable whichever module runs this
                pickle.dump([(k.time, k.yaw, k.proposals, k.truth, k.drone) for k in kept], f)

    def sightings(self, name: str, spec: ClipSpec) -> Iterator[tuple[TrackerInput, list, Detector]]:
        """Each frame with its sightings, and the detector (its tracks as they stand after the frame)."""
        detector = Detector(geometry(spec), DetectorConfig(tracker=self.tracker), self.model)
        for frame in self.frames(name, spec):
            yield frame, detector.track(frame.time, frame.yaw, frame.proposals), detector


def on_drone(u: float, v: float, truth: FrameTruth) -> bool:
    """A sighting or proposal centred within max(3 px, the drone's span) of its projection."""
    return math.hypot(u - truth.u, v - truth.v) <= max(3.0, truth.size)


# the tracker's reason a track seen this frame was not reported, as this bench's table words it
TRACKER_STAGES = {"confirm": "track not confirmed yet (M of N)", "hold": "track not acquired yet (score hold)",
                  "score": "score below its keep level", "shape": "a shape gate (span, aspect, fill)"}

def why_unreported(frame: TrackerInput, detector: Detector) -> str:
    """Which stage kept a frame of the drone in view from a sighting: the first one it did not pass."""
    proposals = [p for p in frame.proposals if on_drone(p.u, p.v, frame.truth)]
    if not proposals:
        return "no proposal of the drone"
    (bearing,), (elevation,) = detector.geometry.bearing_elevation([[proposals[0].u, proposals[0].v]], frame.yaw)
    # the track updated with it this frame: its filtered direction lies within a few pixels of the measurement
    tracks = [t for t in detector.tracker.tracks if t.last_hit == frame.time
              and abs(t.x[0] - bearing) < 3e-3 and abs(t.x[1] - elevation) < 3e-3]
    if not tracks:
        return "its proposal in no track"
    return TRACKER_STAGES[detector.tracker.unreported_reason(tracks[0]) or "shape"]


def run_encounter(bench: Bench, i: int, tally: Tally) -> None:
    spec = encounter_spec(i, 1280, 720)
    run_start, run_hit, run_frames = None, False, 0
    view: ViewPass | None = None
    true_tracks, all_tracks = set(), set()
    for f, sightings, detector in bench.sightings(f"pass_{i}", spec):
        tally.frames += 1
        truth = f.truth
        hit = False
        for s in sightings:
            all_tracks.add(s.track_id)
            if truth.status == "in_view" and on_drone(s.u, s.v, truth):
                hit = True
                true_tracks.add(s.track_id)
                tally.centroid_errors.append((s.u - truth.u, s.v - truth.v, truth.size))
                d = f.drone - np.asarray(spec.mount)
                tally.bearing_errors.append((s.bearing - math.atan2(d[1], d[0]) + math.pi) % (2 * math.pi) - math.pi)
        eligible = truth.status == "in_view" and truth.size >= MIN_SPAN
        if truth.status == "in_view":
            tally.per_frame.append((truth.size, truth.range, hit))
            view = view or ViewPass(i, f.time)
            view.frame(f.time, eligible, hit)
        elif view is not None:
            view.close(tally, spec.fps)
            view = None
        if eligible:
            tally.eligible += 1
            tally.hits += hit
            if not hit:
                tally.unreported[why_unreported(f, detector)] += 1
            tally.span_ratios += [(math.sqrt(p.area) - BLOB_RIM) / truth.size for p in f.proposals
                                  if on_drone(p.u, p.v, truth)][:1]
            if run_start is None:
                run_start, run_hit, run_frames = f.time, False, 0
            run_frames += 1
            if hit and not run_hit:
                run_hit = True
                tally.delays.append(f.time - run_start)
        elif run_start is not None:
            _close_run(tally, run_frames, run_hit, spec.fps)
            run_start = None
    if run_start is not None:
        _close_run(tally, run_frames, run_hit, spec.fps)
    if view is not None:
        view.close(tally, spec.fps)
    tally.false_tracks += len(all_tracks - true_tracks)
    tally.seconds += spec.duration


def _close_run(tally: Tally, frames: int, hit: bool, fps: float) -> None:
    if frames >= fps:  # at least 1 s
        tally.encounters += 1
        tally.detected += hit
    elif hit:
        tally.delays.pop()


def run_clutter(bench: Bench, k: int, tally: Tally) -> None:
    spec = encounter_spec(1000 + k, 1280, 720)
    spec = ClipSpec(**{**spec.__dict__, "drone": None, "duration": spec.duration if QUICK["on"] else 60.0})
    tracks = set()
    for _, sightings, _ in bench.sightings(f"clutter_{k}", spec):
        tracks.update(s.track_id for s in sightings)
        tally.frames += 1
    tally.false_tracks += len(tracks)
    tally.seconds += spec.duration


def throughput(width: int, height: int, frames: int, bench: Bench, pass_index: int = 0) -> tuple[float, float]:
    spec = encounter_spec(pass_index, width, height)
    clip = list(render_clip(ClipSpec(**{**spec.__dict__, "duration": frames / spec.fps}), bench.buildings, bench.area))
    detector = Detector(geometry(spec), DetectorConfig(tracker=bench.tracker), bench.model)
    times = []
    for f in clip:
        t0 = time.perf_counter()
        detector.process(f.image, f.time, f.yaw)
        times.append(time.perf_counter() - t0)
    times = np.array(times[5:])
    return 1.0 / float(np.mean(times)), float(np.percentile(times, 99))


def flood_cost(width: int, height: int, seconds: float, bench: Bench) -> None:
    """CPU per frame (process time, this process's every thread) on panorama clips built to flood the detector:
    the wrong-signed pan log with a vibrating mount, and an RLC-823A-class barrel lens panned at 8 deg/s with the
    mount vibrating."""
    clips = {"wrong-sign pan, 0.03 deg vibration": PanoramaClip(width=width, height=height, log_sign=-1.0,
                                                                vibration=math.radians(0.03), duration=seconds),
             "lens k1 -0.05, 8 deg/s, 0.02 deg vibration": PanoramaClip(
                 width=width, height=height, pan_rate=math.radians(8.0), vibration=math.radians(0.02),
                 distortion=(-0.05, 0.0, 0.0, 0.0, 0.0), duration=seconds)}
    for name, clip in clips.items():
        detector = Detector(CameraGeometry(width, height, clip.focal, 0.5 * (width - 1), 0.5 * (height - 1), 0.0,
                                           clip.distortion), DetectorConfig(tracker=bench.tracker), bench.model)
        cpu, blobs, dropped = [], [], 0
        for f in synthetic_frames(clip):
            t0 = time.process_time()
            result = detector.process(f.image, f.time, clip.logged_yaw(f.time))
            cpu.append(time.process_time() - t0)
            blobs.append(result.work.blobs)
            dropped += result.work.blobs_dropped + result.track_work.measurements_dropped
        ms = 1000 * np.array(cpu[1:])
        print(f"flood {width}x{height}, {name}: CPU per frame {np.median(ms):.0f} ms median, "
              f"{np.percentile(ms, 99):.0f} ms p99, {ms.max():.0f} ms max over {len(ms)} frames; blobs per frame "
              f"{np.median(blobs):.0f} median, {max(blobs)} max; {dropped} blobs and proposals dropped by the budgets")


def figure(path: str, per_frame: list) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = np.array(per_frame, dtype=float)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, col, edges, label in ((axes[0], 0, [1, 2, 3, 4, 6, 8, 12, 20], "drone span [px]"),
                                  (axes[1], 1, [5, 10, 15, 20, 30, 40, 60], "range [m]")):
        centres, recall = [], []
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            sel = (data[:, col] >= lo) & (data[:, col] < hi)
            if sel.sum() >= 10:
                centres.append(0.5 * (lo + hi))
                recall.append(data[sel, 2].mean())
        ax.plot(centres, recall, "o-")
        ax.set_xlabel(label)
        ax.set_ylabel("frame recall")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    fig.suptitle("Detector frame recall, 1280x720 H.264, panning 1.5-8 deg/s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def tracker_settings(text: str) -> TrackerConfig:
    """key=value,... over TrackerConfig's defaults (ints stay ints)."""
    fields = {f.name: f.type for f in dataclasses.fields(TrackerConfig)}
    values = {}
    for item in filter(None, text.split(",")):
        key, _, value = item.partition("=")
        if key not in fields:
            raise SystemExit(f"--tracker: {key!r} is not a field of TrackerConfig ({', '.join(fields)})")
        values[key] = int(value) if fields[key] in ("int", int) else float(value)
    return TrackerConfig(**values)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--passes", type=int, default=12)
    ap.add_argument("--first-pass", type=int, default=0, help="encounter passes are first..first+passes-1")
    ap.add_argument("--clutter-minutes", type=float, default=5.0)
    ap.add_argument("--clutter-first", type=int, default=0, help="first clutter clip (seed 1000 + this)")
    ap.add_argument("--throughput-frames", type=int, default=60, help="0: no throughput part")
    ap.add_argument("--throughput-pass", type=int, default=0, help="the encounter pass whose first frames are timed")
    ap.add_argument("--figure", default="")
    ap.add_argument("--record", default="", help="keep and reuse each clip's tracker input in this folder")
    ap.add_argument("--tracker", default="", help="tracker settings, key=value,... (tracks.TrackerConfig)")
    ap.add_argument("--model", default="", help="clutter model file ('' the shipped one, the node's default; none: "
                    "the hand-set cues)")
    ap.add_argument("--cpu", type=int, default=0, help="pin to this core (-1: no pinning)")
    ap.add_argument("--flood-seconds", type=float, default=0.0, help="CPU per frame on clips built to flood it")
    ap.add_argument("--quick", action="store_true", help="clips of 4 s at 320x180 (the smoke test's run)")
    args = ap.parse_args()
    QUICK["on"] = args.quick
    if args.cpu >= 0:
        os.sched_setaffinity(0, {args.cpu})
    buildings, area = site()
    bench = Bench(buildings, area, tracker_settings(args.tracker), Path(args.record) if args.record else None,
                  chosen_clutter_model(args.model))
    sizes = ((320, 180),) if args.quick else ((640, 360), (1280, 720), (1920, 1080))
    for width, height in sizes if args.throughput_frames > 0 else ():
        fps, p99 = throughput(width, height, args.throughput_frames, bench, args.throughput_pass)
        print(f"throughput {width}x{height}: {fps:.1f} fps (p99 {1000 * p99:.1f} ms per frame)")
    if args.flood_seconds > 0:
        flood_cost(1280, 720, args.flood_seconds, bench)
    if args.passes > 0:
        encounters(bench, range(args.first_pass, args.first_pass + args.passes), args.figure)
    clutter = Tally()
    k = args.clutter_first
    while clutter.seconds < 60.0 * args.clutter_minutes:
        run_clutter(bench, k, clutter)
        k += 1
    if clutter.seconds:
        rate = clutter.false_tracks / (clutter.seconds / 3600)
        print(f"clutter only (clips {args.clutter_first}-{k - 1}): {clutter.false_tracks} false tracks in "
              f"{clutter.seconds / 60:.1f} min = {rate:.1f} per hour per camera")


def report_views(tally: Tally) -> None:
    """The passes through the view: how many were detected, how soon, and which came over SIGHTING_WITHIN."""
    _, delays, resolved_delays = np.array(tally.view_firsts).T
    detected = len(tally.view_firsts)
    print(f"passes through the view holding an encounter: {detected}/{tally.views} detected while in view; first "
          f"sighting after entering the view {np.median(delays):.2f} s median, {np.max(delays):.2f} s max; after it "
          f"first spans {MIN_SPAN:.0f} px there {np.median(resolved_delays):.2f} s median, "
          f"{np.max(resolved_delays):.2f} s max")
    slow = [(k, delay, resolved) for k, delay, resolved in tally.view_firsts if delay > SIGHTING_WITHIN]
    named = ", ".join(f"pass {k} {delay:.2f} s ({resolved:.2f} s after {MIN_SPAN:.0f} px)"
                      for k, delay, resolved in slow)
    print(f"first sighting over {SIGHTING_WITHIN:.0f} s after entering the view: {len(slow)} of the {detected} views "
          f"detected ({tally.views - detected} not detected at all)" + (f": {named}" if named else ""))


def report_centroids(tally: Tally) -> None:
    """The reported centroid (u, v) against the drone's projection, by the drone's span: the 1-sigma a sighting's
    angles carry from the image (segame_detector.detector.DetectorConfig.ray_centroid_sigma)."""
    if not tally.centroid_errors:
        return
    e = np.array(tally.centroid_errors)
    parts = []
    for lo, hi in ((0, 4), (4, 8), (8, 16), (16, math.inf)):
        d = e[(e[:, 2] >= lo) & (e[:, 2] < hi)]
        if len(d):
            rms_u, rms_v = np.sqrt(np.mean(d[:, 0] ** 2)), np.sqrt(np.mean(d[:, 1] ** 2))
            parts.append(f"span {lo:g}-{hi:g} px: u {rms_u:.3f} (mean {np.mean(d[:, 0]):+.3f}), v {rms_v:.3f} (mean "
                         f"{np.mean(d[:, 1]):+.3f}) over {len(d)}")
    print(f"centroid of the sightings on the drone less its projection, RMS [px]: all u "
          f"{np.sqrt(np.mean(e[:, 0] ** 2)):.3f}, v {np.sqrt(np.mean(e[:, 1] ** 2)):.3f} over {len(e)}; "
          + "; ".join(parts))


def encounters(bench: Bench, passes: range, figure_path: str) -> None:
    tally = Tally()
    for i in passes:
        run_encounter(bench, i, tally)
    errors = np.degrees(np.array(tally.bearing_errors))
    delay, latest = (np.median(tally.delays), np.max(tally.delays)) if tally.delays else (math.nan, math.nan)
    rms = np.sqrt(np.mean(errors ** 2)) if len(errors) else math.nan
    print(f"encounters (passes {passes.start}-{passes.stop - 1}): {tally.detected}/{tally.encounters} detected; "
          f"frame recall {tally.hits}/{tally.eligible} = "
          f"{tally.hits / max(tally.eligible, 1):.3f}; first sighting after {delay:.2f} s median, "
          f"{latest:.2f} s max; bearing error RMS {rms:.3f} deg "
          f"({len(errors)} sightings); false tracks in the encounter runs {tally.false_tracks}")
    low, mid, high = np.percentile(tally.span_ratios, [5, 50, 95]) if tally.span_ratios else [math.nan] * 3
    print(f"the drone's blob span (sqrt(area) - {BLOB_RIM} px) over its rotor-to-rotor span, frames at >= "
          f"{MIN_SPAN:.0f} px: {low:.2f} / {mid:.2f} / {high:.2f} (5th / 50th / 95th percentile; "
          f"tracks.TrackerConfig.thinnest_span_ratio)")
    report_centroids(tally)
    print(f"frames at >= {MIN_SPAN:.0f} px without a sighting: " + "; ".join(
        f"{reason} {count}" for reason, count in tally.unreported.most_common()))
    if tally.view_firsts:
        report_views(tally)
    if figure_path:
        figure(figure_path, tally.per_frame)
        print(f"figure: {figure_path}")


if __name__ == "__main__":
    main()
