"""The tracker's "extreme" turn scoring against closed forms: a Stop's predicted peak, and a turn caught up."""

import numpy as np
import pytest
from segame_ptz.calibration import Calibration
from segame_ptz.tracking import STOP, HeldPlans, PanTracker, caught_up

LATENCY, COAST, SPEED_PER_LEVEL = 0.25, 1.0, 1.1  # [s], [s], [deg/s]: a linear coast over 1 s covers v / 2 deg


def linear_coast_calibration() -> Calibration:
    speeds = [SPEED_PER_LEVEL * k for k in range(1, 9)]
    return Calibration("cam", 10.0, list(range(1, 9)), speeds, [v * COAST / 2.0 for v in speeds], LATENCY,
                       coast_duration=[COAST] * 8, coast_exponent=1.0)


def turn_at(now: float, extreme: float, turn: float, speed: float = 8.0):
    """A schedule rising at `speed` to `extreme` at `now + turn`, then falling."""
    return lambda t: extreme - speed * np.abs(np.asarray(t) - (now + turn))


@pytest.mark.parametrize("short", [0.0, 0.4, 1.5])  # [deg] where the Stop's coast ends, short of the extreme
def test_a_stop_is_scored_by_where_its_coast_ends(short):
    """Moving at 7.7 deg/s, a Stop sent now peaks at p + v latency + v T / 2 (closed form of a linear decay): no
    penalty within the tolerance, the weight times the squared miss beyond it; not the position at the planned
    instant, where the axis is still coasting."""
    cal = linear_coast_calibration()
    tracker = PanTracker(cal, turn_scoring="extreme", extreme_tolerance=0.5, extreme_weight=10.0)
    now, v = 100.0, cal.speeds[6]
    tracker.motion.direction, tracker.motion.level_index, tracker.motion.since = 1, 6, now - 5.0
    tracker.motion.acting = [(now - 5.0 + LATENCY, v)]
    extreme = 200.0
    position = extreme - short - v * LATENCY - v * COAST / 2.0
    samples = tracker._samples(now, turn_at(now, extreme, turn=0.6))
    assert list(samples.turn_signs) == [1.0] and samples.planned[0] == pytest.approx(extreme, abs=0.1)
    held = HeldPlans.of([tracker.predict_held(now, position, STOP)])
    penalty = tracker._held_missed_extremes(held, held.at(samples.times[None, :]), samples)[0]
    assert penalty == pytest.approx(10.0 * max(short - 0.5, 0.0) ** 2, abs=0.05)


def test_a_turn_that_has_caught_up_with_the_sweep_costs_nothing_more():
    """After the turn the axis lies beyond the schedule (error +1.0): moving back (-1) it catches up where the error
    changes sign, and nothing more is charged. Moving on (+1), the same crossing is the axis falling behind (a slow
    level after a coast): charged in full. So are a Stop and a plan that does not turn."""
    err = np.array([[0.3, 1.0, 0.5, -0.2, 0.4], [0.3, 1.0, 0.5, 0.2, 0.1]])
    after = np.broadcast_to([False, True, True, True, True], err.shape)  # the turn ends after the first instant
    np.testing.assert_allclose(caught_up(err, after, True, -1.0), [[0.3, 1.0, 0.5, 0.0, 0.0], err[1]])
    np.testing.assert_allclose(caught_up(err, after, True, np.array([[-1.0], [-1.0]])), [[0.3, 1.0, 0.5, 0.0, 0.0],
                                                                                         err[1]])
    for direction in (1.0, 0.0):
        np.testing.assert_allclose(caught_up(err, after, True, direction), err)
    np.testing.assert_allclose(caught_up(err, after, False, -1.0), err)  # a plan that does not turn keeps its error


def test_an_unknown_turn_scoring_is_refused():
    with pytest.raises(ValueError, match="turn_scoring"):
        PanTracker(linear_coast_calibration(), turn_scoring="peak")


def test_the_calibration_chooses_the_turn_scoring():
    """Long gradual coasts: "both" at a quarter of the weight; long ones that stop quickly: "extreme"; a short one
    or a halt: "instant"."""
    from dataclasses import replace

    from segame_ptz.tracking import turn_scoring_for

    linear = linear_coast_calibration()
    assert turn_scoring_for(linear) == ("both", 5.0)
    assert PanTracker(linear).turn_scoring == "both" and PanTracker(linear).turn_weight == 5.0
    assert PanTracker(linear, turn_weight=12.0).turn_weight == 12.0
    assert PanTracker(linear).turn_plans and not PanTracker(linear, turn_plans=False).turn_plans
    for quick in (replace(linear, coast_exponent=0.0, coast_decay=4.0), replace(linear, coast_exponent=3.0)):
        assert turn_scoring_for(quick) == ("extreme", 20.0) and PanTracker(quick).turn_scoring == "extreme"
        assert PanTracker(quick).turn_plans and not PanTracker(quick, turn_plans=False).turn_plans
    for other in (replace(linear, coast_duration=[0.3] * 8), replace(linear, coast_exponent=0.0, coast_decay=4.0,
                                                                    coast_duration=[0.45] * 8),
                  replace(linear, coast_exponent=0.0)):
        assert turn_scoring_for(other) == ("instant", 20.0) and PanTracker(other).turn_scoring == "instant"


def test_both_scores_the_planned_instant_and_the_predicted_extreme():
    """"both": the turn's planned instant is one more sample at the turn weight, and the Stop's predicted peak
    1.5 deg short of the extreme pays the extreme penalty (10 x 1.0^2 beyond the 0.5 deg tolerance)."""
    cal = linear_coast_calibration()
    tracker = PanTracker(cal, turn_scoring="both", turn_weight=5.0, extreme_tolerance=0.5)
    now, v = 100.0, cal.speeds[6]
    tracker.motion.direction, tracker.motion.level_index, tracker.motion.since = 1, 6, now - 5.0
    tracker.motion.acting = [(now - 5.0 + LATENCY, v)]
    extreme = 200.0
    samples = tracker._samples(now, turn_at(now, extreme, turn=0.6))
    scored = samples.weights > 0
    assert scored.sum() == tracker.samples + 1
    assert samples.weights[scored][-1] == pytest.approx(5.0 * samples.weights[scored][0])
    assert samples.times[scored][-1] == pytest.approx(now + 0.6, abs=0.02)
    held = HeldPlans.of([tracker.predict_held(now, extreme - 1.5 - v * LATENCY - v * COAST / 2.0, STOP)])
    assert tracker._held_missed_extremes(held, held.at(samples.times[None, :]), samples)[0] == \
        pytest.approx(10.0, abs=0.05)


def fast_coast_calibration() -> Calibration:
    """A 1.0 s coast that brakes hard (speed exp(-4 s), then halt), 1.2 deg/s per level, 40 ms latency: the 25
    counts/deg camera of bench_ptz's matrix, whose overshoot is v T (1 - e^-4) / 4."""
    speeds = [1.2 * k for k in range(1, 10)]
    return Calibration("cam", 25.0, list(range(1, 10)), speeds, [v * (1.0 - np.exp(-4.0)) / 4.0 for v in speeds],
                       0.04, coast_duration=[1.0] * 9, coast_decay=4.0)


@pytest.mark.parametrize("turn", [1.1, 1.2])  # [s] to the schedule's turn
def test_a_fast_coast_holds_its_level_and_bursts_later(turn):
    """On the sweep at 7.2 deg/s, the turn at 8 deg/s 1.1-1.2 s ahead: a fast-stopping coast reaches the extreme
    only from a burst, and with two commands the burst goes now and runs ahead of the sweep for the rest of it.
    The turn plans (a level either side of the sweep's speed, the burst after a delay, then the Stop) keep to the
    sweep now."""
    cal = fast_coast_calibration()
    now, extreme = 100.0, 200.0
    schedule = turn_at(now, extreme, turn)
    choices = {}
    for turn_plans in (True, False):
        tracker = PanTracker(cal, turn_plans=turn_plans)
        m = tracker.motion
        m.direction, m.level_index, m.since, m.acting = 1, 5, now - 5.0, [(now - 5.0 + cal.latency, cal.speeds[5])]
        choices[turn_plans] = tracker.choose(now, schedule(now), schedule)
    assert choices[True] in ((1, 5), (1, 6))  # 7.2 or 8.4 deg/s: the levels either side of the sweep's speed
    assert choices[False][0] == 1 and choices[False][1] > 6
