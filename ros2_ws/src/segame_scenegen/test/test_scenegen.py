"""segame_scenegen: projection against closed forms, truth against the rendered drone, the pan log against the
image motion, the codec's frames, and the split manifest."""

import dataclasses
import math

import av
import cv2
import numpy as np
import pytest
from segame_scenegen.camera import Camera
from segame_scenegen.clip import ClipRenderer, pan_log_rows, write_clip
from segame_scenegen.params import draw_clip
from segame_scenegen.score import score_clip
from segame_scenegen.splits import BENCH_DETECTOR, SCENEGEN, check_disjoint, split_of


def test_projection_matches_the_closed_form():
    # 60 deg lens: f = 640 / tan(30 deg); a point 10 deg left of the axis at the axis' height, yaw 1 rad
    cam = Camera.from_hfov(1280, 720, math.radians(60), tilt=0.0, principal_offset=(3.0, -2.0))
    f = 640 / math.tan(math.radians(30))
    yaw, beta = 1.0, math.radians(10)
    p = 25.0 * np.array([math.cos(yaw + beta), math.sin(yaw + beta), 0.0])
    u, v, z = cam.project(p, yaw)
    assert u[0] == pytest.approx(639.5 + 3.0 - f * math.tan(beta), abs=1e-9)  # left (CCW) is smaller u
    assert v[0] == pytest.approx(359.5 - 2.0, abs=1e-9)
    assert z[0] == pytest.approx(25.0 * math.cos(beta), abs=1e-9)
    # tilted up 5 deg, a point straight ahead 12 deg up lands f tan(7 deg) above the principal point
    cam = Camera.from_hfov(1280, 720, math.radians(60), tilt=math.radians(5))
    el = math.radians(12)
    u, v, _ = cam.project(np.array([math.cos(el), 0.0, math.sin(el)]), 0.0)
    assert (u[0], v[0]) == pytest.approx((639.5, 359.5 - f * math.tan(math.radians(7))), abs=1e-9)
    # OpenCV distortion on the x axis: x_d = x (1 + k1 x^2 + k2 x^4 + k3 x^6) + 3 p2 x^2
    k1, k2, p1, p2, k3 = -0.08, 0.01, 1e-4, -2e-4, 0.002
    cam = Camera.from_hfov(1280, 720, math.radians(60), distortion=(k1, k2, p1, p2, k3))
    x = -math.tan(beta)
    u, v, _ = cam.project(p, yaw)
    xd = x * (1 + k1 * x**2 + k2 * x**4 + k3 * x**6) + 3 * p2 * x**2
    assert u[0] == pytest.approx(639.5 + f * xd, abs=1e-9)
    assert v[0] == pytest.approx(359.5 + f * p1 * x**2, abs=1e-9)
    # and undistort inverts it
    xu, yu = cam.undistort(np.array([xd]), np.array([p1 * x**2]))
    assert (xu[0], yu[0]) == pytest.approx((x, 0.0), abs=1e-9)


def _plain(seed: int, **optics) -> ClipRenderer:
    """An encounter clip with nothing but sky and ground behind the drone (no clouds, buildings, trees, birds)."""
    p = draw_clip(seed, "encounter")
    # ground and ridge far brighter than the drone (grey <= 100), so every pixel of it stands out
    scene = dataclasses.replace(p.scene, cloud_cover=0.0, buildings=(), trees=(), ground=200.0, ridge=200.0,
                                sky_horizon=max(p.scene.sky_horizon, 170.0), sky_zenith=max(p.scene.sky_zenith, 170.0))
    return ClipRenderer(dataclasses.replace(p, scene=scene, birds=(),
                                            optics=dataclasses.replace(p.optics, **optics)))


def test_truth_is_the_rendered_drones_centroid():
    # distortion and a rolling shutter on: the truth must follow both into the delivered image
    r = _plain(10002, distortion=(-0.04, 0.0005, 1e-4, -1e-4, 0.0), readout=0.025, exposure=0.004)
    p = r.p
    checked = 0
    for k in range(0, r.frame_count(), 7):
        img, truth = r.render(k, noise=False)
        if truth.in_view != 1 or not (30 < truth.u_px < p.width - 30 and 30 < truth.v_px < p.height - 30):
            continue
        bare, _ = r.render(k, with_drone=False, noise=False)
        # the drone's coverage, whatever lies behind it: (background - image) / (background - drone's grey)
        contrast = bare.astype(np.float64) - p.drone.luma
        cover = np.where(np.abs(contrast) > 10, (bare.astype(np.float64) - img) / np.where(contrast == 0, 1, contrast),
                         0.0)
        ys, xs = np.nonzero(cover > 0.02)
        w = cover[ys, xs]
        tol = 0.25 + 0.01 * truth.span_px  # perspective and distortion across the drone itself
        assert abs(np.sum(w * xs) / w.sum() - truth.u_px) < tol, k
        assert abs(np.sum(w * ys) / w.sum() - truth.v_px) < tol, k
        extent = max(xs.max() - xs.min(), ys.max() - ys.min()) + 1
        assert truth.span_px - 2 < extent < truth.span_px + 8, k  # plus antialiasing and a 4 ms smear
        checked += 1
    assert checked >= 5


def test_pan_log_sign_matches_the_image_motion():
    p = draw_clip(10005, "clutter", duration=4.0)
    p = dataclasses.replace(p, birds=(), optics=dataclasses.replace(p.optics, distortion=(0.0,) * 5, readout=0.0),
                            scene=dataclasses.replace(p.scene, cloud_drift=0.0, trees=()))
    r = ClipRenderer(p)
    log = np.array(pan_log_rows(p))
    t = log[:, 0] - p.video_start
    k1, k2 = 10, 14
    pan1, pan2 = np.interp([k1 / p.fps, k2 / p.fps], t, log[:, 1])
    a, _ = r.render(k1, noise=False)
    b, _ = r.render(k2, noise=False)
    (shift_u, shift_v), _ = cv2.phaseCorrelate(a.astype(np.float64), b.astype(np.float64))
    expected = r.camera.focal_px * (pan2 - pan1)  # yaw up (CCW, turning left): the scene slides right
    assert abs(expected) > 3.0
    assert shift_u == pytest.approx(expected, rel=0.1)
    assert abs(shift_v) < 0.5


def test_clip_files_and_the_scorer(tmp_path):
    p = draw_clip(10002, "encounter", duration=1.0)
    write_clip(p, tmp_path)
    with av.open(str(tmp_path / "video.mp4")) as c:
        frames = [f for f in c.decode(video=0)]
    assert len(frames) == 15
    assert frames[3].time == pytest.approx(3 / 15, abs=1e-3)
    assert (frames[0].width, frames[0].height) == (1280, 720)
    truth = (tmp_path / "truth.csv").read_text().splitlines()
    assert truth[0] == "time_s,bearing_rad,elevation_rad,u_px,v_px,span_px,in_view"
    assert len(truth) == 16
    # sightings exactly at the truth score every eligible frame, sightings 2 deg off none
    rows = [r.split(",") for r in truth[1:]]
    for off, want in ((0.0, True), (2.0, False)):
        with open(tmp_path / "s.csv", "w") as fh:
            fh.write("time_s,frame,track_id,bearing_rad,elevation_rad\n")
            for i, r in enumerate(rows):
                fh.write(f"{r[0]},{i},7,{float(r[1]) + math.radians(off)},{r[2]}\n")
        s = score_clip(tmp_path / "truth.csv", tmp_path / "s.csv", 15.0)
        assert s.eligible_found == (s.eligible if want else 0)
        assert s.false_tracks == (0 if want else 1)


def test_splits_are_disjoint_and_named():
    check_disjoint()
    assert split_of("segame_scenegen", "encounter", SCENEGEN["held_out"]["encounter"].first) == "held_out"
    assert split_of("bench_detector", "encounter", 239) == "train"  # the README's passes 0-239
    assert split_of("bench_detector", "clutter", 459) == "train"
    assert split_of("bench_detector", "encounter", BENCH_DETECTOR["held_out"]["encounter"].first) == "held_out"


def test_the_drones_flight_hovers_crawls_or_turns_through_the_same_point_as_asked():
    # every motion keeps the clip's other draws (a straight clip of a seed renders as before) and passes the drawn
    # point at the drawn time (less its weave); the turning flight's position is the integral of its turning velocity
    from segame_scenegen.flyers import position, velocity_at

    line = draw_clip(5, "encounter")
    assert line == draw_clip(5, "encounter", motion="line") and line.drone.turn_rate == 0.0
    for motion in ("slow", "hover", "turning"):
        p = draw_clip(5, "encounter", motion=motion)
        assert dataclasses.replace(p, drone=line.drone, motion="line") == line, motion
        plain = dataclasses.replace(p.drone, weave=0.0)  # the weave's sideways wander aside
        assert np.allclose(position(plain, plain.t_through), plain.through), motion
    hover = draw_clip(5, "encounter", motion="hover").drone
    assert np.allclose([position(hover, t) for t in (0.0, 7.0, 19.0)], hover.through)
    speeds = [np.linalg.norm(draw_clip(s, "encounter", motion="slow").drone.velocity) for s in range(8)]
    assert 0.02 <= min(speeds) and max(speeds) <= 0.3
    turning = dataclasses.replace(draw_clip(5, "encounter", motion="turning").drone, weave=0.0)
    w, v = turning.turn_rate, np.array(turning.velocity)
    assert w != 0.0 and 1.0 <= math.hypot(*v[:2]) / abs(w) <= 6.0
    dt = 1e-4
    for t in (0.0, 3.3, 12.0):
        slope = (position(turning, t + dt) - position(turning, t - dt)) / (2 * dt)
        assert slope == pytest.approx(velocity_at(turning, t), abs=1e-6)
    period = 2 * math.pi / abs(w)  # a full turn comes back to the point, climbing at the velocity's vertical part
    back = position(turning, turning.t_through + period) - np.array(turning.through)
    assert back == pytest.approx([0.0, 0.0, v[2] * period], abs=1e-9)
    with pytest.raises(ValueError, match="motion"):
        draw_clip(5, "encounter", motion="zigzag")
