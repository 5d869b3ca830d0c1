"""fly_pending's retries against a stop: a failing flight is flown again, a stopped trial flies nothing more."""

import threading
from types import SimpleNamespace

import pytest
from segame_trial.run import ATTEMPTS, facility_order, fly_pending, placement
from segame_trial.trial import RecordFile, pending


class FailingRunner:
    """Every flight fails as rclpy fails one when a signal is raised inside its spin; `on_fly` runs first."""

    def __init__(self, on_fly=lambda: None) -> None:
        self.settings = SimpleNamespace(startup=20.0)
        self.flown = 0
        self.on_fly = on_fly

    def fly(self, draw):
        self.flown += 1
        self.on_fly()
        raise RuntimeError("Unable to convert call argument to Python object")


def test_failing_flights_are_tried_again_then_left_for_a_rerun(tmp_path):
    records = RecordFile(tmp_path / "records.jsonl")
    draws = pending(records, 1, 0)
    runner = FailingRunner()
    assert fly_pending(runner, records, draws) == []
    assert runner.flown == ATTEMPTS * len(draws)
    assert runner.settings.startup == 20.0 * 2 ** (ATTEMPTS * len(draws))


def test_a_stopped_trial_ends_at_the_failing_flight_and_flies_no_other(tmp_path):
    records = RecordFile(tmp_path / "records.jsonl")
    draws = pending(records, 2, 0)
    stop = threading.Event()
    runner = FailingRunner(on_fly=stop.set)  # the SIGTERM arrives during the first flight
    with pytest.raises(KeyboardInterrupt):
        fly_pending(runner, records, draws, stopped=stop.is_set)
    assert runner.flown == 1


def test_flights_go_round_by_round_grouped_by_placement_so_cameras_move_once_a_round(tmp_path):
    records = RecordFile(tmp_path / "records.jsonl")
    draws = pending(records, 3, 0)
    order = facility_order(draws)
    assert sorted(order, key=lambda d: (d.flight, d.scenario)) == sorted(draws, key=lambda d: (d.flight, d.scenario))
    assert [d.flight for d in order] == sorted(d.flight for d in draws)  # still round by round
    placements = [placement(d.scenario) for d in order]
    assert placements == ["d0", "d0", "d*", "d*", "d*", "d*", "d0", "d0", "d0", "d0", "d*", "d*"]
    moves = sum(a != b for a, b in zip(placements, placements[1:], strict=False))
    assert moves == 3  # once a round; the interleaved order moved them at each of its 11 steps
    assert sum(placement(a.scenario) != placement(b.scenario) for a, b in zip(draws, draws[1:], strict=False)) == 11
