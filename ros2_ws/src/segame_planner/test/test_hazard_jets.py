"""The closed-form hazard derivatives against CasADi's automatic derivatives of model.py's J.

The site mixes a triangle, squares and a pentagon, so buildings of several face counts are
exercised, and the sight lines cross buildings, so the occlusion factor is neither 0 nor 1 throughout.
"""

import functools

import casadi as ca
import numpy as np
import pytest
from segame_planner.attacker import path_hazard_expression
from segame_planner.defender import random_placement
from segame_planner.hazard_callbacks import HazardTerms
from segame_planner.hazard_jets import POINTS, SENSORS, hazard_jets
from segame_planner.kernels import Faces
from segame_planner.model import hazard_per_sensor, headings, sensor_constants
from segame_planner.site import parse_site
from segame_testing.sites import case_study_dict


@functools.cache
def mixed_site(occlusion: bool):
    doc = case_study_dict()
    doc["model"] = {**doc["model"], "occlusion": occlusion}
    doc["attacker"]["steps"] = 12 if occlusion else 30  # few steps keep CasADi's symbolic Hessian of J quick
    doc["buildings"][0]["vertices"] = [[20, 15], [35, 15], [28, 30]]  # triangle
    doc["buildings"][3]["vertices"] = [[45, 42], [55, 38], [63, 46], [58, 57], [46, 55]]  # pentagon
    return parse_site(doc)


@functools.cache
def automatic_function(occlusion: bool) -> ca.Function:
    """J's gradients in the path's steps 0..N-1 and in the positions, and both full Hessians (built once; MX
    graphs, which CasADi differentiates in a third of the time it takes to expand the SX expression)."""
    site = mixed_site(occlusion)
    N, M = site.mission.steps, len(site.sensors)
    Z, X = ca.MX.sym("Z", N, 2), ca.MX.sym("X", M, 2)
    J = path_hazard_expression(Z[:, 0], Z[:, 1], X, site)
    z, x = ca.vec(Z), ca.vec(X)
    (hz, gz), (hx, gx) = ca.hessian(J, z), ca.hessian(J, x)
    return ca.Function("f", [z, x], [gz, gx, hz, hx])


def diagonal_blocks(h: np.ndarray, n: int) -> np.ndarray:
    """The 2x2 blocks (x_k, y_k) of a Hessian over [x_1..x_n, y_1..y_n]; asserts nothing lies outside them."""
    blocks = np.array([[[h[k, k], h[k, n + k]], [h[n + k, k], h[n + k, n + k]]] for k in range(n)])
    outside = h.copy()
    for k in range(n):
        outside[[k, k, n + k, n + k], [k, n + k, k, n + k]] = 0.0
    assert np.max(np.abs(outside)) <= 1e-14 * np.max(np.abs(h))  # J separates over steps and over sensors
    return blocks


def automatic(site, path, positions):
    """J's gradient in the path and in the positions, and the 2x2 diagonal blocks of both Hessians."""
    N, M = site.mission.steps, len(site.sensors)
    f = automatic_function(site.model.occlusion)
    gz, gx, hz, hx = (np.array(v) for v in f(path[:N].T.ravel(), positions.T.ravel()))
    return gz.reshape(2, N).T, gx.reshape(2, M).T, diagonal_blocks(hz, N), diagonal_blocks(hx, M)


def random_pair(site, seed):
    rng = np.random.default_rng(seed)
    positions = random_placement(site, rng)
    line = np.linspace(site.mission.start, site.mission.goal, site.mission.steps + 1)
    path = line + rng.normal(0.0, 10.0, line.shape)
    path[0], path[-1] = site.mission.start, site.mission.goal  # the attacker's fixed ends
    return path, positions


@pytest.mark.parametrize("occlusion", [True, False])
@pytest.mark.parametrize("seed", range(3))
def test_closed_form_matches_automatic_derivatives(occlusion, seed):
    site = mixed_site(occlusion)
    path, positions = random_pair(site, seed)
    consts = sensor_constants(site)
    cos_h, sin_h = headings(consts, site.mission.step_times[:-1])
    points = path[:-1]
    gz, gx, hz, hx = automatic(site, path, positions)
    faces = Faces.of(site.buildings, site.model)
    for wrt, hess in ((POINTS, hz), (SENSORS, hx)):
        jets = hazard_jets(points, cos_h, sin_h, positions, consts, site, faces, wrt)
        expected_value = hazard_per_sensor(path, positions, site)
        # far outside a field of view Psi = (1 + tanh) / 2 cancels: below 1e-15 of the largest term, only rounding
        np.testing.assert_allclose(jets.value, expected_value, rtol=1e-12, atol=1e-15 * np.max(expected_value))
        for got, expected in ((jets.grad_points, gz), (jets.grad_sensors, gx), (jets.hess, hess)):
            scale = np.max(np.abs(expected))
            assert scale > 1e-6  # not a comparison of zeros
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-11 * scale)


def test_sight_lines_are_partly_blocked():
    """The comparison above covers the occlusion term where it matters: some lines blocked, some clear."""
    from segame_planner.model import sight_line_visibility

    site = mixed_site(True)
    path, positions = random_pair(site, 0)
    v = sight_line_visibility(positions[:, 0:1], positions[:, 1:2], path[None, :-1, 0], path[None, :-1, 1],
                              site.buildings, site.model)
    assert np.mean(v < 0.1) > 0.05 and np.mean(v > 0.9) > 0.1 and np.mean((v > 0.1) & (v < 0.9)) > 0.005


@pytest.mark.parametrize("role", [POINTS, SENSORS])
def test_callbacks_hand_casadi_the_closed_form(role):
    """Through CasADi's own differentiation of the callback (as IPOPT's gradient is built) and the blocks."""
    site = mixed_site(True)
    path, positions = random_pair(site, 1)
    N, M = site.mission.steps, len(site.sensors)
    terms = HazardTerms(site, role)
    x, p = ca.MX.sym("x", terms.n_x), ca.MX.sym("p", terms.n_p)
    J = terms.objective(x, p)
    f = ca.Function("f", [x, p], [J, ca.gradient(J, x), ca.gradient(J, p), terms.hessian_blocks(x, p)])
    gz, gx, hz, hx = automatic(site, path, positions)
    if role == POINTS:
        value, in_x, in_p, hess = f(path[1:-1].T.ravel(), positions.T.ravel())
        expected_x, expected_p, blocks, n = gz[1:], gx, hz[1:], N - 1
    else:
        value, in_x, in_p, hess = f(positions.T.ravel(), path.T.ravel())
        expected_x, expected_p, blocks, n = gx, np.vstack([gz, [0.0, 0.0]]), hx, M
    assert float(value) == pytest.approx(np.sum(hazard_per_sensor(path, positions, site)), rel=1e-12)
    np.testing.assert_allclose(np.array(in_x).reshape(2, -1).T, expected_x, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(np.array(in_p).reshape(2, -1).T, expected_p, rtol=1e-10, atol=1e-14)
    hess = np.array(ca.densify(hess))
    got = np.array([[[hess[k, k], hess[k, n + k]], [hess[n + k, k], hess[n + k, n + k]]] for k in range(n)])
    np.testing.assert_allclose(got, blocks, rtol=1e-10, atol=1e-14)
