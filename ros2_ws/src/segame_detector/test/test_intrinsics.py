"""The intrinsics file against an OpenCV calibration: a camera matrix from cv2.calibrateCamera, written into the
file as docs/detector.md says (hfov = 2 atan(w / 2 fx), principal point as K gives it), gives back the directions
that the calibrated camera saw. OpenCV centres pixels at integers; so does the detector."""

import math

import cv2
import numpy as np
import yaml
from segame_detector.intrinsics import CameraGeometry, load_intrinsics

WIDTH, HEIGHT, FOCAL, CX, CY = 1280, 720, 905.0, 642.3, 356.8  # the camera being calibrated


def calibrated_matrix() -> np.ndarray:
    rng = np.random.default_rng(3)
    board = np.array([[x * 0.05, y * 0.05, 0.0] for y in range(6) for x in range(9)], np.float32)
    truth = np.array([[FOCAL, 0, CX], [0, FOCAL, CY], [0, 0, 1]])
    object_points, image_points = [], []
    for _ in range(12):
        rvec = rng.uniform(-0.5, 0.5, 3)
        tvec = np.array([rng.uniform(-0.3, 0.1), rng.uniform(-0.2, 0.0), rng.uniform(0.8, 1.6)])
        uv, _ = cv2.projectPoints(board, rvec, tvec, truth, np.zeros(5))
        object_points.append(board)
        image_points.append((uv + rng.normal(0, 0.05, uv.shape)).astype(np.float32))
    flags = (cv2.CALIB_FIX_ASPECT_RATIO | cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2
             | cv2.CALIB_FIX_K3)
    _, k, _, _, _ = cv2.calibrateCamera(object_points, image_points, (WIDTH, HEIGHT), np.eye(3), np.zeros(5),
                                        flags=flags)
    return k


def test_a_calibrated_camera_matrix_loads_as_the_camera_it_calibrated(tmp_path):
    k = calibrated_matrix()
    assert abs(k[0, 2] - CX) < 0.5 and abs(k[1, 2] - CY) < 0.5  # the calibration itself recovers the camera
    path = tmp_path / "cam.yaml"
    path.write_text(yaml.safe_dump({"width": WIDTH, "height": HEIGHT,
                                    "hfov_by_zoom": [float(2 * math.atan(WIDTH / (2 * k[0, 0])))],
                                    "principal_point": [float(k[0, 2]), float(k[1, 2])]}))
    geometry = CameraGeometry.from_file(load_intrinsics(path))
    yaw = 0.7
    rng = np.random.default_rng(4)
    bearings, elevations = yaw + rng.uniform(-0.5, 0.5, 50), rng.uniform(-0.3, 0.3, 50)
    directions = np.column_stack([np.cos(elevations) * np.cos(bearings), np.cos(elevations) * np.sin(bearings),
                                  np.sin(elevations)])
    camera = directions @ geometry.rotation(yaw).T  # x right, y down, z forward
    # the pixels of the camera that the calibrated matrix describes, projected by OpenCV
    uv, _ = cv2.projectPoints(camera, np.zeros(3), np.zeros(3), k, np.zeros(5))
    uv = uv.reshape(-1, 2)
    got_b, got_e = geometry.bearing_elevation(uv, yaw)
    # 0.003 deg is 0.05 px: half a pixel of convention (w/2 for (w-1)/2) would be 0.03 deg
    np.testing.assert_allclose(np.degrees(got_b), np.degrees(bearings), atol=0.003)
    np.testing.assert_allclose(np.degrees(got_e), np.degrees(elevations), atol=0.003)


def test_the_lens_projects_as_opencv_projects():
    # the detector writes OpenCV's five-coefficient lens out (the warp's grid is projected every frame); OpenCV's
    # own projection of the same rays is the reference, for barrel, pincushion and decentred lenses
    rng = np.random.default_rng(11)
    xy = rng.uniform(-0.8, 0.8, (500, 2))
    for distortion in ((-0.05, 0.0, 1e-4, -1e-4, 0.0), (0.08, -0.02, -3e-4, 2e-4, 0.004), (-0.3, 0.1, 0.0, 0.0, -0.02)):
        geometry = CameraGeometry(WIDTH, HEIGHT, FOCAL, CX, CY, 0.0, distortion)
        uv, _ = cv2.projectPoints(np.column_stack([xy, np.ones(len(xy))]), np.zeros(3), np.zeros(3),
                                  geometry.matrix, np.asarray(distortion))
        np.testing.assert_allclose(geometry.distorted(xy), uv.reshape(-1, 2), atol=1e-6)
