"""Piecewise-linear sampling against positions and velocities worked out by hand, and against a finite
difference of itself."""

import numpy as np
import pytest
from segame_common.timed_path import sample_timed_path

TIMES = np.array([2.0, 6.0, 7.0])
POINTS = np.array([[0.0, 0.0, 1.0], [8.0, -4.0, 1.0], [8.0, -4.0, 4.0]])


@pytest.mark.parametrize("t, position, velocity", [
    (3.0, [2.0, -1.0, 1.0], [2.0, -1.0, 0.0]),  # a quarter of the first leg, 8 m east and 4 m south in 4 s
    (6.0, [8.0, -4.0, 1.0], [0.0, 0.0, 3.0]),  # on a waypoint: the leg that starts there
    (6.5, [8.0, -4.0, 2.5], [0.0, 0.0, 3.0]),  # the climb, 3 m in 1 s
    (1.0, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]),  # before the path: its first point, at rest
    (9.0, [8.0, -4.0, 4.0], [0.0, 0.0, 0.0]),  # after it: its last
])
def test_positions_and_velocities_worked_by_hand(t, position, velocity):
    p, v = sample_timed_path(TIMES, POINTS, t)
    assert p.tolist() == pytest.approx(position) and v.tolist() == pytest.approx(velocity)


def test_velocity_is_the_slope_of_the_position_inside_each_leg():
    h = 1e-6
    for t in (2.3, 4.1, 5.9, 6.2, 6.8):
        ahead, behind = sample_timed_path(TIMES, POINTS, t + h)[0], sample_timed_path(TIMES, POINTS, t - h)[0]
        np.testing.assert_allclose(sample_timed_path(TIMES, POINTS, t)[1], (ahead - behind) / (2 * h), atol=1e-6)


def test_one_waypoint_is_held_and_the_caller_copy_is_its_own():
    points = np.array([[1.0, 2.0, 3.0]])
    p, v = sample_timed_path(np.array([5.0]), points, 10.0)
    assert p.tolist() == [1.0, 2.0, 3.0] and v.tolist() == [0.0, 0.0, 0.0]
    p[0] = 99.0
    assert points[0, 0] == 1.0
