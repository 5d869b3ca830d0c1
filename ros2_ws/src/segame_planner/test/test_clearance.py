"""The building clearance bound: a true lower bound, and its closed-form derivatives are the exact ones."""

import casadi as ca
import numpy as np
import pytest
from segame_planner.attacker import AttackerNlp
from segame_planner.clearance import nearest_building_bound
from segame_planner.defender import random_placement
from segame_planner.montecarlo.scenario import scenario

EPS, TEMPERATURE = 0.5, 0.125


@pytest.fixture(scope="module")
def site():
    return scenario(2)


@pytest.fixture(scope="module")
def points(site):
    """Points around and between the buildings, some inside them."""
    rng = np.random.default_rng(0)
    centres = np.array([b.vertices.mean(axis=0) for b in site.buildings])
    pairs = (centres[:, None] + centres[None]) / 2.0
    return np.vstack([centres + rng.normal(0.0, 6.0, centres.shape), pairs.reshape(-1, 2)])


def test_bound_is_below_the_nearest_building_distance_and_close_to_it(site, points):
    u = nearest_building_bound(points[:, 0], points[:, 1], site.buildings, EPS, TEMPERATURE).value
    nearest = np.min([b.signed_distance(points) for b in site.buildings], axis=0)
    slack = EPS * np.log(max(len(b.A) for b in site.buildings)) + TEMPERATURE * np.log(len(site.buildings))
    assert np.all(u <= nearest + 1e-12)
    assert np.all(u >= nearest - slack - 1e-9)


def test_closed_form_derivatives_match_finite_differences(site, points):
    def terms(p):
        return nearest_building_bound(p[:, 0], p[:, 1], site.buildings, EPS, TEMPERATURE)

    t = terms(points)
    h = 1e-5
    ex, ey = np.array([h, 0.0]), np.array([0.0, h])
    np.testing.assert_allclose((terms(points + ex).value - terms(points - ex).value) / (2 * h), t.grad_x, atol=1e-7)
    np.testing.assert_allclose((terms(points + ey).value - terms(points - ey).value) / (2 * h), t.grad_y, atol=1e-7)
    np.testing.assert_allclose((terms(points + ex).grad_x - terms(points - ex).grad_x) / (2 * h), t.hess_xx, atol=1e-5)
    np.testing.assert_allclose((terms(points + ey).grad_x - terms(points - ey).grad_x) / (2 * h), t.hess_xy, atol=1e-5)
    np.testing.assert_allclose((terms(points + ey).grad_y - terms(points - ey).grad_y) / (2 * h), t.hess_yy, atol=1e-5)
    assert np.max(np.abs(t.hess_xx)) > 1e-2  # the test points do sit where the bound is curved


def test_attacker_nlp_hands_ipopt_the_exact_lagrangian_hessian_and_jacobian(site):
    """The closed-form hess_lag and jac_g given to IPOPT equal CasADi's automatic ones of the same NLP."""
    nlp = AttackerNlp(site)
    solver = nlp._solver
    oracle = solver.oracle()  # (x, p) -> (f, g) exactly as built
    x, p = ca.MX.sym("x", oracle.size1_in(0)), ca.MX.sym("p", oracle.size1_in(1))
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", oracle.size1_out(1))
    f, g = oracle(x, p)
    automatic_hess = ca.Function("h", [x, p, lam_f, lam_g], [ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0])])
    automatic_jac = ca.Function("j", [x, p], [ca.jacobian(g, x)])
    rng = np.random.default_rng(1)
    positions = random_placement(site, rng)
    for _ in range(3):
        path = np.vstack([site.mission.start, rng.uniform(20.0, 130.0, (site.mission.steps - 1, 2)), site.mission.goal])
        xv = nlp._pack(path)
        pv = np.concatenate([positions.T.ravel(), xv + rng.normal(0.0, 1.0, xv.shape), [1e-3]])
        lf, lg = 0.7, rng.uniform(0.0, 2.0, oracle.size1_out(1))
        given = np.array(ca.densify(solver.get_function("nlp_hess_l")(xv, pv, lf, lg)))
        expected = np.array(ca.densify(automatic_hess(xv, pv, lf, lg)))
        np.testing.assert_allclose(given, expected, rtol=1e-9, atol=1e-9 * np.max(np.abs(expected)))
        given_jac = solver.get_function("nlp_jac_g")(xv, pv)
        np.testing.assert_allclose(np.array(ca.densify(given_jac[1])), np.array(ca.densify(automatic_jac(xv, pv))),
                                   rtol=1e-9, atol=1e-12)
