"""The Odometry truth's schedule (truth_process.next_deadline): absolute deadlines, so a late wake-up costs no tick
and the mean rate holds; only a backlog longer than MAX_BACKLOG (the process stopped) is dropped."""

import pytest
from segame_sim.truth_process import MAX_BACKLOG, next_deadline

PERIOD = 0.02  # [s] 50 Hz


def ticks(wakeups: list[float], start: float = 0.0) -> list[float]:
    """The deadlines a loop publishing at each of `wakeups` [s] (its late wake-ups) sets itself, in turn."""
    deadline, deadlines = start, []
    for now in wakeups:
        deadline = next_deadline(deadline, PERIOD, now)
        deadlines.append(deadline)
    return deadlines


def test_on_time_ticks_follow_the_schedule():
    assert ticks([0.0, 0.02, 0.04]) == pytest.approx([0.02, 0.04, 0.06])


def test_a_late_tick_keeps_the_next_on_schedule():
    """Woken 50 ms late for the tick due at 0.02 s: the ticks due at 0.04 and 0.06 s are already due (published at
    once), and the schedule goes on from there, not from the late instant."""
    assert ticks([0.0, 0.07, 0.07, 0.07]) == pytest.approx([0.02, 0.04, 0.06, 0.08])


def test_a_backlog_longer_than_max_backlog_restarts_the_schedule():
    late = 1.0 + MAX_BACKLOG
    assert ticks([0.0, late]) == pytest.approx([0.02, late])


def test_the_mean_rate_holds_with_a_late_wakeup_every_fifth_tick():
    """Every fifth wake-up 50 ms late (two and a half periods; then the loop publishes what is due at once): over
    10 s, all 500 ticks."""
    deadline, published, now = 0.0, 0, 0.0
    while now < 10.0:
        published += 1
        deadline = next_deadline(deadline, PERIOD, now)
        now = max(now, deadline) + (0.05 if published % 5 == 0 else 0.0)
    assert published == pytest.approx(10.0 / PERIOD, abs=2)
