"""The triangular sweep against its closed form at the quarter periods, and its rate against a finite difference."""

import math

import numpy as np
import pytest
from segame_common.pan_schedule import PanSchedule, pan_angle, pan_rate, wrap_angle

PSI0, HALF, PERIOD = 0.7, -0.4, 24.0  # [rad], [rad] (a clockwise-first sweep), [s]


@pytest.mark.parametrize("fraction,expected", [(0.0, PSI0), (0.25, PSI0 + HALF), (0.5, PSI0), (0.75, PSI0 - HALF),
                                               (1.0, PSI0), (0.125, PSI0 + HALF / 2), (0.625, PSI0 - HALF / 2)])
def test_angle_hits_the_triangle_corners_and_midpoints(fraction, expected):
    assert pan_angle(fraction * PERIOD, PSI0, HALF, PERIOD) == pytest.approx(expected, abs=1e-12)


def test_rate_is_the_slope_of_the_angle():
    t = np.linspace(0.3, 3 * PERIOD, 500)
    t = t[np.abs(((t / PERIOD) % 0.5) - 0.25) > 0.01]  # away from the reversals, where the slope jumps
    h = 1e-6
    slope = (pan_angle(t + h, PSI0, HALF, PERIOD) - pan_angle(t - h, PSI0, HALF, PERIOD)) / (2 * h)
    np.testing.assert_allclose(pan_rate(t, HALF, PERIOD), slope, rtol=1e-5)
    assert abs(pan_rate(1.0, HALF, PERIOD)) == pytest.approx(4 * abs(HALF) / PERIOD)


def test_schedule_is_phased_from_its_epoch():
    s = PanSchedule(PSI0, HALF, PERIOD, epoch=1_700_000_000.5, plan_id="p")
    assert s.angle(s.epoch + PERIOD / 4) == pytest.approx(PSI0 + HALF, abs=1e-9)
    assert s.rate(s.epoch + 1.0) == pytest.approx(4 * HALF / PERIOD)
    assert s.speed == pytest.approx(4 * abs(HALF) / PERIOD)


@pytest.mark.parametrize("field,value", [("period", 0.0), ("period", -3.0), ("psi0", math.nan), ("epoch", math.inf)])
def test_bad_schedule_names_the_field(field, value):
    values = {"psi0": PSI0, "half_sweep": HALF, "period": PERIOD, "epoch": 0.0, field: value}
    with pytest.raises(ValueError, match=f"^{field}:"):
        PanSchedule(**values)


@pytest.mark.parametrize("angle,expected", [(math.pi, -math.pi), (-math.pi, -math.pi), (3 * math.pi / 2, -math.pi / 2),
                                            (-7.0, -7.0 + 2 * math.pi), (0.25, 0.25)])
def test_wrap_angle_lands_in_half_open_interval(angle, expected):
    assert wrap_angle(angle) == pytest.approx(expected)
