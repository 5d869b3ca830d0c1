"""The renderer against the pinhole model, computed apart from the drawing: where the drone's darkness
is centred, what occludes it, and that a seed fixes every frame."""

import math

import numpy as np
import pytest
from segame_sim.render.frame import BIRD_COLOUR, Exposure, composite_target, render_frame, sky_and_ground
from segame_sim.render.frame import _draw_clouds as draw_clouds
from segame_sim.render.pinhole import PinholeCamera
from segame_sim.world.objects import Clutter, Drone, Prism

EMPTY_SKY = Clutter(seed=0, clouds=0, flocks=0, trees=0)


def darkness_centroid(with_drone: np.ndarray, without: np.ndarray) -> tuple[float, float]:
    """Centroid of what the drone darkened [px], pixel (i, j) centred at (i, j)."""
    w = np.clip(without.astype(float) - with_drone.astype(float), 0.0, None).sum(axis=2)
    ys, xs = np.nonzero(w)
    return float((w[ys, xs] * xs).sum() / w[ys, xs].sum()), float((w[ys, xs] * ys).sum() / w[ys, xs].sum())


def pinhole(cam: PinholeCamera, point: np.ndarray) -> tuple[float, float]:
    """The projection written out from the camera's definition (independent of camera_model.project)."""
    forward = np.array([math.cos(cam.yaw) * math.cos(cam.tilt), math.sin(cam.yaw) * math.cos(cam.tilt),
                        math.sin(cam.tilt)])
    right = np.array([math.sin(cam.yaw), -math.cos(cam.yaw), 0.0])
    up = np.cross(right, forward)
    d = point - np.asarray(cam.position)
    f = (cam.width / 2) / math.tan(cam.hfov / 2)
    return ((cam.width - 1) / 2 + f * (d @ right) / (d @ forward), (cam.height - 1) / 2 - f * (d @ up) / (d @ forward))


@pytest.mark.parametrize("rate_deg", [0.0, 2.0, 5.0, 8.0])
@pytest.mark.parametrize("range_m", [5.0, 12.0, 30.0, 60.0, 100.0])
def test_drone_centroid_is_the_pinhole_projection(rate_deg, range_m):
    rng = np.random.default_rng([int(rate_deg * 10), int(range_m)])
    yaw = rng.uniform(-math.pi, math.pi)
    cam = PinholeCamera(1280, 720, math.radians(80.0), (3.0, -2.0, 5.0), yaw=yaw, tilt=math.radians(4.0))
    az, el = yaw + rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.3)
    position = np.asarray(cam.position) + range_m * np.array([math.cos(el) * math.cos(az),
                                                               math.cos(el) * math.sin(az), math.sin(el)])
    drone = Drone(position, yaw=rng.uniform(0.0, 2 * math.pi))
    exposure = Exposure(1 / 60, math.radians(rate_deg))
    frame, truth = render_frame(cam, 1.0, [], drone, EMPTY_SKY, exposure, noise=0.0)
    background, _ = render_frame(cam, 1.0, [], None, EMPTY_SKY, exposure, noise=0.0)
    u, v = pinhole(cam, position)
    assert truth.status == "in_view" and truth.u == pytest.approx(u, abs=1e-6) and truth.v == pytest.approx(v, abs=1e-6)
    cu, cv = darkness_centroid(frame, background)
    assert math.hypot(cu - u, cv - v) < 0.5, (cu - u, cv - v, truth.size)


def test_a_building_between_camera_and_drone_occludes_it():
    cam = PinholeCamera(640, 360, math.radians(80.0), (0.0, 0.0, 4.0), yaw=0.0)
    wall = Prism(np.array([[10.0, -5.0], [12.0, -5.0], [12.0, 5.0], [10.0, 5.0]]), height=8.0)
    behind, above = Drone(np.array([30.0, 0.0, 5.0])), Drone(np.array([30.0, 0.0, 17.0]))  # sight line clears 8 m
    frame, truth = render_frame(cam, 0.0, [wall], behind, EMPTY_SKY, noise=0.0)
    empty, _ = render_frame(cam, 0.0, [wall], None, EMPTY_SKY, noise=0.0)
    assert truth.status == "occluded" and np.array_equal(frame, empty)
    _, truth = render_frame(cam, 0.0, [wall], above, EMPTY_SKY, noise=0.0)
    assert truth.status == "in_view"
    _, truth = render_frame(cam, 0.0, [wall], Drone(np.array([-30.0, 0.0, 5.0])), EMPTY_SKY, noise=0.0)
    assert truth.status == "out_of_frame"


def test_same_seed_same_frames_other_seed_other_clutter():
    cam = PinholeCamera(640, 360, math.radians(80.0), (0.0, 0.0, 4.0), yaw=0.3, tilt=0.15)
    drone = Drone(np.array([20.0, 6.0, 8.0]))
    runs = [[render_frame(cam, t, [], drone, Clutter(seed=s, area=(-50, 50, -50, 50)), frame_seed=k)[0]
             for k, t in enumerate((0.0, 1.0, 2.5))] for s in (4, 4, 5)]
    assert all(np.array_equal(a, b) for a, b in zip(runs[0], runs[1], strict=True))
    assert not all(np.array_equal(a, b) for a, b in zip(runs[0], runs[2], strict=True))


def test_footprint_order_does_not_matter():
    square = np.array([[10.0, -5.0], [12.0, -5.0], [12.0, 5.0], [10.0, 5.0]])
    cam = PinholeCamera(320, 180, math.radians(80.0), (0.0, 0.0, 4.0), yaw=0.0)
    ccw, _ = render_frame(cam, 0.0, [Prism(square, 8.0)], None, EMPTY_SKY, noise=0.0)
    cw, _ = render_frame(cam, 0.0, [Prism(square[::-1], 8.0)], None, EMPTY_SKY, noise=0.0)
    empty, _ = render_frame(cam, 0.0, [], None, EMPTY_SKY, noise=0.0)
    assert np.array_equal(ccw, cw) and not np.array_equal(ccw, empty)


def test_a_walls_edge_shows_its_sub_pixel_position_in_the_pixels_coverage():
    """A lens integrates: an edge a fraction of a pixel on darkens the pixel it crosses by that fraction. A
    vertical wall edge stepped by eighths of a pixel, read back from one row of the frame, follows each step.
    OpenCV's anti-aliased fill widens a polygon by about 0.7 px a side (its edges are drawn as 1-px
    anti-aliased lines over a hard fill), so the edge stands a steady fraction of a pixel out."""
    cam = PinholeCamera(640, 360, math.radians(80.0), (0.0, 0.0, 4.0), yaw=0.0)
    f, row = 320.0 / math.tan(math.radians(40.0)), 100  # a row of sky above the horizon, crossing the wall
    sky = render_frame(cam, 0.0, [], None, EMPTY_SKY, noise=0.0)[0][row, :, 1].astype(float)
    errors = []
    for k in range(9):
        edge_u = 300.0 + k / 8.0  # [px] where the wall's left edge is seen
        y_edge = -(edge_u - 319.5) * 10.0 / f  # its corner at x = 10 m, from u = cx - f y / x
        wall = Prism(np.array([[10.0, y_edge - 20.0], [12.0, y_edge - 20.0], [12.0, y_edge], [10.0, y_edge]]), 8.0)
        line = render_frame(cam, 0.0, [wall], None, EMPTY_SKY, noise=0.0)[0][row, :, 1].astype(float)
        wall_level = line[320]
        coverage = np.clip((sky[290:320] - line[290:320]) / (sky[290:320] - wall_level), 0.0, 1.0)
        # pixel i spans [i - 0.5, i + 0.5]: the wall covers [edge_u, 319.5] of columns 290..319
        errors.append((319.5 - coverage.sum()) - edge_u)
    assert max(errors) - min(errors) < 0.15, errors  # hard edges: whole pixels, a spread of 7/8 px
    assert abs(float(np.mean(errors))) < 1.0, errors


def test_a_cloud_is_drawn_where_the_pinhole_model_puts_it_at_any_sub_pixel_pan():
    """Clouds are drawn at a quarter of the resolution: their centres must still land to a fraction of a
    pixel (a cloud that snapped to the coarse grid would hop by up to 4 px as the camera pans)."""
    sky = Clutter(seed=2, clouds=1, flocks=0, trees=0)
    az, el, _ = sky.clouds_at(0.0)[0]
    direction = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    errors = []
    for k in range(12):
        cam = PinholeCamera(640, 360, math.radians(80.0), (0.0, 0.0, 4.0), yaw=az + k * 0.0007, tilt=el)
        background = sky_and_ground(cam)
        with_cloud = background.copy()
        draw_clouds(with_cloud, cam, sky, 0.0)
        w = np.abs(with_cloud.astype(float) - background).sum(axis=2)
        ys, xs = np.nonzero(w)
        u = float((w[ys, xs] * xs).sum() / w[ys, xs].sum())
        errors.append(u - pinhole(cam, np.asarray(cam.position) + 2000.0 * direction)[0])
    assert max(map(abs, errors)) < 0.3, errors


class OneCloud:
    """A sky of one cloud (the part of Clutter that draw_clouds reads)."""

    def __init__(self, azimuth: float, elevation: float, radius: float) -> None:
        self.cloud = (azimuth, elevation, radius)

    def clouds_at(self, t: float) -> list[tuple[float, float, float]]:
        return [self.cloud]


def test_a_cloud_just_beyond_the_frame_draws_nothing():
    """A cloud just past the frame's corner leaves only a faint anti-aliased rim in its coarse mask, which
    the blur takes below visibility; drawing it must leave the sky as it is, not fail (it failed, and took
    the camera's render thread with it). The case is bench_detector's clutter clip 116, frame 222."""
    cam = PinholeCamera(1280, 720, math.radians(87.0), (50.0, 0.5, 4.0), yaw=1.1524552550444003, tilt=0.05)
    img = sky_and_ground(cam)
    draw_clouds(img, cam, OneCloud(1.9719048047173091, 0.35801180135547284, 0.09698444561701267), 14.8)
    assert np.array_equal(img, sky_and_ground(cam))


@pytest.mark.parametrize("depth", [0.314, 0.062, 0.001, 0.0, -0.05])  # inside the footprint by the figures
def test_a_camera_on_a_wall_looks_out_of_it_and_not_through_its_own_building(depth):
    """A mount a few cm inside its building's footprint (or on it, or just outside) sees out of the wall it is
    on; a drone behind the building it is on, or behind another, stays occluded."""
    building = Prism(np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 12.0], [0.0, 12.0]]), height=10.0)
    other = Prism(np.array([[30.0, 18.0], [34.0, 18.0], [34.0, 22.0], [30.0, 22.0]]), height=10.0)
    eye = (20.0 - depth, 6.0, 4.0)  # on the east wall
    out = PinholeCamera(640, 360, math.radians(87.0), eye, yaw=math.radians(20.0))
    ahead = Drone(np.array([40.0, 10.0, 3.0]))
    frame, truth = render_frame(out, 0.0, [building, other], ahead, EMPTY_SKY, noise=0.0)
    empty, _ = render_frame(out, 0.0, [building, other], None, EMPTY_SKY, noise=0.0)
    assert truth.status == "in_view" and not np.array_equal(frame, empty)
    _, truth = render_frame(out, 0.0, [building, other], Drone(np.array([40.0, 29.3, 3.0])), EMPTY_SKY, noise=0.0)
    assert truth.status == "occluded"  # behind the other building
    inward = out.with_pose(math.radians(170.0))
    _, truth = render_frame(inward, 0.0, [building, other], Drone(np.array([-10.0, 7.0, 3.0])), EMPTY_SKY, noise=0.0)
    assert truth.status == "occluded"  # through its own building


@pytest.mark.parametrize("range_m", [120.0, 1300.0])
def test_an_unresolved_bird_darkens_the_frame_by_its_true_area(range_m):
    # a 0.16 m bird 1.3 km away covers 0.005 px^2 of a 160 px, 30 deg frame; drawn as a full-contrast dot of the
    # least drawable size, it was a steady small target (a flock of four: a false track on the short trial)
    cam = PinholeCamera(160, 90, math.radians(30.0), (0.0, 0.0, 4.0), yaw=0.0)
    bird = np.array([range_m, 0.3, 4.0 + math.tan(math.radians(1.0)) * range_m])  # on the sky, 1 deg up
    sky = sky_and_ground(cam).astype(np.float32) / 255.0
    frame = sky.copy()
    composite_target(frame, cam, Exposure(1 / 60, 0.0), [(bird, 0.08)], 0.35, BIRD_COLOUR, wings=0.3)
    coverage = float(np.sum(np.mean((sky - frame) / (sky - BIRD_COLOUR), axis=2)))  # [px^2] of full darkness
    f = 80.0 / math.tan(math.radians(15.0))
    d = float(np.linalg.norm(bird - np.asarray(cam.position)))
    true_area = math.pi * (f * 0.08 / d) ** 2 + 2.0 * (f * 0.3 / d) * (f * 0.12 / d)  # body disc, two wings
    assert coverage == pytest.approx(true_area, rel=0.05), (coverage, true_area)


def test_a_polygon_left_out_of_the_view_would_have_drawn_no_pixel():
    """Brute force against `outside_view`: random quads around and behind a 30 deg camera, each drawn alone onto a
    blank frame by the renderer's own fill (near-plane clip, 1/16 px anti-aliasing); every quad the cull leaves
    out draws nothing, and it does leave out most of those that draw nothing."""
    from segame_sim.render.frame import _clip_near, _fill, outside_view

    cam = PinholeCamera(160, 90, math.radians(30.0), (0.0, 0.0, 4.0), yaw=0.3, tilt=0.0)
    rng = np.random.default_rng(8)
    culled = empty = 0
    for _ in range(1500):
        centre = rng.uniform([-40.0, -40.0, 0.0], [40.0, 40.0, 12.0])
        quad = cam.to_camera(centre + rng.uniform(-4.0, 4.0, (4, 3)))
        img = np.zeros((cam.height, cam.width, 3), np.uint8)
        clipped = _clip_near(quad)
        if len(clipped) >= 3:
            _fill(img, cam, clipped, np.array([1.0, 1.0, 1.0]))
        drawn = bool(img.any())
        empty += not drawn
        if outside_view(cam, quad):
            culled += 1
            assert not drawn, quad
    assert empty >= 1000 and culled >= 0.8 * empty, (culled, empty)


def test_a_turning_pass_circles_through_its_point_and_a_still_one_hovers():
    # PassSpec with turn_rate: the position is the integral of a velocity of constant speed turning at that rate
    from segame_sim.render.clips import PassSpec

    mount = (50.0, 0.5, 4.0)
    turning = PassSpec(bearing=1.4, range=12.0, altitude=3.0, speed=1.2, crossing=2.0, t_mid=15.0, turn_rate=-0.4)
    centre = turning.position(mount, 15.0)
    assert centre == pytest.approx([50.0 + 12.0 * math.cos(1.4), 0.5 + 12.0 * math.sin(1.4), 3.0], abs=1e-12)
    dt = 1e-4
    for t in (0.0, 9.0, 22.0):
        velocity = (turning.position(mount, t + dt) - turning.position(mount, t - dt)) / (2 * dt)
        heading = 1.4 + 2.0 - 0.4 * (t - 15.0)
        assert velocity == pytest.approx([1.2 * math.cos(heading), 1.2 * math.sin(heading), 0.0], abs=1e-6)
    assert turning.position(mount, 15.0 + 2 * math.pi / 0.4) == pytest.approx(centre, abs=1e-9)
    still = PassSpec(bearing=1.4, range=12.0, altitude=3.0, speed=0.0)
    assert still.position(mount, 0.0) == pytest.approx(still.position(mount, 40.0), abs=0.0)
