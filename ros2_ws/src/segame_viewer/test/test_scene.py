"""The viewer core's geometry, against closed forms computed another way."""

import math

import numpy as np
import pytest
from segame_viewer.scene import ellipsoid_axes, ray_end, wedge_outline


def rotation(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_wedge_outline_spans_the_field_of_view_at_the_pan():
    x, y, z, pan, fov, reach = 3.0, -2.0, 4.0, math.radians(170), math.radians(30), 25.0
    outline = wedge_outline(x, y, z, pan, fov, reach, segments=6)
    assert outline[0] == outline[-1] == (x, y, z)
    arc = np.array(outline[1:-1]) - (x, y, z)
    assert np.allclose(np.hypot(arc[:, 0], arc[:, 1]), reach)
    angles = np.unwrap(np.arctan2(arc[:, 1], arc[:, 0]))
    assert angles[0] == pytest.approx(pan - fov / 2) and angles[-1] == pytest.approx(pan + fov / 2)
    assert np.all(np.diff(angles) > 0), "the arc runs counter-clockwise"


def test_ray_end_is_at_its_length_along_bearing_and_elevation():
    origin = np.array([1.0, 2.0, 3.0])
    end = np.array(ray_end(origin, math.radians(-120), math.radians(10), 40.0))
    d = end - origin
    assert np.linalg.norm(d) == pytest.approx(40.0)
    assert math.atan2(d[1], d[0]) == pytest.approx(math.radians(-120))
    assert math.asin(d[2] / 40.0) == pytest.approx(math.radians(10))


def test_ellipsoid_reproduces_its_covariance():
    a = np.array([[2.0, 0.3, -0.5], [0.1, 1.0, 0.4], [0.2, -0.3, 0.5]])
    cov = a @ a.T
    sizes, q = ellipsoid_axes(cov, sigmas=2.0)
    r = rotation(q)
    assert np.allclose(r @ r.T, np.eye(3)) and np.linalg.det(r) == pytest.approx(1.0)
    sigma = np.array(sizes) / (2 * 2.0)
    assert np.allclose(r @ np.diag(sigma ** 2) @ r.T, cov)
