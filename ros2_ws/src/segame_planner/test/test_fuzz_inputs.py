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
from segame_testing.sites import case_study_dict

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


def test_valid_values_still_pass():
    """The fuzzing is not vacuous: the unmodified inputs parse."""
    site = parse_site(case_study_dict())
    assert len(site.sensors) == 10 and math.isclose(parse_options({"tolerance": 1e-3}).tolerance, 1e-3)
    ScenarioRanges().validate()
