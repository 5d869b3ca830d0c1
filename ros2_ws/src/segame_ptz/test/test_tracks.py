"""Tracks on synthetic measurements: what is confirmed and reported, and what the clutter cues turn down."""


from segame_ptz.background import Proposal
from segame_ptz.tracks import Measurement, Tracker, TrackerConfig

FOCAL = 674.0  # [px] 1280 px across 87 deg
FPS = 15.0


def run(boxes, rate: float, seconds: float = 4.0, companions: int = 0) -> set:
    """Feed a target moving at `rate` [rad/s] in bearing with blob boxes cycling through `boxes` (w, h);
    return the ids reported in the last second."""
    tracker = Tracker(TrackerConfig())
    reported = set()
    for k in range(int(seconds * FPS)):
        t = k / FPS
        ms = []
        for c in range(companions + 1):
            w, h = boxes[k % len(boxes)]
            p = Proposal(0.0, 0.0, 0, 0, w, h, max(1, int(0.7 * w * h)), 80.0)
            ms.append(Measurement(0.3 + rate * t + c * 0.01, 0.05 + 0.004 * c, 0.7 / FOCAL, FOCAL, p))
        out = tracker.step(t, ms)
        if t > seconds - 1.0:
            reported |= {track.track_id for track, _ in out}
    return reported


def test_a_steady_small_target_is_reported_after_confirmation():
    assert run([(5, 5)], rate=0.02)


def test_a_target_too_fast_for_its_size_is_not():
    assert not run([(5, 5)], rate=0.4)  # 0.4 rad/s on a 5 px blob: ~80 spans/s, a Crazyflie does <= 11


def test_a_flapping_image_is_not():
    assert not run([(6, 2), (3, 6), (5, 3), (2, 6)], rate=0.02)


def test_a_flock_is_not():
    assert not run([(5, 5)], rate=0.02, companions=2)
