"""Triangulation against closed forms, and its covariance against the scatter of noisy fits."""

import math

import numpy as np
import pytest
from scipy import stats
from segame_tracker.geometry import Ray, angle_jacobian, angles, chi2_quantile, triangulate


def exact_ray(origin, point, sb=0.01, se=0.005):
    b, e = angles(np.asarray(point, float)[None], np.asarray(origin, float))[0]
    return Ray(np.asarray(origin, float), float(b), float(e), sb, se)


def test_two_exact_rays_meet_at_the_point():
    point = np.array([12.0, -7.0, 9.0])
    fit = triangulate([exact_ray([0, 0, 4], point), exact_ray([30, 5, 3], point)])
    assert np.allclose(fit.position, point, atol=1e-9)
    assert fit.chi2 < 1e-15
    assert np.all(fit.ranges > 0)


def test_covariance_of_two_perpendicular_rays_is_the_closed_form():
    # A on -x looks along +x, B on -y along +y, both at range 10 m to the origin, level: A's bearing
    # measures y (sigma 10 sa), B's measures x (10 sb), both elevations measure z
    sa, sb, ea, eb = 0.01, 0.02, 0.004, 0.003
    a = exact_ray([-10, 0, 0], [0, 0, 0], sa, ea)
    b = exact_ray([0, -10, 0], [0, 0, 0], sb, eb)
    cov = triangulate([a, b]).covariance
    expected = np.diag([(10 * sb) ** 2, (10 * sa) ** 2, 100.0 / (1 / ea ** 2 + 1 / eb ** 2)])
    assert np.allclose(cov, expected, rtol=1e-9, atol=1e-15)


def test_parallel_rays_do_not_triangulate():
    assert triangulate([exact_ray([0, 0, 0], [10, 0, 0]), exact_ray([-5, 0, 0], [10, 0, 0])]) is None


def test_jacobian_matches_finite_differences():
    origin = np.array([1.0, 2.0, 3.0])
    p = np.array([-4.0, 9.0, 7.5])
    jac = angle_jacobian(p[None], origin)[0]
    step = 1e-6
    numeric = np.stack([(angles((p + step * e)[None], origin)[0] - angles((p - step * e)[None], origin)[0]) / (2 * step)
                        for e in np.eye(3)], axis=1)
    assert np.allclose(jac, numeric, atol=1e-8)


def _noisy_fits(rng, runs=3000):
    point = np.array([20.0, 15.0, 8.0])
    origins = [np.array([0.0, 0.0, 4.0]), np.array([35.0, 0.0, 4.0]), np.array([10.0, 40.0, 4.0])]
    sigmas = [(0.008, 0.002), (0.012, 0.003), (0.006, 0.004)]
    errors, covs = [], []
    for _ in range(runs):
        rays = []
        for o, (sb, se) in zip(origins, sigmas, strict=True):
            r = exact_ray(o, point, sb, se)
            rays.append(Ray(o, r.bearing + sb * rng.standard_normal(), r.elevation + se * rng.standard_normal(), sb,
                            se))
        fit = triangulate(rays)
        errors.append(fit.position - point)
        covs.append(fit.covariance)
    return np.array(errors), np.array(covs)


@pytest.fixture(scope="module")
def noisy_fits():
    return _noisy_fits(np.random.default_rng(1))


@pytest.mark.parametrize("scale", [1.0, 0.5, 2.0])
def test_covariance_matches_the_scatter_and_a_misscaled_one_fails(noisy_fits, scale):
    """Mean NEES of 3000 noisy three-ray fits lies in its chi-square band (99.9%, 3000 x 3 dof: 2.86-3.15);
    the same errors judged by half or twice the covariance fall outside it."""
    errors, covs = noisy_fits
    nees = np.einsum("ni,nij,nj->n", errors, np.linalg.inv(scale * covs), errors)
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], 3 * len(nees)) / len(nees)
    inside = lo <= float(np.mean(nees)) <= hi
    assert inside == (scale == 1.0), float(np.mean(nees))


def test_chi2_quantiles():
    assert chi2_quantile(0.95, 2) == pytest.approx(5.991464547, rel=1e-9)
    assert chi2_quantile(0.95, 1) == pytest.approx(3.841458821, rel=1e-9)
    assert chi2_quantile(0.999, 1) == pytest.approx(10.82756617, rel=1e-9)
    with pytest.raises(ValueError):
        chi2_quantile(0.9, 3)
    assert math.isfinite(chi2_quantile(1e-9, 1))
