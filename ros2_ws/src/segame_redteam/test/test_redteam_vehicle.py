"""The link's clock and MAVLink's attitude in the map frame, against closed forms."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from segame_redteam.mavlink_vehicle import orientation_in_map
from segame_redteam.vehicle import ClockOffset


def test_clock_offset_takes_the_least_delayed_sample_and_restarts_on_reboot():
    clock = ClockOffset()
    assert clock.stamp(1000, 100.030) == pytest.approx(100.030)  # the first sample: its own delay unknown
    assert clock.stamp(1040, 100.050) == pytest.approx(100.050)  # 10 ms less delayed: the new offset
    assert clock.stamp(1080, 100.200) == pytest.approx(100.090)  # a late sample keeps the best offset
    assert clock.stamp(20, 500.000) == pytest.approx(500.000)  # boot time ran backwards: a reboot


@pytest.mark.parametrize("yaw_ned, yaw_map", [(0.0, math.pi / 2), (math.pi / 2, 0.0), (math.pi, -math.pi / 2)])
def test_heading_north_is_yaw_plus_90_in_the_map(yaw_ned, yaw_map):
    q = orientation_in_map(0.0, 0.0, yaw_ned)
    forward = Rotation.from_quat(q).apply([1.0, 0.0, 0.0])
    assert np.allclose(forward, [math.cos(yaw_map), math.sin(yaw_map), 0.0], atol=1e-12)


def test_roll_right_wing_down_is_a_positive_rotation_about_forward():
    # FRD roll +10 deg lowers the right wing; in FLU that is the left (+y) axis going up
    q = orientation_in_map(math.radians(10.0), 0.0, 0.0)  # heading north
    left = Rotation.from_quat(q).apply([0.0, 1.0, 0.0])
    assert left[2] == pytest.approx(math.sin(math.radians(10.0)))
