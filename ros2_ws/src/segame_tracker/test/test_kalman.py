"""The constant-velocity filter against closed forms."""

import numpy as np
from segame_tracker import kalman
from segame_tracker.geometry import angles


def test_filter_equals_the_least_squares_line_without_process_noise():
    """q = 0 and a diffuse prior: after position measurements z_k = p0 + v t_k + noise (each axis, sigma),
    the filter's state is the least squares line at the last time, and its covariance sigma^2 (A^T A)^-1."""
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0.0, 5.0, 12))
    sigma = 0.3
    truth_p, truth_v = np.array([1.0, -2.0, 5.0]), np.array([0.7, 0.2, -0.1])
    z = truth_p + np.outer(t, truth_v) + sigma * rng.standard_normal((len(t), 3))
    x, p = np.zeros(6), 1e10 * np.eye(6)
    h = np.hstack((np.eye(3), np.zeros((3, 3))))
    r = sigma ** 2 * np.eye(3)
    last = 0.0
    for tk, zk in zip(t, z, strict=True):
        x, p = kalman.predict(x, p, tk - last, 0.0)
        x, p, _ = kalman.update_linear(x, p, zk, h, r)
        last = tk
    design = np.stack((np.ones_like(t), t - t[-1]), axis=1)
    coef, *_ = np.linalg.lstsq(design, z, rcond=None)  # rows: position at t[-1], velocity
    assert np.allclose(x[0:3], coef[0], atol=1e-6)
    assert np.allclose(x[3:6], coef[1], atol=1e-6)
    closed = sigma ** 2 * np.linalg.inv(design.T @ design)
    for axis in range(3):
        block = p[np.ix_([axis, axis + 3], [axis, axis + 3])]
        assert np.allclose(block, closed, rtol=1e-6)


def test_process_noise_is_the_continuous_model():
    """Predicting over dt in one step or in two halves gives the same covariance only for the
    continuous white-acceleration Q (the piecewise-constant model's dt^4/4 would not)."""
    p0 = np.diag([1.0, 2.0, 3.0, 0.4, 0.5, 0.6])
    _, one = kalman.predict(np.zeros(6), p0, 0.8, 0.3)
    _, half = kalman.predict(np.zeros(6), p0, 0.4, 0.3)
    _, two = kalman.predict(np.zeros(6), half, 0.4, 0.3)
    assert np.allclose(one, two, rtol=1e-12)


def test_angle_update_on_a_linear_case_matches_the_linear_update():
    """Far away and along +x a bearing and an elevation measure y / r and z / r: the angle update then
    agrees with the linear update of y and z scaled by the range."""
    origin = np.zeros(3)
    x = np.array([1000.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    p = np.diag([1.0, 4.0, 9.0, 1.0, 1.0, 1.0])
    z = np.array([0.001, -0.002])
    r = np.diag([1e-6, 4e-6])
    xa, pa, nis = kalman.update_angles(x, p, origin, z, r)
    h = np.zeros((2, 6))
    h[0, 1] = h[1, 2] = 1e-3
    xl, pl, nis_l = kalman.update_linear(x, p, z, h, r)
    assert np.allclose(xa, xl, atol=1e-5)
    assert np.allclose(pa, pl, rtol=1e-4)
    assert abs(nis - nis_l) < 1e-4 * nis_l


def test_vectorised_gate_equals_one_by_one():
    rng = np.random.default_rng(5)
    origin = np.array([2.0, 3.0, 4.0])
    xs = np.concatenate((rng.uniform(-30, 30, (7, 3)) + [0, 0, 40], rng.normal(0, 1, (7, 3))), axis=1)
    a = rng.normal(0, 1, (7, 6, 6))
    ps = np.einsum("nij,nkj->nik", a, a) + 0.1 * np.eye(6)
    dts = rng.uniform(0, 0.5, 7)
    z = angles(xs[0:1, 0:3], origin)[0] + 0.01
    r = np.diag([1e-4, 2e-4])
    nis = kalman.gate_angles(xs, ps, dts, 0.7, origin, z, r)
    for i in range(7):
        x, p = kalman.predict(xs[i], ps[i], dts[i], 0.7)
        _, _, one = kalman.update_angles(x, p, origin, z, r, iterations=1)
        assert abs(nis[i] - one) < 1e-9 * max(1.0, one)
