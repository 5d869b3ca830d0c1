"""Property-based fuzzing of every file and request parser of the planner: whatever comes in, the only
exception that leaves is SiteError with a one-line message naming a field."""

import json
import math

import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from segame_common.bounded_load import load_json, load_yaml
from segame_planner.montecarlo.scenario import ScenarioRanges
from segame_planner.options import parse_options
from segame_planner.site import MAX_SITE_BYTES, SiteError, load_site, parse_site
from segame_planner.solution_io import read_solution
from segame_testing.sites import case_study_dict, tiny_site_dict

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                         HealthCheck.function_scoped_fixture])
scalars = st.one_of(st.none(), st.booleans(), st.integers(min_value=-10**500, max_value=10**500),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=8), inner, max_size=4)),
                      max_leaves=20)


def one_line_site_error(call) -> None:
    try:
        call()
    except SiteError as exc:
        assert exc.field and "\n" not in str(exc), repr(str(exc))


def mutate(doc, path, value):
    """Set doc[path...] = value for a path into the nested document (clipped to what exists)."""
    target = doc
    for key in path[:-1]:
        if isinstance(target, dict) and target:
            target = target[sorted(target, key=str)[key % len(target)]]
        elif isinstance(target, list) and target:
            target = target[key % len(target)]
        else:
            return doc
    if isinstance(target, dict) and target:
        target[sorted(target, key=str)[path[-1] % len(target)]] = value
    elif isinstance(target, list) and target:
        target[path[-1] % len(target)] = value
    return doc


@FUZZ
@given(path=st.lists(st.integers(min_value=0, max_value=50), min_size=1, max_size=5), value=values)
def test_site_with_one_field_replaced(path, value):
    one_line_site_error(lambda: parse_site(mutate(case_study_dict(), path, value)))


@FUZZ
@given(text=st.text(max_size=400))
def test_site_file_of_arbitrary_text(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "site.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogateescape")
    one_line_site_error(lambda: load_site(path))


@FUZZ
@given(data=st.binary(max_size=300))
def test_site_file_of_arbitrary_bytes(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("fuzz") / "site.yaml"
    path.write_bytes(yaml.safe_dump(case_study_dict()).encode()[: len(data)] + data)
    one_line_site_error(lambda: load_site(path))


@FUZZ
@given(options=st.dictionaries(st.sampled_from(["tolerance", "max_rounds", "occlusion", "initializer", "seed",
                                                "tolerence", "scan_points", "grid_cell"]), scalars, max_size=4))
def test_options(options):
    one_line_site_error(lambda: parse_options(options))


@FUZZ
@given(data=values)
@example(data={"[": None})  # a key that looked like pydantic's own location tag once escaped as IndexError
def test_options_of_any_shape(data):
    one_line_site_error(lambda: parse_options(data))


@FUZZ
@given(changes=st.dictionaries(st.sampled_from(["map_size", "steps", "peak_detection", "horizon", "sensors_min",
                                                "range_max", "fov_min_deg"]), scalars, max_size=3))
def test_study_settings(changes):
    from dataclasses import replace

    def check():
        replace(ScenarioRanges(), **changes).validate()

    one_line_site_error(check)


@FUZZ
@given(path=st.lists(st.integers(min_value=0, max_value=50), min_size=1, max_size=5), value=values)
def test_solution_file_with_one_field_replaced(tmp_path_factory, solution_doc, path, value):
    doc = mutate(json.loads(json.dumps(solution_doc)), path, value)
    target = tmp_path_factory.mktemp("fuzz") / "solution.json"
    try:
        target.write_text(json.dumps(doc))
    except (ValueError, OverflowError):
        return  # not representable as JSON at all
    one_line_site_error(lambda: read_solution(target))


@FUZZ
@given(text=st.text(max_size=200))
def test_bounded_loaders_raise_only_load_errors(text):
    from segame_common.bounded_load import LoadError

    for loader in (load_yaml, load_json):
        try:
            loader(text, "input", MAX_SITE_BYTES)
        except LoadError as exc:
            assert "\n" not in str(exc)


SCHEDULE_KEYS = ["optimise", "min_pan_rate_deg_s", "max_pan_rate_deg_s", "min_half_sweep_deg", "optimize"]
rates = st.one_of(scalars, st.floats(min_value=0.0, max_value=400.0))


def scheduled_site(section: dict, fov_deg: float = 40.0) -> dict:
    doc = tiny_site_dict(steps=8)
    doc["schedules"] = section
    doc["sensor_types"]["directional"]["fov_deg"] = fov_deg
    return doc


def check_scheduled_site(doc) -> None:
    """Parsed or refused in one line; parsed with schedules.optimise, every directional sensor has a start that keeps
    every schedule limit (the site's sweep projected onto them at a boundary point), so the NLPs start feasible, and
    the stopping rule's schedule residual is a number there."""
    import numpy as np
    from segame_planner.bilevel import straight_path
    from segame_planner.defender import initial_placement
    from segame_planner.schedules import project_schedules, schedule_residual, schedule_violations

    try:
        site = parse_site(doc)
    except SiteError as exc:
        assert exc.field and "\n" not in str(exc), repr(str(exc))
        return
    if site.schedules.optimise:
        placement = initial_placement(site, np.random.default_rng(0))
        assert schedule_violations(site, placement) == []
        assert np.isfinite(schedule_residual(straight_path(site), placement, site))  # the stopping rule's term
        narrowest = placement.copy()  # the narrowest, fastest sweep the limits allow
        narrowest[:, 3] = site.schedules.min_half_sweep
        narrowest[:, 4] = 4.0 * site.schedules.min_half_sweep / site.schedules.max_pan_rate
        assert np.isfinite(schedule_residual(straight_path(site), project_schedules(site, narrowest), site))


@FUZZ
@given(section=st.one_of(values, st.dictionaries(st.sampled_from(SCHEDULE_KEYS), rates, max_size=5)))
def test_schedules_section_of_any_shape(section):
    check_scheduled_site(scheduled_site(section))


@FUZZ
@given(low=rates, high=rates, half=rates, fov=st.floats(min_value=0.1, max_value=359.0))
@example(low=1.5, high=7.8, half=89.0, fov=40.0)  # no sweep of that width keeps a 40 deg view out of the wall
@example(low=1.5, high=7.8, half=5.0, fov=300.0)  # no sweep at all does
@example(low=1e-300, high=1e-300, half=5.0, fov=40.0)  # a period of 1e300 s overflowed the schedule gradient
@example(low=1.5, high=360.0, half=1e-300, fov=40.0)  # and one of 1e-302 s divided by its square, 0
def test_schedule_limits_with_any_numbers(low, high, half, fov):
    check_scheduled_site(scheduled_site({"optimise": True, "min_pan_rate_deg_s": low, "max_pan_rate_deg_s": high,
                                         "min_half_sweep_deg": half}, fov))


def test_valid_values_still_pass():
    """The fuzzing is not vacuous: the unmodified inputs parse."""
    site = parse_site(case_study_dict())
    assert len(site.sensors) == 10 and math.isclose(parse_options({"tolerance": 1e-3}).tolerance, 1e-3)
    ScenarioRanges().validate()
    scheduled = parse_site(scheduled_site({"optimise": True, "min_half_sweep_deg": 70.0}))  # 20 + 70 <= 90
    assert scheduled.schedules.optimise and math.isclose(scheduled.schedules.min_half_sweep, math.radians(70.0))
