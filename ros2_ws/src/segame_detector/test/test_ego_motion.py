"""The warp through the lens against every pixel computed by brute force, and the residual alignment against a pan
reading off by a known error."""

import math

import cv2
import numpy as np
import pytest
from segame_detector.ego_motion import AlignConfig, Warp, residual_alignment
from segame_detector.intrinsics import CameraGeometry

LENS = (-0.05, 0.004, 2e-4, -1e-4, 0.0)


def brute_force_maps(g: CameraGeometry, yaw_from: float, yaw_to: float) -> np.ndarray:
    """Every pixel undistorted by OpenCV, rotated, and distorted again by OpenCV: no grid, no interpolation."""
    uu, vv = np.meshgrid(np.arange(g.width, dtype=np.float64), np.arange(g.height, dtype=np.float64))
    k, d = g.matrix, np.asarray(g.distortion)
    ideal = cv2.undistortPoints(np.column_stack([uu.ravel(), vv.ravel()]).reshape(-1, 1, 2), k, d).reshape(-1, 2)
    rays = np.column_stack([ideal, np.ones(len(ideal))]) @ (g.rotation(yaw_from) @ g.rotation(yaw_to).T).T
    src, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), k, d)
    return src.reshape(g.height, g.width, 2)


@pytest.mark.parametrize("distortion", [(0.0,) * 5, LENS])
def test_the_warp_puts_every_pixel_where_the_lens_and_the_rotation_do(distortion):
    g = CameraGeometry(320, 180, 260.0, 158.3, 91.2, 0.1, distortion)
    maps = Warp.between(g, 0.40, 0.40 + math.radians(0.7)).maps
    error = np.hypot(*(maps - brute_force_maps(g, 0.40, 0.40 + math.radians(0.7))).transpose(2, 0, 1))
    assert error.max() < 0.02, error.max()


def textured(shape: tuple[int, int], seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur(rng.uniform(0, 255, shape).astype(np.float32), (0, 0), 2.0) * 3.0 - 250.0


def shrunk(image: np.ndarray) -> np.ndarray:
    return cv2.resize(image, (160, 90), interpolation=cv2.INTER_AREA)


def test_the_residual_alignment_takes_out_a_pan_reading_error():
    # the scene seen at the true pan; the warp built from a reading 0.05 deg off in pan (quantisation, latency)
    # and 0.03 deg in tilt (a vibrating mount): the aligned warp must put the model where the frame is
    g = CameraGeometry(640, 360, 500.0, 319.5, 179.5, 0.05, LENS)
    scene = np.clip(textured((360, 640)), 0, 255)
    true_yaw, read_yaw = 0.3 + math.radians(0.4), 0.3 + math.radians(0.45)
    truth = Warp.between(g, 0.3, true_yaw)
    shaken, _ = cv2.Rodrigues(np.array([math.radians(0.03), 0.0, 0.0]))
    frame = truth.corrected(shaken).apply(scene, cv2.INTER_LINEAR, cv2.BORDER_REPLICATE)
    nominal = Warp.between(g, 0.3, read_yaw)
    aligned, shift = residual_alignment(shrunk(scene), shrunk(frame), nominal, AlignConfig())
    exact = truth.corrected(shaken).maps
    before = np.hypot(*(nominal.maps - exact)[40:-40, 40:-40].transpose(2, 0, 1))
    after = np.hypot(*(aligned.maps - exact)[40:-40, 40:-40].transpose(2, 0, 1))
    assert np.median(before) > 0.5 and 0.3 < shift < 1.5, (np.median(before), shift)
    assert np.median(after) < min(0.2, 0.35 * np.median(before)), (np.median(after), np.median(before))


def test_a_frame_without_texture_is_not_aligned():
    g = CameraGeometry(640, 360, 500.0, 319.5, 179.5)
    sky = np.full((90, 160), 170.0, np.float32) + np.random.default_rng(2).normal(0, 1.0, (90, 160)).astype(np.float32)
    warp = Warp.between(g, 0.3, 0.31)
    aligned, shift = residual_alignment(sky, sky[:, ::-1].copy(), warp, AlignConfig())
    assert shift == 0.0 and aligned is warp
