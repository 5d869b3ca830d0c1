"""The line-of-sight factor against its definition written out plainly, and against geometry known by hand."""

import casadi as ca
import numpy as np
import pytest
from scipy.special import expit
from segame_planner.model import penetration_depth, sight_line_visibility, sight_line_visibility_near
from segame_planner.site import parse_site
from segame_testing.sites import case_study_dict


def logsumexp(values: np.ndarray) -> float:
    top = np.max(values)
    return float(top + np.log(np.sum(np.exp(values - top))))


def visibility_by_definition(sensor, target, buildings, model) -> float:
    """docs/model.md's occlusion term written out plainly: every pair of faces' bound by its own loop, a log-sum-exp
    for the smooth max and min, V = prod_b (1 - sigmoid(s (depth - margin)))."""
    tau = model.occlusion_smoothing
    visibility = 1.0
    for b in buildings:
        c, q = b.b - b.A @ sensor, b.b - b.A @ target
        h = np.sqrt((c - q) ** 2 + tau**2)
        bounds = []
        for k in range(len(c)):
            for m in range(k, len(c)):
                w = 1.0 if m == k else h[m] / (h[k] + h[m])
                ends = np.array([w * c[k] + (1 - w) * c[m], w * q[k] + (1 - w) * q[m]])
                bounds.append(tau * logsumexp(ends / tau))
        depth = -tau * logsumexp(-np.array(bounds) / tau)
        visibility *= 1.0 - expit(model.occlusion_sharpness * (depth - model.occlusion_margin))
    return visibility


def depth_by_dense_sampling(sensors, targets, b, samples: int = 5001) -> np.ndarray:
    """The exact penetration depth by brute force: max over dense points p of each segment of min_k (b_k - A_k p)."""
    f = np.linspace(0.0, 1.0, samples)
    start, along = sensors @ b.A.T, (targets - sensors) @ b.A.T  # (lines, faces)
    inside = b.b[None, None, :] - start[:, None, :] - f[None, :, None] * along[:, None, :]
    return np.max(np.min(inside, axis=2), axis=1)


@pytest.fixture(scope="module")
def site():
    return parse_site(case_study_dict()).with_model(occlusion=True)


def test_visibility_is_its_definition_on_numpy_and_casadi(site):
    rng = np.random.default_rng(0)
    x0, x1, y0, y1 = site.bounds
    sensors = np.column_stack([rng.uniform(x0, x1, 150), rng.uniform(y0, y1, 150)])
    targets = np.column_stack([rng.uniform(x0, x1, 150), rng.uniform(y0, y1, 150)])
    expected = np.array([visibility_by_definition(s, t, site.buildings, site.model)
                         for s, t in zip(sensors, targets, strict=True)])
    assert np.sum(expected < 0.1) > 20 and np.sum(expected > 0.9) > 20  # both blocked and clear lines
    got = sight_line_visibility(sensors[:, 0], sensors[:, 1], targets[:, 0], targets[:, 1], site.buildings,
                                site.model)
    # 1 - sigmoid near 0 holds only absolute precision (about 1e-16) in either form
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-15)
    compiled = sight_line_visibility_near(sensors[:, 0], sensors[:, 1], targets[:, 0], targets[:, 1], site.buildings,
                                          site.model)
    np.testing.assert_allclose(compiled, expected, rtol=1e-10, atol=1e-15)
    s, z = ca.SX.sym("s", 2), ca.SX.sym("z", 2)
    symbolic = ca.Function("v", [s, z], [sight_line_visibility(s[0], s[1], z[0], z[1], site.buildings,
                                                               site.model, ca)])
    for i in range(0, 150, 10):
        assert float(symbolic(sensors[i], targets[i])) == pytest.approx(expected[i], rel=1e-10, abs=1e-15)


def test_a_building_in_the_way_blocks_and_one_beside_it_does_not():
    """A 10 m square between sensor and target, 60 m apart, the line through its middle reaches 5 m deep (margin
    0.5 m, slope 8 /m), so the sensor sees 1 - sigmoid(8 (5 - 0.5)) < 1e-4 of it. The same line 3 m beside the
    square: all of it (to 1e-3). A line clipping a corner for a 2.26 m chord (0.8 m deep at its middle, which
    8 samples 7.9 m apart stepped over) is blocked past half."""
    doc = case_study_dict()
    doc["model"] = {**doc.get("model", {}), "occlusion": True}
    doc["buildings"] = [{"id": "sq", "vertices": [[45, 45], [55, 45], [55, 55], [45, 55]]}]
    doc["sensors"] = [{"id": "o", "kind": "omni", "building": "sq"}]
    site = parse_site(doc)
    through = sight_line_visibility(20.0, 50.0, 80.0, 50.0, site.buildings, site.model)
    beside = sight_line_visibility(20.0, 58.0, 80.0, 58.0, site.buildings, site.model)
    assert through < 1e-4
    assert beside > 0.999
    corner = sight_line_visibility(20.0, 28.4, 70.0, 78.4, site.buildings, site.model)  # y = x + 8.4 past (45, 55)
    assert penetration_depth(20.0, 28.4, 70.0, 78.4, site.buildings[0], 1e-3) == pytest.approx(0.8, rel=1e-3)
    assert corner < 0.5


@pytest.mark.parametrize("tau", [1e-3, 0.1, 0.5])
def test_the_smoothed_depth_is_the_exact_depth_within_its_bounds(site, tau):
    """Against brute force (5001 points per line): D - tau ln(pairs) <= depth <= D + tau (1 + ln 2), and with
    tau -> 0 the closed form is the exact depth (brute force falls short by at most its spacing). Lines of every
    kind: through buildings, past their corners, grazing along their faces from a mount on a face,
    well clear of them."""
    rng = np.random.default_rng(1)
    worst_low = worst_high = 0.0
    for b in site.buildings:
        centre = b.vertices.mean(axis=0)
        sensors = centre + rng.uniform(-25.0, 25.0, (120, 2))
        targets = centre + rng.uniform(-25.0, 25.0, (120, 2))
        edge = np.roll(b.vertices, -1, axis=0) - b.vertices  # from a point on face 0 along it, slightly in and out
        mount = b.vertices[0] + 0.4 * edge[0]
        tilt = np.linspace(-0.05, 0.05, 21)
        direction = edge[0] / np.linalg.norm(edge[0])
        graze = mount + 40.0 * (direction[None, :] - tilt[:, None] * b.A[0][None, :])
        sensors = np.vstack([sensors, np.repeat(mount[None, :], len(tilt), axis=0)])
        targets = np.vstack([targets, graze])
        got = penetration_depth(sensors[:, 0], sensors[:, 1], targets[:, 0], targets[:, 1], b, tau)
        exact = depth_by_dense_sampling(sensors, targets, b)
        assert np.sum(exact > 0.5) > 10 and np.sum(exact < -0.5) > 10
        pairs = len(b.b) * (len(b.b) + 1) // 2
        worst_low = min(worst_low, float(np.min(got - exact)) / (tau * np.log(pairs)))
        resolution = np.linalg.norm(targets - sensors, axis=1) / 5000.0  # brute force's shortfall (slope <= 1)
        worst_high = max(worst_high, float(np.max(got - exact - resolution)) / (tau * (1.0 + np.log(2.0))))
        if tau == 1e-3:
            np.testing.assert_allclose(got, exact, atol=0.02)  # the dense sampling's own resolution: 70 m / 5000
    assert -1.0 <= worst_low and worst_high <= 1.0


def test_the_compiled_factor_leaves_out_only_what_rounds_away():
    """The compiled V leaves out buildings and pairs of faces below 2^-60: it equals the whole product of
    model.py to rounding, also beside a sliver of a building (a 2 deg tip: a line 1 m off the tip is 1 m from
    the polygon but only 0.02 m from the tip face's plane)."""
    doc = case_study_dict()
    doc["model"] = {**doc.get("model", {}), "occlusion": True}
    doc["map"] = {"x_min": 0.0, "x_max": 100.0, "y_min": 0.0, "y_max": 100.0}
    doc["buildings"] = [{"id": "sliver", "vertices": [[20, 40], [60, 40], [60, 41.4]]},
                        {"id": "square", "vertices": [[70, 70], [80, 70], [80, 80], [70, 80]]}]
    doc["sensors"] = [{"id": "o", "kind": "omni", "building": "square"}]
    site = parse_site(doc)
    rng = np.random.default_rng(3)
    sensors = np.column_stack([rng.uniform(0, 100, 4000), rng.uniform(0, 100, 4000)])
    targets = np.column_stack([rng.uniform(0, 100, 4000), rng.uniform(0, 100, 4000)])
    # and lines that graze the sliver's sharp tip at (20, 40) from 0 to 10 m off, along its long side
    off = np.linspace(0.0, 10.0, 2000)
    sensors = np.vstack([sensors, np.column_stack([np.full(2000, 0.0), 40.0 - off])])
    targets = np.vstack([targets, np.column_stack([np.full(2000, 100.0), 40.0 - off + 100.0 * 1.4 / 40.0])])
    whole = sight_line_visibility(sensors[:, 0], sensors[:, 1], targets[:, 0], targets[:, 1], site.buildings,
                                  site.model)
    near = sight_line_visibility_near(sensors[:, 0], sensors[:, 1], targets[:, 0], targets[:, 1], site.buildings,
                                      site.model)
    assert np.sum(whole < 0.5) > 100 and np.sum((whole > 1e-6) & (whole < 1.0 - 1e-6)) > 50
    np.testing.assert_allclose(near, whole, rtol=1e-13, atol=1e-15)  # 1 - sigmoid: absolute precision near 0
