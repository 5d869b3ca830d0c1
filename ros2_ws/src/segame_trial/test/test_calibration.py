import math

import numpy as np
import pytest
from segame_planner.cli import resolve_site
from segame_planner.model import sensor_constants, sensor_hazard
from segame_planner.site import load_site
from segame_trial.calibration import (
    Camera,
    FrameRecord,
    Trials,
    detection_per_step,
    fit_model,
    fold_into_steps,
)

TRUE = {"peak_detection": 0.35, "decay_at_range": 0.15, "fov_sharpness": 6.0, "sigma": 0.01}
START = {"peak_detection": 0.05, "decay_at_range": 0.5, "fov_sharpness": 2.0, "sigma": 0.01}
RANGE, FOV = 60.0, math.radians(50.0)


def written_out_k(d, gamma, p):
    """docs/model.md's K, written here from the formulas rather than through the code under test."""
    alpha = (1.0 / p["decay_at_range"] - 1.0) / RANGE**2
    c = p["fov_sharpness"] / (1.0 - math.cos(FOV / 2.0))
    psi = 1.0 / (1.0 + np.exp(-c * (np.cos(gamma) - math.cos(FOV / 2.0))))
    return p["peak_detection"] * (1.0 / (alpha * d**2 + 1.0) + p["sigma"]) / (1.0 + p["sigma"]) * psi


def drawn_trials(n: int, seed: int) -> Trials:
    rng = np.random.default_rng(seed)
    d = rng.uniform(2.0, 2.5 * RANGE, n)
    gamma = rng.uniform(0.0, 1.3 * FOV / 2.0, n)
    hit = (rng.random(n) < written_out_k(d, gamma, TRUE)).astype(float)
    return Trials(np.full(n, RANGE), np.full(n, FOV), np.ones(n, bool), d, gamma, hit)


def test_known_parameters_are_recovered_within_their_standard_errors():
    fit = fit_model(drawn_trials(20_000, seed=11), START)
    assert fit.converged
    for name in ("peak_detection", "decay_at_range", "fov_sharpness"):
        se = fit.standard_errors[name]
        assert 0 < se < 0.2 * TRUE[name], (name, se)
        assert abs(fit.params[name] - TRUE[name]) < 3 * se, (name, fit.params[name], se)
    assert fit.log_likelihood > fit.null_log_likelihood + 100
    assert min(fit.chi_square_p.values()) > 0.001
    for b in fit.tables["predicted"]:
        assert abs(b.observed - b.predicted) < 4 * math.sqrt(b.predicted * (1 - b.predicted) / b.trials) + 1e-3


def test_standard_errors_match_the_spread_over_independent_records():
    fits = [fit_model(drawn_trials(4_000, seed=s), START) for s in range(6)]
    spread = np.std([f.params["peak_detection"] for f in fits], ddof=1)
    mean_se = np.mean([f.standard_errors["peak_detection"] for f in fits])
    assert 0.5 < spread / mean_se < 2.0


def test_a_wrong_model_shows_in_the_goodness_of_fit():
    trials = drawn_trials(20_000, seed=3)
    sharp_fov = Trials(trials.range_m, trials.fov, np.zeros_like(trials.directional), trials.distance,
                       trials.off_axis, trials.hit)  # fitted as if omni: the FOV edge cannot be followed
    fit = fit_model(sharp_fov, START)
    assert fit.chi_square_p["off_axis"] < 1e-6


def test_the_fitted_formula_is_the_planners():
    site = load_site(resolve_site("case_study"))
    consts = sensor_constants(site)
    j = next(i for i, s in enumerate(site.sensors) if s.directional)
    sensor = site.sensors[j]
    p = {n: getattr(site.model, n) for n in ("peak_detection", "decay_at_range", "fov_sharpness", "sigma")}
    rng = np.random.default_rng(0)
    d = rng.uniform(5.0, 2 * sensor.range, 50)  # the planner adds 1e-6 m^2 under its bearing's square root
    gamma = rng.uniform(0.0, sensor.fov, 50)
    # a sensor at the origin heading +x: target at distance d, angle gamma off the heading
    planner_k = -np.expm1(-sensor_hazard(d * np.cos(gamma), d * np.sin(gamma), 0.0, 0.0, 1.0, 0.0, j, consts, site))
    trials = Trials(np.full(50, sensor.range), np.full(50, sensor.fov), np.ones(50, bool), d, gamma, np.zeros(50))
    np.testing.assert_allclose(detection_per_step(trials, p), planner_k, rtol=1e-5)


def test_frames_fold_into_steps_a_hit_when_any_frame_hit():
    cams = {"a": Camera(RANGE, FOV)}
    frames = [FrameRecord("a", 0.0 + 0.1 * i, 10.0 + i, 0.1, i == 3) for i in range(10)]  # 1 s at 10 fps
    trials = fold_into_steps(frames, cams, dt=0.5)
    assert trials.hit.tolist() == [1.0, 0.0]
    assert trials.distance.tolist() == [10.0, 15.0]
    with pytest.raises(ValueError, match="camera_id"):
        fold_into_steps([FrameRecord("b", 0.0, 1.0, 0.0, True)], cams, dt=0.5)


def test_standard_errors_equal_the_expected_information_in_the_sites_own_parameters():
    """Fisher information I = sum dK dK^T / (K (1 - K)), dK by central differences in p0, q, k themselves: no
    logit/log coordinates and no delta method, so it checks both."""
    trials = drawn_trials(20_000, seed=11)
    fit = fit_model(trials, START)
    names = ("peak_detection", "decay_at_range", "fov_sharpness")
    k = detection_per_step(trials, fit.params)
    grads = []
    for n in names:
        h = 1e-6 * fit.params[n]
        up, down = dict(fit.params), dict(fit.params)
        up[n] += h
        down[n] -= h
        grads.append((detection_per_step(trials, up) - detection_per_step(trials, down)) / (2 * h))
    g = np.array(grads)
    info = (g / (k * (1 - k))) @ g.T
    expected_se = np.sqrt(np.diag(np.linalg.inv(info)))
    for n, se in zip(names, expected_se, strict=True):
        assert fit.standard_errors[n] == pytest.approx(se, rel=0.12), n


def test_a_record_that_pushes_a_parameter_past_the_site_schema_leaves_it_at_its_bound_and_loads():
    # every step a hit, close and on axis: the likelihood grows as p0 -> 1, past the schema's 0.999
    from segame_planner.site import parse_model
    from segame_trial.calibrate_cli import fit_document
    from segame_trial.calibration import schema_bounds

    n = 400
    rng = np.random.default_rng(2)
    trials = Trials(np.full(n, RANGE), np.full(n, FOV), np.ones(n, bool), rng.uniform(1.0, 3.0, n),
                    rng.uniform(0.0, 0.1, n), np.ones(n))
    fit = fit_model(trials, START)
    assert schema_bounds("peak_detection") == (1e-9, 0.999)
    assert fit.at_bound.get("peak_detection") == "upper", fit.at_bound
    assert fit.params["peak_detection"] == pytest.approx(0.999, abs=1e-9)
    assert "peak_detection" not in fit.standard_errors
    model = parse_model(fit_document(fit)["model"])  # what a site file's `model:` takes, unchanged
    for name in ("peak_detection", "decay_at_range", "fov_sharpness", "sigma"):
        lo, hi = schema_bounds(name)
        assert lo <= getattr(model, name) <= hi, name


def test_a_fit_inside_the_schema_reports_no_bound():
    fit = fit_model(drawn_trials(4_000, seed=5), START)
    assert fit.at_bound == {}
    assert set(fit.standard_errors) == {"peak_detection", "decay_at_range", "fov_sharpness"}
