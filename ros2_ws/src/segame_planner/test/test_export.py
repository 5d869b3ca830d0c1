"""`segame export`: the deployment sheet's numbers read back from the PDF, and the GeoJSON's geometry,
each recomputed here from the solution file alone (independent model; WGS84 back to the map in closed form)."""

import json
import math
import re

import numpy as np
import pytest
import yaml
from pypdf import PdfReader
from segame_planner.cli import main
from segame_testing.independent_attacker import step_probability
from segame_testing.sites import case_study_dict

ORIGIN = {"latitude_deg": 52.1, "longitude_deg": 4.3, "height_m": 0.0}
WGS84_A, WGS84_F = 6378137.0, 1.0 / 298.257223563
ROW = re.compile(r"^\s*(\d+)\s+(\S+)\s+(dire|omni)\s+(.*)$")


@pytest.fixture(scope="module")
def exported(solution_doc, tmp_path_factory):
    root = tmp_path_factory.mktemp("export")
    site = case_study_dict()
    site["geodetic_origin"] = dict(ORIGIN)
    site["sensors"][0]["mount_height"] = 6.5  # one height unlike the default, so the sheet must read the site
    (root / "site.yaml").write_text(yaml.safe_dump(site))
    (root / "solution.json").write_text(json.dumps(solution_doc))
    rc = main(["export", str(root / "solution.json"), "--site", str(root / "site.yaml"), "--out", str(root / "out")])
    assert rc == 0
    return root, site, solution_doc


def independent_sensor_pd(doc: dict, j: int) -> float:
    """P_d of sensor j alone along the solution's path, from the JSON through the independent model."""
    one = dict(doc, sensors=[doc["sensors"][j]])
    pts, times = np.asarray(doc["path"]["waypoints"], dtype=float), doc["path"]["times"]
    J = -sum(math.log1p(-float(step_probability(np.array([pts[k, 0]]), np.array([pts[k, 1]]), times[k], one)[0]))
             for k in range(len(pts) - 1))
    return -math.expm1(-J)


def expected_row(doc: dict, site: dict, j: int) -> list[float]:
    s = doc["sensors"][j]
    height = site["sensors"][j].get("mount_height", 4.0)
    values = [s["position"][0], s["position"][1], height]
    if s["kind"] == "directional":
        centre = math.degrees(s["psi0"])
        half = abs(math.degrees(s["half_sweep"]))
        values += [centre % 360, (90 - centre) % 360, (centre - half) % 360, (centre + half) % 360, s["period"], 0.0]
    return values + [independent_sensor_pd(doc, j)]


def sheet_rows(pdf_path) -> dict[int, tuple[str, list[float]]]:
    text = "\n".join(page.extract_text() for page in PdfReader(pdf_path).pages)
    rows = {}
    for line in text.splitlines():
        m = ROW.match(line)
        if m:
            numbers = [float(v) for v in re.findall(r"-?\d+\.\d+", m.group(4))]
            rows[int(m.group(1))] = (m.group(2), numbers)
    return rows, text


def test_every_number_on_the_sheet_matches_the_solution(exported):
    root, site, doc = exported
    pdf = root / "out" / "deployment_sheet.pdf"
    assert len(PdfReader(pdf).pages) == 1
    rows, text = sheet_rows(pdf)
    assert sorted(rows) == list(range(1, len(doc["sensors"]) + 1)), text
    # precision on the sheet: x, y, h 0.01 m; angles 0.1 deg; T and phase 0.01 s; P_d 1e-4
    decimals = {"directional": [2, 2, 2, 1, 1, 1, 1, 2, 2, 4], "omni": [2, 2, 2, 4]}
    for number, (sensor_id, numbers) in rows.items():
        j = number - 1
        s = doc["sensors"][j]
        assert sensor_id == s["id"][:12]
        expected = expected_row(doc, site, j)
        assert len(numbers) == len(expected), (sensor_id, numbers)
        for got, want, places in zip(numbers, expected, decimals[s["kind"]], strict=True):
            assert abs(got - want) <= 0.5 * 10.0 ** -places + 1e-9, (sensor_id, got, want)
    pd = doc["result"]["detection_probability"]
    assert f"predicted path {pd:.4f}" in text
    combined = -math.expm1(sum(math.log1p(-independent_sensor_pd(doc, j)) for j in range(len(doc["sensors"]))))
    assert combined == pytest.approx(pd, abs=1e-9)  # the per-camera P_d compose to the solution's


def ecef(lon_deg: float, lat_deg: float, h: float) -> np.ndarray:
    """WGS84 geodetic to earth-centred earth-fixed [m], the closed form."""
    lon, lat = math.radians(lon_deg), math.radians(lat_deg)
    e2 = WGS84_F * (2 - WGS84_F)
    n = WGS84_A / math.sqrt(1 - e2 * math.sin(lat) ** 2)
    return np.array([(n + h) * math.cos(lat) * math.cos(lon), (n + h) * math.cos(lat) * math.sin(lon),
                     (n * (1 - e2) + h) * math.sin(lat)])


def wgs84_to_map(lon_deg: float, lat_deg: float) -> np.ndarray:
    """Back into the local tangent plane (east, north, up) at the origin: the rotation of ECEF offsets."""
    lat0, lon0 = math.radians(ORIGIN["latitude_deg"]), math.radians(ORIGIN["longitude_deg"])
    east = np.array([-math.sin(lon0), math.cos(lon0), 0.0])
    north = np.array([-math.sin(lat0) * math.cos(lon0), -math.sin(lat0) * math.sin(lon0), math.cos(lat0)])
    up = np.cross(east, north)
    d = ecef(lon_deg, lat_deg, 0.0) - ecef(ORIGIN["longitude_deg"], ORIGIN["latitude_deg"], ORIGIN["height_m"])
    return np.array([d @ east, d @ north, d @ up])


def features(path, role):
    return [f for f in json.loads(path.read_text())["features"] if f["properties"]["role"] == role]


def test_geojson_mounts_wedges_and_wgs84(exported):
    root, _site, doc = exported
    local, wgs = root / "out" / "deployment_map.geojson", root / "out" / "deployment_wgs84.geojson"
    mounts = features(local, "mount")
    assert [f["properties"]["id"] for f in mounts] == [s["id"] for s in doc["sensors"]]
    for f, s in zip(mounts, doc["sensors"], strict=True):
        assert f["geometry"]["coordinates"] == pytest.approx(s["position"], abs=1e-12)
    for f in features(local, "fov_wedge"):
        s = next(s for s in doc["sensors"] if s["id"] == f["properties"]["id"])
        ring = np.asarray(f["geometry"]["coordinates"][0])
        apex = np.asarray(s["position"])
        assert ring[0] == pytest.approx(apex) and ring[-1] == pytest.approx(apex)
        arc = ring[1:-1] - apex
        assert np.hypot(arc[:, 0], arc[:, 1]) == pytest.approx(s["range"])
        sign = 1 if f["properties"]["limit"] == "max" else -1
        limit = s["psi0"] + sign * abs(s["half_sweep"])
        ends = np.arctan2(arc[[0, -1], 1], arc[[0, -1], 0])
        for end, want in zip(ends, (limit - s["fov"] / 2, limit + s["fov"] / 2), strict=True):
            assert math.remainder(end - want, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    paths = features(local, "predicted_path")
    assert np.asarray(paths[0]["geometry"]["coordinates"]) == pytest.approx(np.asarray(doc["path"]["waypoints"]))
    for f, s in zip(features(wgs, "mount"), doc["sensors"], strict=True):
        enu = wgs84_to_map(*f["geometry"]["coordinates"])
        # on the ellipsoid, not the plane: the drop below it is d^2 / 2R (< 1 mm at 100 m)
        assert enu[:2] == pytest.approx(s["position"], abs=1e-3) and abs(enu[2]) < 2e-3
    far = features(wgs, "predicted_path")[0]["geometry"]["coordinates"][-1]
    assert wgs84_to_map(*far)[:2] == pytest.approx(doc["path"]["waypoints"][-1], abs=1e-3)
    assert far[0] > ORIGIN["longitude_deg"] and far[1] > ORIGIN["latitude_deg"]  # x east, y north


def test_export_refuses_a_solution_of_another_site(exported, tmp_path, capsys):
    root, _site, doc = exported
    other = dict(doc, site=dict(doc["site"], hash="ab" * 32))
    (tmp_path / "solution.json").write_text(json.dumps(other))
    rc = main(["export", str(tmp_path / "solution.json"), "--site", str(root / "site.yaml"), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "solution.site.hash" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "deployment_sheet.pdf").exists()


def test_no_wgs84_file_without_a_geodetic_origin(solution_doc, tmp_path):
    (tmp_path / "site.yaml").write_text(yaml.safe_dump(case_study_dict()))
    (tmp_path / "solution.json").write_text(json.dumps(solution_doc))
    assert main(["export", str(tmp_path / "solution.json"), "--site", str(tmp_path / "site.yaml"),
                 "--out", str(tmp_path / "out")]) == 0
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["deployment_map.geojson", "deployment_sheet.pdf"]
