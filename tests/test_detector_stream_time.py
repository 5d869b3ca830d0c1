"""The detector's core confirms in stream time: the same rendered clip (segame_sim's renderer, through H.264 and
back) judged at its full 15 fps and with two frames of three dropped, as a loaded machine drops them, gives a
confirmed drone track in both, its first sighting in about the same stream time after the drone enters view.
The drone comes into view 2.7 s into the clip (the background learnt by then): counted in frames (12 of 15), the
confirmation at 5 fps came 1.2 s after the full rate's; counted in stream time, 0.2 s.
A reader of one frame in ten (1.5 frames/s, 0.67 s of stream time between the frames judged) still sees the drone,
and nothing else: the background's rates and warm-up are paced in stream time, and it starts over only after a gap
longer than its memory (it started over after 0.5 s before, so such a reader saw nothing).
A frame whose pan cannot be placed (PtzState late or missing) is skipped like one the reader never took: with one
frame in three unplaced the drone is confirmed as at 5 fps (each such frame restarted the background before, and
it never warmed up)."""

import math
from dataclasses import replace

import numpy as np
from segame_detector.detector import Detector
from segame_detector.intrinsics import CameraGeometry
from segame_sim.render.clips import ClipSpec, PassSpec, render_clip
from segame_sim.world.objects import Prism

BUILDINGS = [Prism(np.array([[40.0, 20.0], [52.0, 20.0], [52.0, 30.0], [40.0, 30.0]]), 12.0)]
AREA = (0.0, 100.0, 0.0, 100.0)
# a 2.5 m/s crossing 6 m out, on a camera sweeping 6 deg/s; the drone is in view from t = 2.7 s
CLIP = ClipSpec(width=320, height=180, duration=5.0, mount=(46.0, 19.5, 4.0), psi0=math.radians(-90.0),
                half_sweep=math.radians(30.0), pan_rate=math.radians(6.0), seed=4,
                drone=PassSpec(bearing=math.radians(-80.0), range=6.0, altitude=3.0, speed=2.5, t_mid=4.5))
# the same crossing later in a longer clip: in view from 4.3 s, time enough for a reader of 1.5 frames/s
LONG_CLIP = replace(CLIP, duration=8.0, drone=replace(CLIP.drone, t_mid=5.5))
MATCH_PX = 3.0


def sightings(frames: list, keep_every: int, clip: ClipSpec = CLIP, unplaced_every: int = 0
              ) -> tuple[list[float], list[float]]:
    """Stream times [s] of the sightings on the drone (within its image of truth) and of those off it, the
    detector fed every `keep_every`-th frame, every `unplaced_every`-th of those with its pan unknown (0: none)."""
    geometry = CameraGeometry(clip.width, clip.height, 0.5 * clip.width / math.tan(0.5 * clip.hfov),
                              0.5 * (clip.width - 1), 0.5 * (clip.height - 1), clip.tilt)
    detector = Detector(geometry)
    on_drone, off = [], []
    for k, f in enumerate(frames[::keep_every]):
        yaw = None if unplaced_every and k % unplaced_every == unplaced_every - 1 else f.yaw
        for s in detector.process(f.image, f.time, yaw).sightings:
            t = f.truth
            hit = t is not None and t.status == "in_view" and math.hypot(s.u - t.u, s.v - t.v) <= max(MATCH_PX, t.size)
            (on_drone if hit else off).append(f.time)
    return on_drone, off


def first_sighting(frames: list, keep_every: int) -> float | None:
    """Stream time [s] of the first sighting on the drone, None when there is none."""
    on_drone, _ = sightings(frames, keep_every)
    return on_drone[0] if on_drone else None


def test_a_third_of_the_frames_confirms_the_drone_in_about_the_same_stream_time():
    frames = list(render_clip(CLIP, BUILDINGS, AREA))
    in_view = [f.time for f in frames if f.truth is not None and f.truth.status == "in_view" and f.truth.size >= 2.0]
    assert in_view and in_view[0] >= 2.0 and in_view[-1] - in_view[0] >= 2.0, "the clip's drone: not 2 s in view"
    full, third = first_sighting(frames, 1), first_sighting(frames, 3)
    report = f"in view {in_view[0]:.2f}-{in_view[-1]:.2f} s; first sighting at 15 fps {full}, at 5 fps {third}"
    assert full is not None and third is not None, report
    assert third - full <= 0.5, report  # a frame and a bit of the decimated stream's


def test_a_reader_of_one_frame_in_ten_sees_the_drone_and_nothing_else():
    frames = list(render_clip(LONG_CLIP, BUILDINGS, AREA))
    in_view = [f.time for f in frames if f.truth is not None and f.truth.status == "in_view" and f.truth.size >= 2.0]
    assert in_view and in_view[-1] - in_view[0] >= 3.0, "the clip's drone: not 3 s in view"
    full, tenth = sightings(frames, 1, LONG_CLIP), sightings(frames, 10, LONG_CLIP)
    report = f"in view {in_view[0]:.2f}-{in_view[-1]:.2f} s; on / off the drone at 15 fps {full}, at 1.5 fps {tenth}"
    assert full[0] and tenth[0], report
    assert not full[1] and not tenth[1], report


def test_frames_whose_pan_is_unknown_are_skipped_and_the_background_kept():
    frames = list(render_clip(CLIP, BUILDINGS, AREA))
    third = sightings(frames, 3)
    unplaced = sightings(frames, 1, unplaced_every=3)  # frames 2, 5, 8 ... have no pan
    report = f"on / off the drone at 5 fps {third}, at 15 fps with one frame in three unplaced {unplaced}"
    assert unplaced[0] and third[0] and unplaced[0][0] - third[0][0] <= 0.5, report
    assert not unplaced[1], report
