"""Site validation: every kind of bad input names its field, and the CLI exits 2 without a traceback."""

import math

import numpy as np
import pytest
from segame_planner.site import SiteError, load_site, parse_site, segment_hits_building
from segame_testing.sites import case_study_dict, modified

BAD_SITES = [
    ("non-convex polygon", "buildings[0].vertices", [[20, 15], [35, 15], [27, 20], [35, 30], [20, 30]],
     "buildings[0].vertices", "not convex"),
    # a pentagram: every turn has the same sign (so it passes the convexity test) but it winds twice
    ("self-intersecting polygon", "buildings[0].vertices",
     [[27.5 + 7 * math.cos(math.radians(90 + 144 * i)), 22.5 + 7 * math.sin(math.radians(90 + 144 * i))]
      for i in range(5)], "buildings[0].vertices", "self-intersecting"),
    ("overlapping buildings", "buildings[1].vertices", [[30, 20], [40, 20], [40, 28], [30, 28]],
     "buildings[1].vertices", "overlaps"),
    ("start inside a building", "attacker.start", [25.0, 20.0], "attacker.start", "inside building"),
    ("goal outside the map", "attacker.goal", [120.0, 95.0], "attacker.goal", "outside the map"),
    ("goal unreachable in the horizon", "attacker.horizon", 30.0, "attacker.horizon", "raise horizon"),
    ("sensor on an unknown building", "sensors[0].building", "nowhere", "sensors[0].building", "unknown building"),
    ("negative range", "sensor_types.directional.range", -3.0, "sensor_types.directional.range", "> 0"),
    ("NaN speed", "attacker.max_speed", float("nan"), "attacker.max_speed", "finite"),
    ("negative sigma", "model.sigma", -0.1, "model.sigma", ">= 0"),
    ("typo in a model key", "model.sigmaa", 0.1, "model.sigmaa", "did you mean 'sigma'"),
    ("string for a number", "attacker.steps", "many", "attacker.steps", "must be a whole number"),
    ("number as a string", "attacker.max_speed", "2.0", "attacker.max_speed", "must be a number"),
    ("typo in a sensor key", "sensors[0].pan_rate", 8.0, "sensors[0].pan_rate", "did you mean 'pan_rate_deg_s'"),
    ("typo in an attacker key", "attacker.max_sped", 2.0, "attacker.max_sped", "did you mean 'max_speed'"),
    ("typo at the top level", "sensor", [], "sensor", "did you mean 'sensors'"),
    ("null id", "sensors[0].id", None, "sensors[0].id", "must be a string"),
    ("list for an id", "buildings[0].id", ["b1"], "buildings[0].id", "must be a string"),
    ("mapping for a building", "sensors[1].building", {"id": "b1"}, "sensors[1].building", "must be a string"),
    ("letters in a vertex", "buildings[0].vertices", [[20, 15], ["x", 15], [35, 30]], "buildings[0].vertices[1][0]",
     "must be a number"),
    ("400-digit number", "map.x_max", 10 ** 400, "map.x_max", "must be a number"),
    ("absurd coordinate", "attacker.start", [1e200, 5.0], "attacker.start[0]", "<= 1000000"),
    ("string for a flag", "model.occlusion", "no", "model.occlusion", "must be true or false"),
    ("sensor far from its building", "sensors[0].position", [35.0, 48.0], "sensors[0].position", "off the boundary"),
    ("too many sensors", "sensors", [{"id": f"s{i}", "kind": "omni", "building": "b1"} for i in range(201)],
     "sensors", "at most 200"),
]


@pytest.mark.parametrize("label,path,value,field,words", BAD_SITES, ids=[b[0] for b in BAD_SITES])
def test_bad_site_names_the_field(label, path, value, field, words):
    with pytest.raises(SiteError) as err:
        parse_site(modified(case_study_dict(), path, value))
    assert err.value.field == field
    if words:
        assert words in str(err.value)


def test_empty_file_is_a_clear_error(tmp_path):
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(SiteError, match="the file is empty"):
        load_site(empty)


def test_case_study_loads_with_unit_normals_and_ccw_vertices():
    site = parse_site(case_study_dict())
    assert len(site.sensors) == 10 and sum(s.directional for s in site.sensors) == 5
    for b in site.buildings:
        assert np.allclose(np.linalg.norm(b.A, axis=1), 1.0)
        # every vertex lies on two of its half-space boundaries and inside all others
        residual = b.vertices @ b.A.T - b.b
        assert np.all(residual <= 1e-9) and np.all(np.sum(np.abs(residual) < 1e-9, axis=1) == 2)
    d1 = site.sensors[0]
    assert d1.period == pytest.approx(4 * abs(d1.half_sweep) / np.radians(8.0))


def test_segment_check_is_exact():
    site = parse_site(case_study_dict())
    b1 = site.building("b1")  # square [20, 35] x [15, 30]
    assert segment_hits_building(np.array([10.0, 22.0]), np.array([40.0, 22.0]), b1)
    assert not segment_hits_building(np.array([10.0, 31.0]), np.array([40.0, 31.0]), b1)
    assert segment_hits_building(np.array([10.0, 31.0]), np.array([40.0, 31.0]), b1, clearance=1.5)
    assert segment_hits_building(np.array([33.0, 31.5]), np.array([36.5, 28.0]), b1)  # cuts the corner
    assert not segment_hits_building(np.array([34.0, 32.0]), np.array([37.0, 29.0]), b1)  # just misses it
