import math

from segame_detector.pan_history import PanHistory


def test_interpolates_between_readings_the_short_way_round():
    h = PanHistory()
    h.add(0.0, math.pi - 0.1)
    h.add(0.1, -math.pi + 0.1)  # +0.2 rad across the +-pi seam
    assert abs(h.at(0.05) - math.pi) < 1e-9


def test_extrapolates_a_little_past_the_newest_reading_and_no_further():
    h = PanHistory(max_gap=0.3, max_lead=0.15)
    h.add(0.0, 0.0)
    h.add(0.1, 0.01)
    assert abs(h.at(0.2) - 0.02) < 1e-12
    assert h.at(0.26) is None


def test_a_gap_in_the_readings_leaves_the_frames_in_it_unplaced():
    h = PanHistory(max_gap=0.3)
    h.add(0.0, 0.0)
    h.add(1.0, 0.1)
    assert h.at(0.5) is None
    assert h.at(-0.1) is None


def test_out_of_order_and_non_finite_readings_are_ignored():
    h = PanHistory()
    h.add(1.0, 0.5)
    h.add(0.5, 9.0)
    h.add(1.1, float("nan"))
    assert h.at(1.0) == 0.5 and h.newest == 1.0
