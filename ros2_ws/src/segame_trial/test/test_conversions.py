import math

import pytest
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from segame_msgs.msg import Sighting as SightingMsg
from segame_msgs.msg import SightingArray
from segame_trial.conversions import sightings_from_arrays, truth_from_odometry
from segame_trial.scoring import score_flight


def odom(t: float, x: float, y: float) -> Odometry:
    m = Odometry()
    m.header.stamp = Time(sec=int(t), nanosec=int(round((t % 1) * 1e9)))
    m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z = x, y, 3.0
    return m


def test_messages_become_a_scored_flight():
    odometry = [odom(100.0 + 0.02 * i, 20.0, -10.0 + 0.1 * i) for i in range(200)]
    odometry.insert(5, odometry[50])  # out of order and duplicated, as a busy subscriber may hold them
    truth = truth_from_odometry(odometry, {"cam": (0.0, 0.0, 4.0)}, 100.0, 104.0)
    assert list(truth.times) == sorted(set(truth.times)) and len(truth.times) == 200
    s = SightingMsg(camera_id="cam", bearing=math.atan2(-10.0 + 0.1 * 50, 20.0), elevation=-0.05,
                    bearing_stddev=0.002, elevation_stddev=0.003, track_id=7)
    s.header.stamp = Time(sec=101, nanosec=0)
    sightings = sightings_from_arrays([SightingArray(sightings=[s])])
    assert (sightings[0].stamp, sightings[0].track_id, sightings[0].bearing_sigma) == (101.0, 7, 0.002)
    score = score_flight(sightings, truth)
    assert score.detected and score.time_to_detection == pytest.approx(1.0) and score.bearing_rms < 1e-9


def test_two_positions_with_one_stamp_keep_the_first():
    truth = truth_from_odometry([odom(2.0, 5, 0), odom(1.0, 0, 0), odom(1.0, 1, 0)], {}, 0.0, 2.0)
    assert list(truth.times) == [1.0, 2.0] and truth.positions[0][0] == 0.0


def test_too_little_truth_is_named():
    with pytest.raises(ValueError, match="odometry"):
        truth_from_odometry([odom(1.0, 0, 0), odom(1.0, 0, 0)], {}, 0.0, 1.0)
