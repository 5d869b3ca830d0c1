"""Scoring sightings against a truth file: counts worked out by hand on a made-up minute."""

import math

import pytest
from segame_detector.scoring import read_truth, score

HEADER = "time_s,bearing_rad,elevation_rad,u_px,v_px,span_px,in_view\n"


def truth_file(tmp_path, rows) -> str:
    path = tmp_path / "truth.csv"
    path.write_text(HEADER + "".join(",".join(str(x) for x in row) + "\n" for row in rows))
    return str(path)


def test_a_minute_scored_by_hand(tmp_path):
    # 10 fps: in view at 6 px for 0-2 s (an encounter), at 2 px for 2-3 s (too small to count), out of view after;
    # back at 5 px from 5.0 to 5.5 s (too short for an encounter)
    rows = []
    for k in range(80):
        t = 100.0 + k / 10
        in_view = k < 30 or 50 <= k < 55
        span = 6.0 if k < 20 else 2.0 if k < 30 else 5.0
        rows.append((t, 0.5 + 0.001 * k, 0.1, 300 + k, 200, span, int(in_view)))
    truth = read_truth(truth_file(tmp_path, rows))
    bearing_off = math.radians(0.2)
    sightings = [(100.0 + k / 10 + 0.02, 7, 0.5 + 0.001 * k + bearing_off, 301 + k, 199) for k in range(12, 20)]
    sightings += [(100.0 + k / 10, 7, 0.5 + 0.001 * k + bearing_off, 300 + k, 200) for k in (22, 23)]  # 2 px
    sightings += [(100.0 + 1.5, 9, 0.7, 100, 100)]  # far from the drone: a false track
    sightings += [(100.0 + 4.0, 11, 0.7, 340, 200)]  # out of view: a false track
    result = score(truth, sightings)
    assert (result.encounters, result.first_sighted) == (1, 1)
    assert (result.recalled_frames, result.eligible_frames) == (8, 25)
    assert (result.tracks, result.false_tracks) == (3, 2)
    assert result.matched == 10 and result.bearing_rms == pytest.approx(bearing_off)


def test_an_encounter_first_sighted_after_3_s_does_not_count(tmp_path):
    rows = [(k / 10, 0.0, 0.0, 50, 50, 8.0, 1) for k in range(60)]
    late = [(k / 10, 1, 0.0, 50, 50) for k in range(35, 60)]
    result = score(read_truth(truth_file(tmp_path, rows)), late)
    assert (result.encounters, result.first_sighted, result.recalled_frames) == (1, 0, 25)


@pytest.mark.parametrize("text,field", [("time_s,bearing\n1,2\n", "header"),
                                        (HEADER + "1,2,3,4,5,6,2\n", "in_view"),
                                        (HEADER + "1,nan,3,4,5,6,1\n", "bearing_rad"),
                                        (HEADER + "nan,2,3,nan,nan,nan,0\n", "time_s"),
                                        (HEADER + "1,2,3,4,5,6,1\n1,2,3,4,5,6,1\n", "time_s")])
def test_a_bad_truth_file_is_named(tmp_path, text, field):
    path = tmp_path / "t.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=field):
        read_truth(str(path))


def test_out_of_view_rows_may_have_no_pixel(tmp_path):
    truth = read_truth(truth_file(tmp_path, [(0.0, 1.0, 0.0, "nan", "nan", "nan", 0), (0.1, 1.0, 0.0, 5, 5, 6, 1)]))
    assert list(truth.in_view) == [False, True]
