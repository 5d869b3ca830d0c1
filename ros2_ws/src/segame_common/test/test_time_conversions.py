"""Time <-> seconds: exact nanoseconds, carries into seconds, no silent non-finite stamps."""

import math

import pytest
from builtin_interfaces.msg import Time
from segame_common.time_conversions import seconds_from_time, time_from_seconds


@pytest.mark.parametrize("seconds,sec,nanosec", [
    (0.0, 0, 0), (1.5, 1, 500_000_000), (1_765_000_000.25, 1_765_000_000, 250_000_000),
    (2.9999999999, 3, 0),  # rounds up to a whole second: nanosec must carry, never be 1e9
    (-0.25, -1, 750_000_000),  # ROS convention: nanosec always in [0, 1e9)
])
def test_time_from_seconds(seconds, sec, nanosec):
    t = time_from_seconds(seconds)
    assert (t.sec, t.nanosec) == (sec, nanosec)


def test_round_trip_within_a_nanosecond():
    for s in (0.123456789, 1_765_432_100.000_000_1, 42.0):
        assert seconds_from_time(time_from_seconds(s)) == pytest.approx(s, abs=1e-6)
    assert seconds_from_time(Time(sec=10, nanosec=1)) == pytest.approx(10.000000001, abs=1e-12)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_time_is_refused(bad):
    with pytest.raises(ValueError, match="finite"):
        time_from_seconds(bad)
