"""The paper's analytic gradients agree with CasADi's automatic derivatives used by the solvers."""

import casadi as ca
import numpy as np
import pytest
from segame_planner.attacker import path_hazard_expression, separable_hessian
from segame_planner.defender import random_placement
from segame_planner.model import boundary_residual, cumulative_hazard
from segame_planner.site import parse_site
from segame_planner.stationarity import attacker_gradient, boundary_residual_gradient, defender_gradient
from segame_testing.sites import case_study_dict


@pytest.fixture(scope="module")
def site():
    return parse_site(case_study_dict())


def _ad_gradients(site, path, positions):
    N, M = site.mission.steps, len(site.sensors)
    Z = ca.SX.sym("Z", N + 1, 2)
    X = ca.SX.sym("X", M, 2)
    J = path_hazard_expression(Z[:N, 0], Z[:N, 1], X, site)
    f = ca.Function("f", [Z, X], [J, ca.jacobian(J, ca.vec(Z)), ca.jacobian(J, ca.vec(X))])
    value, gz, gx = f(path, positions)
    return float(value), np.array(gz).reshape(2, N + 1).T, np.array(gx).reshape(2, M).T


@pytest.mark.parametrize("seed", range(5))
def test_analytic_gradients_match_automatic_derivatives(site, seed):
    rng = np.random.default_rng(seed)
    positions = random_placement(site, rng)
    # random path near the sensors, so FOV and decay terms are all active
    path = np.cumsum(rng.normal(0.0, 1.5, (site.mission.steps + 1, 2)), axis=0) + rng.uniform(20, 80, 2)
    value, gz, gx = _ad_gradients(site, path, positions)
    assert value == pytest.approx(cumulative_hazard(path, positions, site), rel=1e-12)
    assert np.max(np.abs(gz)) > 1e-6  # the comparison is not between two zeros
    np.testing.assert_allclose(attacker_gradient(path, positions, site), gz, rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(defender_gradient(path, positions, site), gx, rtol=1e-5, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_boundary_residual_gradient_matches(site, seed):
    rng = np.random.default_rng(seed)
    b = site.buildings[seed]
    x = ca.SX.sym("x", 2)
    R = boundary_residual(x[0], x[1], b, 0.5, ca)
    grad = ca.Function("g", [x], [ca.gradient(R, x)])
    for _ in range(10):
        p = b.vertices.mean(axis=0) + rng.normal(0, 8, 2)
        np.testing.assert_allclose(boundary_residual_gradient(p, b.A, b.b, 0.5), np.array(grad(p)).ravel(),
                                   rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("occlusion", [False, True])
def test_separable_hessian_is_the_whole_hessian(site, occlusion):
    """The NLPs' block Hessian of J equals CasADi's full one, in the waypoints and in the sensors."""
    site = site.with_model(occlusion=occlusion)
    rng = np.random.default_rng(7)
    N, M = site.mission.steps, len(site.sensors)
    path = np.cumsum(rng.normal(0.0, 1.5, (N + 1, 2)), axis=0) + rng.uniform(20, 80, 2)
    positions = random_placement(site, rng)
    Z = ca.MX.sym("Z", N, 2)  # the steps that carry hazard
    X = ca.MX.sym("X", M, 2)
    J = path_hazard_expression(Z[:, 0], Z[:, 1], X, site)
    for x in (ca.vec(Z), ca.vec(X)):
        f = ca.Function("h", [Z, X], [separable_hessian(J, x), ca.hessian(J, x)[0]])
        blocks, whole = (np.array(ca.densify(v)) for v in f(path[:N], positions))
        assert np.max(np.abs(whole)) > 1e-6
        np.testing.assert_allclose(blocks, whole, rtol=1e-9, atol=1e-14)
