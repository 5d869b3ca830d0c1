"""The fake cameras' pan axis on a hand-driven clock: speeds per level, latency, coast, end stops, counts."""

import pytest
from segame_sim.fakes.pan_model import PanModel, PanModelConfig, tier_speed


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def model(**config) -> tuple[PanModel, Clock]:
    clock = Clock()
    return PanModel(PanModelConfig(**config), clock=clock), clock


def test_moves_at_the_level_speed_after_the_latency():
    m, clock = model(latency=0.2, start_pan=100.0, counts_per_degree=16.0)
    m.command(+1, 3)
    clock.t += 0.2
    assert m.pan_degrees() == pytest.approx(100.0)
    clock.t += 2.0
    assert m.pan_degrees() == pytest.approx(100.0 + 2.0 * tier_speed(3))
    assert m.counts() == round(m.pan_degrees() * 16.0)


def test_stop_coasts_for_the_coast_time():
    m, clock = model(latency=0.0, start_pan=100.0, coast_time=1.09)
    m.command(-1, 5)
    clock.t += 1.0
    m.command(0)
    clock.t += 3.0
    assert m.pan_degrees() == pytest.approx(100.0 - (1.0 + 1.09) * tier_speed(5))
    assert not m.moving()


def test_end_stops_hold():
    m, clock = model(latency=0.0, start_pan=350.0)
    m.command(+1, 5)
    clock.t += 10.0
    assert m.pan_degrees() == pytest.approx(355.0)
    assert not m.moving()


def test_speed_table_beyond_the_measured_levels_is_linear():
    assert tier_speed(6) - tier_speed(5) == pytest.approx(tier_speed(7) - tier_speed(6))
    assert tier_speed(0) == tier_speed(1) and tier_speed(99) == tier_speed(64)
