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


def test_a_placement_states_the_readings_sigma_and_what_a_speed_change_between_them_may_hide():
    """Readings of an axis at 0.02 rad/s, then at 0.05 rad/s from t = 1.0 s, read every 0.4 s and stated to
    0.001 rad: between two readings on one speed the placement is exact and carries the readings' sigma; across
    the interval holding the switch the chord misses the true pan, by no more than the stated 1-sigma."""
    def true_pan(t: float) -> float:
        return 0.02 * t if t <= 1.0 else 0.02 + 0.05 * (t - 1.0)

    h = PanHistory(max_gap=1.0)
    for t in (0.0, 0.4, 0.8, 1.2, 1.6, 2.0):
        h.add(t, true_pan(t), 0.001 if t != 0.8 else 0.002)
    steady = h.placed(0.2)
    assert abs(steady.pan - true_pan(0.2)) < 1e-12 and abs(steady.sigma - 0.001) < 1e-12
    assert abs(steady.rate - 0.02) < 1e-12
    for t in (0.85, 0.9, 1.0, 1.1, 1.15):
        placed = h.placed(t)
        miss = abs(placed.pan - true_pan(t))
        assert 0.002 < placed.sigma and miss <= placed.sigma, (t, miss, placed.sigma)
    assert abs(h.placed(1.0).pan - true_pan(1.0)) > 0.002  # the chord does miss it there
    assert h.placed(1.8).sigma == 0.001  # the later interval: one speed again, its neighbour's rate agrees
