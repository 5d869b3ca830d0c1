"""The detector's core on rendered clips with known truth (segame_sim's renderer, through H.264 and back).

The renderer's camera model (segame_sim.render.pinhole) and the detector's (segame_detector.intrinsics) are
written apart; these tests hold the one to the other and the pipeline to the renderer's truth.
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from segame_detector.background import BackgroundConfig
from segame_detector.clutter_model import ClutterModel, load_clutter_model
from segame_detector.detector import Detector, DetectorConfig
from segame_detector.ego_motion import AlignConfig
from segame_detector.intrinsics import CameraGeometry
from segame_detector.synthetic import PanoramaClip
from segame_detector.synthetic import frames as synthetic_frames
from segame_detector.tracks import TrackerConfig
from segame_sim.render.clips import ClipSpec, PassSpec, _codec, _roundtrip, render_clip
from segame_sim.render.frame import Exposure, render_frame
from segame_sim.render.pinhole import PinholeCamera
from segame_sim.world.objects import Clutter, Drone, Prism


def shed(x: float, y: float) -> Prism:
    """A 2 m x 2 m x 5 m kiosk: from far away, a small dark target that does not move in the world."""
    return Prism(np.array([[x, y], [x + 2.0, y], [x + 2.0, y + 2.0], [x, y + 2.0]]), 5.0)


BUILDINGS = [Prism(np.array([[40.0, 20.0], [52.0, 20.0], [52.0, 30.0], [40.0, 30.0]]), 12.0),
             Prism(np.array([[58.0, 14.0], [66.0, 16.0], [64.0, 24.0]]), 8.0),
             shed(20.0, -45.0), shed(45.0, -60.0), shed(70.0, -50.0), shed(5.0, -25.0)]
AREA = (0.0, 100.0, 0.0, 100.0)


def geometry(spec: ClipSpec) -> CameraGeometry:
    return CameraGeometry(spec.width, spec.height, 0.5 * spec.width / math.tan(0.5 * spec.hfov),
                          0.5 * (spec.width - 1), 0.5 * (spec.height - 1), spec.tilt)


@pytest.mark.parametrize("yaw,tilt", [(0.3, 0.0), (2.5, 0.12), (-1.9, -0.08)])
def test_detector_rays_agree_with_the_renderers_projection(yaw, tilt):
    cam = PinholeCamera(1280, 720, math.radians(70.0), (3.0, -2.0, 4.0), yaw, tilt)
    geo = CameraGeometry(1280, 720, cam.focal, *cam.centre, tilt)
    rng = np.random.default_rng(5)
    directions = yaw + rng.uniform(-0.5, 0.5, 40)
    points = np.column_stack([3.0 + 30 * np.cos(directions), -2.0 + 30 * np.sin(directions),
                              4.0 + rng.uniform(-6, 6, 40)])
    uv, depth = cam.project(points)
    bearing, elevation = geo.bearing_elevation(uv, yaw)
    d = points - np.array(cam.position)
    assert np.all(depth > 0)
    np.testing.assert_allclose(bearing, np.arctan2(d[:, 1], d[:, 0]), atol=1e-9)
    np.testing.assert_allclose(elevation, np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1])), atol=1e-9)


def test_homography_moves_pixels_as_the_renderer_does():
    cam = PinholeCamera(640, 360, math.radians(87.0), (0.0, 0.0, 4.0), 1.0, 0.1)
    geo = CameraGeometry(640, 360, cam.focal, *cam.centre, 0.1)
    far = np.array([[1000 * math.cos(1.0 + a), 1000 * math.sin(1.0 + a), 4.0 + 50 * b]
                    for a, b in ((-0.3, 0.1), (0.0, 0.0), (0.25, -0.05), (0.6, 0.2))])
    before, _ = cam.project(far)
    after, _ = cam.with_pose(1.0 + math.radians(3.0)).project(far)
    h = geo.homography(1.0, 1.0 + math.radians(3.0))
    mapped = np.column_stack([before, np.ones(len(before))]) @ h.T
    np.testing.assert_allclose(mapped[:, :2] / mapped[:, 2:], after, atol=0.05)  # points at 1 km: parallax < 0.05 px


def score_clip(spec: ClipSpec) -> dict:
    detector = Detector(geometry(spec))
    eligible = hits = 0
    errors, tracks, true_tracks = [], set(), set()
    for f in render_clip(spec, BUILDINGS, AREA):
        result = detector.process(f.image, f.time, f.yaw)
        hit = False
        for s in result.sightings:
            tracks.add(s.track_id)
            t = f.truth
            if t is not None and t.status == "in_view" and math.hypot(s.u - t.u, s.v - t.v) <= max(3.0, t.size):
                hit = True
                true_tracks.add(s.track_id)
                d = f.drone - np.asarray(spec.mount)
                errors.append((s.bearing - math.atan2(d[1], d[0]) + math.pi) % (2 * math.pi) - math.pi)
        if f.truth is not None and f.truth.status == "in_view" and f.truth.size >= 4.0 and f.time > 3.0:
            eligible += 1
            hits += hit
    return {"recall": hits / max(eligible, 1), "eligible": eligible, "errors": np.degrees(errors),
            "false_tracks": len(tracks - true_tracks)}


PASS = ClipSpec(duration=14.0, mount=(46.0, 19.5, 4.0), psi0=math.radians(-90.0), half_sweep=math.radians(30.0),
                pan_rate=math.radians(6.0), seed=4,
                drone=PassSpec(bearing=math.radians(-80.0), range=6.0, altitude=3.0, speed=0.7, t_mid=7.0))


def test_a_drone_pass_is_tracked_from_a_panning_camera():
    result = score_clip(PASS)
    assert result["eligible"] > 60, "the clip does not show the drone at >= 4 px long enough"
    assert result["recall"] >= 0.8, result
    assert np.sqrt(np.mean(result["errors"] ** 2)) < 0.3, result
    assert result["false_tracks"] == 0, result


def test_the_same_scene_without_a_drone_reports_nothing():
    result = score_clip(ClipSpec(**{**PASS.__dict__, "drone": None}))
    assert result["false_tracks"] == 0, result


def test_a_frame_whose_pan_cannot_be_placed_reports_nothing_and_the_model_is_kept():
    # one frame in three without a pan: those report nothing, and the background learnt from the others is kept
    # (restarting it on each would leave it never warm, and nothing reported at all)
    detector = Detector(geometry(PASS))
    from_unplaced = from_placed = 0
    for f in render_clip(PASS, BUILDINGS, AREA):
        placed = f.index % 3 != 0
        reported = len(detector.process(f.image, f.time, f.yaw if placed else None).sightings)
        from_placed, from_unplaced = from_placed + reported * placed, from_unplaced + reported * (not placed)
    assert from_unplaced == 0 and from_placed > 0, (from_unplaced, from_placed)


UNALIGNED = DetectorConfig(background=BackgroundConfig(align=AlignConfig(enabled=False)))
HALF_RES = DetectorConfig(background=BackgroundConfig(align=AlignConfig(enabled=False), scale=2))


def flood_geometry(clip: PanoramaClip, distortion: tuple = (0.0,) * 5) -> CameraGeometry:
    return CameraGeometry(clip.width, clip.height, clip.focal, 0.5 * (clip.width - 1), 0.5 * (clip.height - 1),
                          0.0, distortion)


def test_a_frame_that_floods_the_detector_costs_no_more_than_its_budget():
    # sharp texture and thousands of dot-sized objects, a mount vibrating 0.03 deg a frame and a pan log of the
    # wrong sign: every dot moves against the background model. The work is counted, not timed
    clip = PanoramaClip(log_sign=-1.0, vibration=math.radians(0.03), duration=1.5)
    detector = Detector(flood_geometry(clip))
    bg, tr = detector.config.background, detector.config.tracker
    works = []
    for f in synthetic_frames(clip):
        result = detector.process(f.image, f.time, clip.logged_yaw(f.time))
        works.append((result.work, result.track_work))
        assert result.work.examined <= bg.max_examined
        assert result.work.change_pixels <= bg.change_search_budget
        assert result.work.test_pixels <= bg.max_test_pixels
        assert result.track_work.pairs_gated <= tr.max_tracks * tr.max_measurements
        assert result.track_work.tracks <= tr.max_tracks
    assert max(w.blobs for w, _ in works) > 10 * bg.max_examined, "the clip does not flood the proposal stage"
    assert sum(w.blobs_dropped for w, _ in works) > 0 and sum(t.measurements_dropped for _, t in works) > 0


def test_the_warp_follows_the_lens_so_its_edges_cost_nothing():
    # barrel distortion (k1 -0.05) on sharp texture (blocks with window grids), panned at 8 deg/s with an exact
    # pan: warped by the homography alone every edge away from the centre moves against the model; warped through
    # the lens, hardly any
    lens = (-0.05, 0.0, 0.0, 0.0, 0.0)
    clip = PanoramaClip(pan_rate=math.radians(8.0), vibration=0.0, distortion=lens, duration=1.0, dots=0)

    def blobs(distortion, config: DetectorConfig) -> float:
        # the residual alignment off: it would take out part of what the homography misses, and this is the lens's
        detector = Detector(flood_geometry(clip, distortion), config)
        counts = [detector.process(f.image, f.time, clip.logged_yaw(f.time)).work.blobs
                  for f in synthetic_frames(clip)]
        return float(np.median(counts[5:]))  # once the model has warmed up

    # the model at full resolution (the warp's full map), and at half (its shrunk map), where a frame pixel's
    # tolerance hides much of what the homography misses: 15.5 blobs a frame against 9 through the lens
    with_lens, without = blobs(lens, UNALIGNED), blobs((0.0,) * 5, UNALIGNED)
    assert with_lens <= 0.25 * without and without > 100, (with_lens, without)
    with_lens, without = blobs(lens, HALF_RES), blobs((0.0,) * 5, HALF_RES)
    assert with_lens <= 0.75 * without and without > 10, (with_lens, without)


def test_the_lens_is_undone_once_per_frame_however_many_blobs_the_frame_has(monkeypatch):
    # a barrel lens on the flood clip: the warp's grid and the proposals' rays cost a few lens calls a frame (each
    # on all their points at once), never one per blob or per proposal
    import cv2

    lens = (-0.05, 0.0, 0.0, 0.0, 0.0)
    clip = PanoramaClip(log_sign=-1.0, vibration=math.radians(0.03), distortion=lens, duration=0.5)
    detector = Detector(flood_geometry(clip, lens))
    calls = {"n": 0}

    def counted(original):
        def call(*args, **kwargs):
            calls["n"] += 1
            return original(*args, **kwargs)
        return call

    for name in ("undistortPoints", "projectPoints"):
        monkeypatch.setattr(cv2, name, counted(getattr(cv2, name)))
    per_frame, proposals = [], []
    for f in synthetic_frames(clip):
        before = calls["n"]
        result = detector.process(f.image, f.time, clip.logged_yaw(f.time))
        per_frame.append(calls["n"] - before)
        proposals.append(len(result.proposals))
    assert max(proposals) > 20, "the clip does not give the lens many proposals to undo"
    assert max(per_frame[2:]) <= 5, per_frame


def hovering_drone_reports(config: DetectorConfig, seconds: float = 12.0,
                           model: ClutterModel | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A still camera (320x180, 30 deg, 10 fps, through libx264) facing a drone that hovers 3.8 m away before a
    plain wall (14 px across: the live bench's two-camera site), from 1 s on, scored by the hand-set cues or by
    `model`. Per frame from then: (the drone reported, a proposal of the frame's own on it)."""
    width, height, fps = 320, 180, 10
    camera = PinholeCamera(width, height, math.radians(30.0), (0.0, 0.0, 4.0), 0.0, 0.0)
    wall = [Prism(np.array([[12.0, -8.0], [14.0, -8.0], [14.0, 8.0], [12.0, 8.0]]), 10.0)]
    clutter = Clutter(seed=3, clouds=0, flocks=0, trees=0, area=(-20.0, 20.0, -20.0, 20.0))
    detector = Detector(CameraGeometry(width, height, camera.focal, *camera.centre, 0.0), config, model)
    codec = _codec(ClipSpec(width=width, height=height, fps=fps))
    reported, proposed = [], []
    for n in range(int(seconds * fps)):
        t = n / fps
        drone = Drone(np.array([3.8, 0.0, 4.0])) if t >= 1.0 else None
        image, truth = render_frame(camera, t, wall, drone, clutter, Exposure(1.0 / 60.0, 0.0), frame_seed=n)
        result = detector.process(_roundtrip(*codec, image, n), t, 0.0)
        if truth is not None:
            assert truth.status == "in_view" and truth.size > 10.0, truth
            on = [s for s in result.sightings if math.hypot(s.u - truth.u, s.v - truth.v) <= truth.size]
            reported.append(bool(on))
            proposed.append(any(math.hypot(p.u - truth.u, p.v - truth.v) <= truth.size and not p.within_change
                                for p in result.proposals))
    return np.array(reported), np.array(proposed)


def test_a_reported_drone_slow_on_the_sky_is_not_learnt_into_the_background_and_unreported_clutter_is():
    # Selective update (DetectorConfig.hold_reported): once reported, the hovering drone stays reported; without
    # the rule the background learns it (its rim within the comparison's reach, its residual into the variance) and
    # it is lost within seconds; a target the tracker does not report (here every target: no track is short enough
    # for max_aspect) is learnt as before, its proposals gone as fast
    reported, _ = hovering_drone_reports(DetectorConfig())
    first = int(np.argmax(reported))
    assert reported.any() and first <= 30, "the hovering drone is first reported within 3 s"
    assert reported[first:].all(), reported.astype(int)
    late = slice(80, None)  # 9-12 s: without the rule the drone was gone from 7.5 s on (from 7.1 s its proposals)
    unheld, _ = hovering_drone_reports(replace(DetectorConfig(), hold_reported=False))
    assert unheld[first:late.start].any() and not unheld[late].any(), unheld.astype(int)
    _, proposed = hovering_drone_reports(DetectorConfig(tracker=TrackerConfig(max_aspect=0.01)))
    assert proposed[:50].all() and not proposed[late].any(), proposed.astype(int)


@pytest.mark.xfail(strict=True, reason="the shipped model scores a hovering drone p < 0.01 (speed_fraction, "
                   "silhouette_ratio: scripts/bench/diagnose_clutter_model.py); its training drones all fly")
def test_the_shipped_clutter_model_reports_a_hovering_drone():
    # the user's default (segame detect, the node): the drone the live bench's cued camera holds still in view
    reported, _ = hovering_drone_reports(DetectorConfig(), seconds=8.0, model=load_clutter_model())
    assert reported.mean() >= 0.7, reported.astype(int)
