import math

import numpy as np
import pytest
from scipy.stats import binomtest
from segame_trial.scoring import (
    Gates,
    Sighting,
    Truth,
    in_view_detection,
    score_flight,
    summarize,
    wilson_interval,
)

OMEGA = 0.2  # [rad/s] the drone circles the camera at this angular rate
RADIUS = 50.0


def circling_truth() -> Truth:
    t = np.linspace(0.0, 20.0, 401)
    pos = np.stack([10.0 + RADIUS * np.cos(OMEGA * t), -5.0 + RADIUS * np.sin(OMEGA * t), np.full_like(t, 8.0)], 1)
    return Truth(times=t, positions=pos, mounts={"cam": (10.0, -5.0, 4.0), "far": (200.0, 0.0, 4.0)},
                 start=2.0, end=20.0)


def sighting(t: float, bearing: float, track: int = 1, camera: str = "cam") -> Sighting:
    return Sighting(camera, t, bearing, 0.0, 0.01, 0.01, track)


@pytest.mark.parametrize(("k", "n"), [(0, 10), (1, 10), (5, 10), (9, 10), (10, 10), (37, 120), (3, 4)])
def test_wilson_matches_scipy(k, n):
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(ci.low, abs=1e-12)
    assert hi == pytest.approx(ci.high, abs=1e-12)


def test_wilson_holds_the_observed_proportion_for_every_count():
    # a figure's error bars are p minus each end: an end past p by rounding (10/10: 1 - 1e-16) is a negative bar
    outside = [(k, n) for n in range(1, 201) for k in range(n + 1)
               if not wilson_interval(k, n)[0] <= k / n <= wilson_interval(k, n)[1]]
    assert outside == []


def test_wilson_refuses_impossible_counts():
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(3, 2)


def test_sightings_on_truth_match_and_their_error_is_measured_at_the_stamp():
    truth = circling_truth()
    rng = np.random.default_rng(4)
    noise = rng.normal(0.0, 0.002, 30)
    stamps = np.linspace(5.0, 11.0, 30)
    sightings = [sighting(t, OMEGA * t + e) for t, e in zip(stamps, noise, strict=True)]
    score = score_flight(sightings, truth)
    assert score.detected and score.matched == 30 and score.false_tracks == 0
    assert score.time_to_detection == pytest.approx(3.0)
    assert score.bearing_rms == pytest.approx(math.sqrt(np.mean(noise**2)), rel=1e-6)


def test_a_late_stamp_matches_inside_the_time_gate_but_shows_as_bearing_error():
    truth = circling_truth()
    late = 0.3  # the bearing was true 0.3 s before the stamp
    score = score_flight([sighting(8.0, OMEGA * (8.0 - late))], truth, Gates(bearing=math.radians(1.0), time=0.5))
    assert score.detected
    assert score.bearing_rms == pytest.approx(OMEGA * late, rel=1e-6)
    missed = score_flight([sighting(8.0, OMEGA * (8.0 - 1.0))], truth, Gates(bearing=math.radians(1.0), time=0.5))
    assert not missed.detected


def test_a_track_off_truth_is_a_false_track_and_the_rate_is_per_hour():
    truth = circling_truth()
    good = [sighting(6.0 + 0.1 * i, OMEGA * (6.0 + 0.1 * i), track=1) for i in range(5)]
    off = [sighting(6.0 + 0.1 * i, OMEGA * (6.0 + 0.1 * i) + math.radians(20), track=2) for i in range(5)]
    wrong_camera = [sighting(7.0, OMEGA * 7.0, track=1, camera="far")]  # right bearing from the wrong mount
    # a track that matched once and then drifted off truth is the drone's track, not a false one
    drifted = [sighting(9.0, OMEGA * 9.0, track=3)] + [sighting(9.1 + 0.1 * i, 2.5, track=3) for i in range(3)]
    score = score_flight(good + off + wrong_camera + drifted, truth)
    assert (score.tracks, score.false_tracks, score.matched) == (4, 2, 6)
    summary = summarize([score, score_flight([], truth)])
    assert (summary.flights, summary.detected) == (2, 1)
    assert summary.false_tracks_per_hour == pytest.approx(2 / (36.0 / 3600.0))
    assert summary.interval == pytest.approx(wilson_interval(1, 2))


def test_bearings_wrap_across_pi():
    t = np.array([0.0, 10.0])
    truth = Truth(t, np.array([[-50.0, 0.1, 0.0], [-50.0, -0.1, 0.0]]), {"cam": (0.0, 0.0, 0.0)}, 0.0, 10.0)
    score = score_flight([sighting(0.0, -math.pi + 0.001)], truth, Gates(bearing=0.01, time=0.0, time_samples=1))
    assert score.detected and score.bearing_rms < 0.01


def test_unknown_camera_is_named():
    with pytest.raises(ValueError, match="camera_id"):
        score_flight([sighting(5.0, 0.0, camera="nope")], circling_truth())


def test_the_floors_in_view_flights_and_their_detected_share_by_hand():
    # (longest stretch in view [s], detected): 2.0 counts (>= 2 s), 1.99 does not, None is not known
    flights = [(None, True), (1.99, True), (2.0, False), (5.5, True), (0.0, False), (3.0, True)]
    found = in_view_detection(flights)
    assert (found.in_view, found.detected) == (3, 2)
    assert found.fraction == pytest.approx(2 / 3)
    assert in_view_detection(flights, min_seconds=3.0).in_view == 2
    assert in_view_detection([(1.0, True)]).fraction is None
    truth = circling_truth()
    scores = [score_flight([sighting(6.0, OMEGA * 6.0)] if hit else [], truth) for _, hit in flights]
    summary = summarize(scores, [s for s, _ in flights])
    assert summary.in_view == found and summary.detected == sum(s.detected for s in scores)
    assert summarize(scores).in_view is None
    with pytest.raises(ValueError, match="seconds in view"):
        summarize(scores, [1.0])
