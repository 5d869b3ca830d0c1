"""The shared retry delay: doubling to its cap, jittered downwards only, a floor honoured."""

from segame_common.backoff import Backoff


def test_backoff_doubles_to_its_cap_and_honours_a_floor():
    import random

    b = Backoff(base=0.5, cap=4.0, rng=random.Random(1))
    delays = [b.next_delay() for _ in range(6)]
    nominal = [0.5, 1.0, 2.0, 4.0, 4.0, 4.0]
    assert all(0.8 * n <= d <= n for d, n in zip(delays, nominal, strict=True))  # jitter never passes the cap
    assert b.next_delay(floor=60.0) == 60.0
    b.reset()
    assert b.next_delay() <= 0.6


def test_backoff_survives_any_number_of_failures():
    b = Backoff(base=0.5, cap=4.0)
    b.failures = 10_000  # a link down for days
    assert 3.2 <= b.next_delay() <= 4.0
