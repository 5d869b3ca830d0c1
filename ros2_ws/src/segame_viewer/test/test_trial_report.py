"""The trial's page (`segame trial-report`) built from a small trial folder (segame_testing.trial_dir: records
written by hand, tiny bags by the project's BagWriter with sightings at chosen bearing errors): every number of
its tables is the records', the Wilson intervals are the closed form's, the bags' association gives the chosen
matched counts and errors, and each figure is there and draws what it should (matched and unmatched rays)."""

from __future__ import annotations

import base64
import io
import math
import re

import numpy as np
import pytest
from PIL import Image
from segame_planner.cli import main as segame_main
from segame_testing.trial_dir import FLIGHTS, write_site, write_trial_dir
from segame_trial.trial import RecordFile, table_rows
from segame_viewer.trial_report import MATCHED, SCENARIO_COLOURS, UNMATCHED, scenario_table

Z = 1.959963984540054


def wilson(k: int, n: int) -> tuple[float, float]:
    """The Wilson score interval from its formula: (p + z^2/2n -+ z sqrt(p q / n + z^2 / 4n^2)) / (1 + z^2/n)."""
    p = k / n
    centre, spread = p + Z * Z / (2 * n), Z * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n))
    return (centre - spread) / (1 + Z * Z / n), (centre + spread) / (1 + Z * Z / n)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    folder = tmp_path_factory.mktemp("trial_report")
    site, out = write_trial_dir(folder)
    assert segame_main(["trial-report", str(site), str(out)]) == 0
    return (out / "report.html").read_text(), out


def rows(text: str, attribute: str) -> dict[str, list[str]]:
    found = re.findall(rf'<tr {attribute}="([^"]+)">(.*?)</tr>', text)
    return {key: re.findall(r"<td>(.*?)</td>", cells) for key, cells in found}


def image(text: str, ident: str) -> np.ndarray:
    found = re.search(rf'<img id="{re.escape(ident)}" alt="[^"]*" src="data:image/png;base64,([^"]+)"', text)
    assert found, f"no figure {ident}"
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(found.group(1)))).convert("RGB"))


def share(pixels: np.ndarray, colour: str, tolerance: int = 40) -> float:
    rgb = [int(colour[i:i + 2], 16) for i in (1, 3, 5)]
    return float(np.mean(np.all(np.abs(pixels.astype(int) - rgb) <= tolerance, axis=-1)))


def test_the_scenario_table_carries_the_records_figures(page):
    text, _ = page
    table = rows(text, "data-scenario")
    assert list(table) == ["(a0,d0)", "(a0,d*)", "(a*,d0)", "(a*,d*)"]
    duration = 8.0  # the short site's whole crossing is every flight's window
    lo, hi = wilson(1, 2)
    # scenario, site, calibrated, empirical [Wilson], flights, detected, median t first, false/h, RMS
    assert table["(a0,d0)"][3:] == [f"0.500 [{lo:.3f}, {hi:.3f}]", "2", "1", "2.0",
                                    f"{1 / (2 * duration / 3600):.1f}", "0.50"]
    lo, hi = wilson(0, 1)
    assert table["(a0,d*)"][3:] == [f"0.000 [{lo:.3f}, {hi:.3f}]", "1", "0", "-", "0.0", "-"]
    assert table["(a*,d0)"][3:] == ["-", "0", "0", "-", "-", "-"]
    lo, hi = wilson(1, 1)
    assert table["(a*,d*)"][3:] == [f"1.000 [{lo:.3f}, {hi:.3f}]", "1", "1", "3.0", "0.0", "1.00"]
    for name, cells in table.items():  # calibrated.yaml's peak_detection 0.3 is below the site's 0.5
        site, calibrated = float(cells[1]), float(cells[2])
        assert 0 < calibrated < site < 1, (name, cells)


def test_what_is_missing_is_one_note_per_kind_and_a_line_in_each_flight(page):
    text, _ = page
    head = text[:text.index("<h2>")]  # the notes above the tables
    assert re.findall(r'<p class="note">(.*?)</p>', head) == [
        "1 of 4 flights have no bag (flown with --no-record, or its recorder wrote none): no map, bearing or camera "
        "figure of theirs",
        re.findall(r'<p class="note">(1 of 4 flights&#x27; figures are incomplete .*?)</p>', head)[0]]
    assert "its truth covers" in head
    sections = dict(re.findall(r'<section class="flight" data-flight="([^"]+)">(.*?)</section>', text, re.S))
    noted = {k for k, body in sections.items() if '<p class="note">' in body}
    assert noted == {"(a0,d*)-0", "(a0,d0)-1"}


def test_the_flight_table_and_the_bags_association(page):
    text, _ = page
    flights = rows(text, "data-flight")
    assert len(flights) == len(FLIGHTS)
    first = flights["(a0,d0)-0"]
    # detected, t first, sightings, matched, RMS, tracks, false tracks, in view, bag: matched / sightings
    assert first[1:] == ["yes", "2.0", "8", "6", "0.50", "2", "1", "4.5", "6 / 8"]
    assert flights["(a0,d0)-1"][1:] == ["no", "-", "0", "0", "-", "0", "0", "4.5", "0 / 0"]
    assert flights["(a0,d*)-0"][-1] == "-" and "no bag (flown with --no-record" in text
    assert "its truth covers -1.0 to 6.0 s of the 0 to 8.0 s window: its association is not the live one" in text
    assert flights["(a*,d*)-0"][-1] == "3 / 3"
    pooled = math.sqrt((6 * 0.5 ** 2 + 3 * 1.0 ** 2) / 9)  # the chosen errors [deg]
    summary = re.search(r'<p id="bearing-summary">(.*?)</p>', text).group(1)
    assert summary.startswith(f"9 matched sightings in the bags, bearing RMS {pooled:.2f} deg; 2 unmatched"), summary
    assert re.findall(r'data-camera="([^"]+)"><h4>[^<]*</h4><p>([^<]*)</p>', text) == [
        ("cam1", "101 PTZ states, 8 sightings"), ("cam1", "101 PTZ states, 0 sightings"),
        ("cam1", "101 PTZ states, 3 sightings")]


def test_every_figure_is_there_and_draws_the_association(page):
    text, _ = page
    sections = re.findall(r'<section class="scenario-map" data-scenario="([^"]+)"><img id="([^"]+)"', text)
    assert [s for s, _ in sections] == ["(a0,d0)", "(a*,d*)"], "a map per scenario with a bag, none else"
    maps = {s: image(text, ident) for s, ident in sections}
    # rays 40 m long: matched ones in green, the two unmatched ones of (a0,d0) in magenta, none in (a*,d*)
    legend = share(maps["(a*,d*)"], UNMATCHED)  # the legend's line alone
    assert share(maps["(a0,d0)"], UNMATCHED) > 3 * legend, "no unmatched rays on (a0,d0)'s map"
    assert share(maps["(a0,d0)"], MATCHED) > 3 * legend and share(maps["(a*,d*)"], MATCHED) > 3 * legend
    pd = image(text, "pd")
    assert share(pd, "#1f77b4", 20) > 1e-4 and share(pd, "#ff7f0e", 20) > 1e-4, "site and calibrated points"
    errors = image(text, "bearing-error")
    assert share(errors, SCENARIO_COLOURS[0], 20) > 1e-4 and share(errors, SCENARIO_COLOURS[3], 20) > 1e-4
    assert len(re.findall(r'alt="pan and sightings of cam1"', text)) == 3


def test_without_a_calibrated_model_the_column_is_left_out(page):
    _, out = page
    records = RecordFile(out / "records.jsonl").records
    text = scenario_table(table_rows(records, {n: 0.5 for n in ("(a0,d0)", "(a0,d*)", "(a*,d0)", "(a*,d*)")}))
    assert "calibrated" not in text
    assert rows(text, "data-scenario")["(a0,d0)"][:3] == ["(a0,d0)", "0.500", "0.500 [0.095, 0.905]"]


def test_a_folder_without_records_is_one_line(tmp_path, capsys):
    site, out = write_site(tmp_path), tmp_path / "trial"
    out.mkdir()
    assert segame_main(["trial-report", str(site), str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("segame trial-report: error: ") and "records.jsonl: no such file" in err
    assert len(err.strip().splitlines()) == 1
