import json
import math

import numpy as np
import pytest
from segame_planner.bilevel import straight_path
from segame_planner.cli import resolve_site
from segame_planner.defender import initial_placement
from segame_planner.site import load_site
from segame_trial.scoring import FlightScore, wilson_interval
from segame_trial.trial import (
    SCENARIOS,
    RecordFile,
    draw_flight,
    flight_record,
    format_in_view,
    format_table,
    pending,
    plot_predicted_vs_empirical,
    predicted_detection,
    records_in_view,
    scenario_name,
    table_rows,
)

NAMES = [scenario_name(a, d) for a, d in SCENARIOS]


def score(detected: bool, t: float | None = None) -> FlightScore:
    return FlightScore(detected, t, 10, 8 if detected else 0, 0.004 if detected else None, 2, 1, 60.0)


def test_draws_repeat_per_flight_and_differ_between_flights():
    assert draw_flight(7, 2, 3) == draw_flight(7, 2, 3)
    draws = [draw_flight(7, s, f) for s in range(4) for f in range(10)]
    assert len({d.clutter_seed for d in draws}) == 40
    assert len({d.sweep_phase for d in draws}) == 40
    assert all(0 <= d.sweep_phase < 1 and math.hypot(*d.wind) <= 2.0 for d in draws)


def test_a_rerun_skips_flown_flights_and_flies_a_cut_short_one_again(tmp_path):
    path = tmp_path / "flights.jsonl"
    records = RecordFile(path)
    todo = pending(records, flights=2, trial_seed=1)
    assert [(d.scenario, d.flight) for d in todo[:5]] == [(NAMES[0], 0), (NAMES[1], 0), (NAMES[2], 0),
                                                          (NAMES[3], 0), (NAMES[0], 1)]
    for d in todo[:3]:
        records.append(flight_record(d, score(True, 4.0)))
    with path.open("a") as f:
        f.write(json.dumps(flight_record(todo[3], score(False)).model_dump())[:40])  # a crash mid-write
    with pytest.warns(UserWarning, match="cut-short"):
        again = RecordFile(path)
    assert again.done == {(d.scenario, d.flight) for d in todo[:3]}
    assert [(d.scenario, d.flight) for d in pending(again, 2, 1)] == [(d.scenario, d.flight) for d in todo[3:]]
    assert len(RecordFile(path).records) == 3  # the cut line is gone from the file


def test_a_bad_line_before_the_end_is_named(tmp_path):
    path = tmp_path / "flights.jsonl"
    rec = flight_record(draw_flight(1, 0, 0), score(True, 1.0)).model_dump()
    rec["flight"] = -1
    path.write_text(json.dumps(rec) + "\n" + json.dumps(rec | {"flight": 2}) + "\n")
    with pytest.raises(ValueError, match=r"flights.jsonl:1.*flight"):
        RecordFile(path)


def test_table_and_figure(tmp_path):
    records = [flight_record(draw_flight(1, 0, f), score(f < 3, 2.0 + f)) for f in range(4)]
    predicted = dict(zip(NAMES, [0.2, 0.5, 0.1, 0.4], strict=True))
    rows = table_rows(records, predicted, calibrated=dict.fromkeys(NAMES, 0.6))
    assert rows[0].summary.detected == 3 and rows[0].summary.interval == wilson_interval(3, 4)
    assert rows[1].summary is None
    text = format_table(rows)
    assert "0.750 [" in text and "| (a0,d*) | 0.500 | 0.600 | - | 0 |" in text
    assert rows[0].summary.in_view.in_view == 0 and text.splitlines()[2].endswith("| 0 of 0 |")
    # the floor's column: flights in view >= 2 s in one stretch (3.1, 2.0 and 4.0 s; 1.5 s and unknown are not)
    stretches = [3.1, 1.5, 2.0, None, 4.0]
    flown = [flight_record(draw_flight(1, 1, f), score(f in (0, 1, 4))).model_copy(update={"stretch_in_view": s})
             for f, s in enumerate(stretches)]
    row = table_rows(records + flown, predicted)[1]
    assert (row.summary.in_view.in_view, row.summary.in_view.detected) == (3, 2)
    assert format_table([row]).splitlines()[2].endswith("| 2 of 3 |")
    assert format_in_view(records_in_view(records + flown)) == \
        "flights in view at >= 4 px for >= 2 s: 3, detected 2 (67 %)"
    assert format_in_view(records_in_view(records)).endswith(": 0 (no detection fraction)")
    png = tmp_path / "pd.png"
    plot_predicted_vs_empirical(rows, png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_figure_of_ten_of_ten_and_none_of_seven(tmp_path):
    # 10 / 10 and 0 / 7 are the counts whose Wilson ends fell past p by rounding: matplotlib refused the bars
    records = [flight_record(draw_flight(1, 0, f), score(True, 2.0)) for f in range(10)]
    records += [flight_record(draw_flight(1, 1, f), score(False, None)) for f in range(7)]
    rows = table_rows(records, dict(zip(NAMES, [0.2, 0.5, 0.1, 0.4], strict=True)))
    assert (rows[0].summary.detected, rows[1].summary.flights) == (10, 7)
    plot_predicted_vs_empirical(rows, tmp_path / "pd.png")
    assert (tmp_path / "pd.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_predicted_uses_the_calibrated_constants():
    site = load_site(resolve_site("case_study"))
    path, positions = straight_path(site), initial_placement(site, np.random.default_rng(0))
    base = predicted_detection(site, path, positions)
    assert 0 < base < 1
    assert predicted_detection(site, path, positions, {"peak_detection": site.model.peak_detection}) == base
    more = predicted_detection(site, path, positions, {"peak_detection": 2 * site.model.peak_detection})
    assert more > base
    with pytest.raises(ValueError, match="peak_detectoin|model"):
        predicted_detection(site, path, positions, {"peak_detectoin": 0.1})
