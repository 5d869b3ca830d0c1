"""The line-of-sight factor against its definition written out plainly, and against geometry known by hand."""

import casadi as ca
import numpy as np
import pytest
from scipy.special import expit, logsumexp
from segame_planner.model import sight_line_visibility, sight_line_visibility_near
from segame_planner.site import parse_site
from segame_testing.sites import case_study_dict


def visibility_by_definition(sensor, target, buildings, model) -> float:
    """docs/model.md's occlusion term, sample by sample: depth_i = -eps ln sum_k exp((A_k p_i - b_k) / eps),
    deepest = eps ln sum_i exp(depth_i / eps), V = prod_b (1 - sigmoid(s (deepest - margin)))."""
    eps, n = model.boundary_epsilon, model.occlusion_samples
    samples = [sensor + (i + 1.0) / (n + 1.0) * (target - sensor) for i in range(n)]
    visibility = 1.0
    for b in buildings:
        depths = [-eps * logsumexp((b.A @ p - b.b) / eps) for p in samples]
        deepest = eps * logsumexp(np.array(depths) / eps)
        visibility *= 1.0 - expit(model.occlusion_sharpness * (deepest - model.occlusion_margin))
    return visibility


@pytest.fixture(scope="module")
def site():
    return parse_site(case_study_dict()).with_model(occlusion=True)


def test_visibility_is_its_definition_on_numpy_and_casadi(site):
    rng = np.random.default_rng(0)
    x0, x1, y0, y1 = site.bounds
    sensors = np.column_stack([rng.uniform(x0, x1, 300), rng.uniform(y0, y1, 300)])
    targets = np.column_stack([rng.uniform(x0, x1, 300), rng.uniform(y0, y1, 300)])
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
    for i in range(0, 300, 15):
        assert float(symbolic(sensors[i], targets[i])) == pytest.approx(expected[i], rel=1e-10, abs=1e-15)


def test_a_building_in_the_way_blocks_and_one_beside_it_does_not():
    """A 10 m square between sensor and target, 60 m apart, the line through its middle: of the 8 samples,
    x = 46.7 and 53.3 m fall inside, 1.7 m deep (margin 0.5 m, slope 8 /m), so the sensor sees
    1 - sigmoid(8 (1.7 - 0.5)) < 1e-4 of it. The same line 3 m beside the square: all of it (to 1e-3)."""
    doc = case_study_dict()
    doc["model"] = {**doc.get("model", {}), "occlusion": True}
    doc["buildings"] = [{"id": "sq", "vertices": [[45, 45], [55, 45], [55, 55], [45, 55]]}]
    doc["sensors"] = [{"id": "o", "kind": "omni", "building": "sq"}]
    site = parse_site(doc)
    through = sight_line_visibility(20.0, 50.0, 80.0, 50.0, site.buildings, site.model)
    beside = sight_line_visibility(20.0, 58.0, 80.0, 58.0, site.buildings, site.model)
    assert through < 1e-4
    assert beside > 0.999


def test_the_compiled_factor_leaves_out_only_what_rounds_away():
    """The compiled V leaves out buildings, samples and faces below 2^-60: it equals the whole product of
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
