"""Tracks on synthetic measurements: what is confirmed and reported, and what the clutter cues turn down."""

import math

from segame_detector.background import Proposal
from segame_detector.tracks import MAX_HISTORY, Measurement, Tracker, TrackerConfig, confirmation_for

FOCAL = 674.0  # [px] 1280 px across 87 deg
FPS = 15.0


def run(boxes, rate: float, seconds: float = 4.0, fps: float = FPS, companions: int = 0, seen=lambda k: True,
        since: float | None = None,
        first: list | None = None, config: TrackerConfig | None = None, fill: float = 0.7, spacing: float = 0.01,
        opening: tuple = (), within_change=lambda k: False, silhouette: float | None = None) -> set:
    """Feed a target moving at `rate` [rad/s] in bearing with blob boxes cycling through `boxes` (w, h) after the
    boxes of `opening`, `fill` of each box foreground, seen in the frames k where seen(k) (found inside a larger
    change where within_change(k)), and `companions` more `spacing` [rad] apart in bearing; return the ids
    reported from `since` (default: the last second) on, and append the time of the first report to `first`.
    Each blob's contrast mass is its peak contrast times its silhouette [px]: its foreground area, or `silhouette`."""
    tracker = Tracker(config or TrackerConfig())
    reported = set()
    since = seconds - 1.0 if since is None else since
    for k in range(int(seconds * fps)):
        t = k / fps
        ms = []
        for c in range(companions + 1 if seen(k) else 0):
            w, h = opening[k] if k < len(opening) else boxes[k % len(boxes)]
            area = max(1, round(fill * w * h))
            p = Proposal(0.0, 0.0, 0, 0, w, h, area, 80.0, 80.0 * (silhouette or area), within_change(k))
            ms.append(Measurement(0.3 + rate * t + c * spacing, 0.05 + 0.004 * c, 0.7 / FOCAL, FOCAL, p))
        out = tracker.step(t, ms)
        if out and first is not None and not first:
            first.append(t)
        if t > since:
            reported |= {track.track_id for track, _ in out}
    return reported


def test_a_steady_small_target_is_reported_after_confirmation():
    assert run([(5, 5)], rate=0.02)


CRAZYFLIE_POSITION_HOLD = TrackerConfig(target_max_speed=1.0)  # a target that flies at most 1 m/s


def test_a_target_too_fast_for_its_size_is_not():
    # 0.4 rad/s on a 5 px blob: ~80 spans/s, a Crazyflie at 1 m/s does <= 11
    assert not run([(5, 5)], rate=0.4, config=CRAZYFLIE_POSITION_HOLD)


def test_a_drone_seen_side_on_at_full_speed_is_reported_and_at_twice_it_is_not():
    # 8x3 px, 18 px of foreground: 2.7 px of equivalent span, a Crazyflie side on at 17 m (3.6 px rotor to rotor);
    # crossing at its 1 m/s it does 0.059 rad/s, 14.5 of those spans per second
    assert run([(8, 3)], rate=0.059, fill=0.75, config=CRAZYFLIE_POSITION_HOLD)
    assert not run([(8, 3)], rate=0.118, fill=0.75, config=CRAZYFLIE_POSITION_HOLD)


def test_by_default_a_target_at_15_m_s_is_reported():
    # the same drone side on at 15 m/s (0.88 rad/s at 17 m): the speed the default covers; at twice it, not
    assert run([(8, 3)], rate=0.88, fill=0.75)
    assert not run([(8, 3)], rate=1.9, fill=0.75)


def test_a_flapping_image_is_not():
    assert not run([(6, 2), (3, 6), (5, 3), (2, 6)], rate=0.02)  # its box
    assert not run([(4, 4), (6, 6)], rate=0.02)  # its silhouette: 11 and 25 px in turn, 0.41 std in ln


def test_a_fading_target_whose_foreground_swings_but_not_its_silhouette_is_not_flapping():
    # 28 and 10 px of foreground in turn (0.51 std in ln), its contrast mass over its peak a steady 16 px: the
    # threshold cuts a fading drone's blurred image narrower, a wing beat changes what is there
    assert run([(8, 5), (5, 3)], rate=0.02, silhouette=16.0)
    assert not run([(8, 5), (5, 3)], rate=0.02, silhouette=None)


def test_a_target_still_on_the_sky_is_judged_by_its_foreground_too():
    # it keeps its background, so what fades is the target (a fixed thing the model learns): the same blobs as a
    # fading drone's, but still on the sky
    config = TrackerConfig(silhouette_min_rate=math.radians(1.0))
    assert not run([(8, 5), (5, 3)], rate=0.0, silhouette=16.0, config=config)
    assert run([(8, 5), (5, 3)], rate=0.02, silhouette=16.0, config=config)  # 1.15 deg/s


def test_a_flock_is_not():
    assert not run([(5, 5)], rate=0.02, companions=2)
    assert not run([(5, 5)], rate=0.02, companions=1, spacing=math.radians(5.5))  # mates a few metres apart
    assert run([(5, 5)], rate=0.02, companions=1, spacing=math.radians(8.0))  # two objects that fly alone


def test_a_target_whose_image_splits_in_two_is_not_its_own_flock():
    # two 5x5 px pieces 0.7 px apart in bearing and 2.7 px in elevation, each tracked: one object (its two rotor
    # pairs, or a track the size gate split off), not two mates; they are closer than their spans (2.7 px each)
    assert run([(5, 5)], rate=0.02, companions=1, spacing=0.001)


def test_a_blob_of_a_pixel_or_two_is_not():
    config = TrackerConfig(min_span=1.0)
    assert not run([(3, 3)], rate=0.005, config=config)  # 6 px of foreground: 2.4 px across, less the rim under 1 px
    assert run([(4, 4)], rate=0.005, config=config)  # 11 px: 1.8 px of span


def test_reporting_starts_once_confirmed_and_the_score_has_held_from_the_first_frames():
    # seen in every frame: scored from the 2nd frame (t = 1/15 s) on at 1, confirmed at the 12th (t = 11/15 s);
    # still on the sky, so the full hold
    for hold, expected in ((0.5, 11 / FPS), (1.4, 1 / FPS + 1.4)):
        first: list = []
        config = TrackerConfig(acquire_score=0.95, acquire_time=hold)  # 12 of 15 frames at 15 fps
        assert run([(5, 5)], rate=0.0, first=first, config=config)
        assert expected - 1e-9 <= first[0] <= expected + 1.5 / FPS, (hold, first)


def test_a_steady_target_that_moves_is_reported_sooner():
    # seen in every frame with a steady blob, crossing 1.15 deg/s: the steady hold of 0.9 s from the 2nd frame
    first: list = []
    assert run([(5, 5)], rate=0.02, first=first)
    assert 1 / FPS + 0.9 - 1e-9 <= first[0] <= 1 / FPS + 0.9 + 1.5 / FPS, first
    # the full 1.4 s for one still on the sky, and for one whose silhouette swings by 0.27 std in ln (29 and 50 px
    # of 7x6 and 9x8 px boxes in turn: under the flapping limit of the score, over the steady limit)
    for boxes, rate in (([(5, 5)], 0.0), ([(7, 6), (9, 8)], 0.02)):
        first = []
        assert run(boxes, rate=rate, first=first)
        assert first[0] >= 1 / FPS + 1.4 - 1e-9, (boxes, rate, first)


def test_a_target_whose_first_blobs_grow_is_reported_without_waiting_for_them_to_age():
    # the pan reveals the target, or the model learnt it into the background: its first blobs grow to its size
    first: list = []
    assert run([(17, 7)], rate=0.02, opening=((4, 4), (9, 7)), first=first)
    assert first[0] <= 1 / FPS + 1.4 + 1.5 / FPS  # the hold from the first frames, not from the 21st hit


def test_a_target_seen_only_in_fits_is_not():
    fits = lambda k: k % 10 != 0  # noqa: E731 - 27 of 30 frames: confirmed (24), steadiness 0.9 < 0.95
    assert not run([(5, 5)], rate=0.02, seconds=8.0, seen=fits, since=0.0, config=TrackerConfig(acquire_score=0.95))


def test_an_acquired_target_is_reported_through_dips():
    dips = lambda k: k < 60 or k % 5 != 0  # noqa: E731 - steady for 4 s, then missed in one frame of five
    assert run([(5, 5)], rate=0.02, seconds=8.0, seen=dips)


def test_a_target_found_only_inside_larger_changes_never_starts_a_track_but_keeps_one_seen_before():
    config = TrackerConfig(within_change_min_hits=6)
    everywhere = lambda k: True  # noqa: E731
    assert not run([(5, 5)], rate=0.02, since=0.0, within_change=everywhere, config=config)
    # seen on its own for 8 frames, then the target flies into a crown's sway: found inside it from then on
    after_8_frames = lambda k: k >= 8  # noqa: E731
    assert run([(5, 5)], rate=0.02, seconds=6.0, within_change=after_8_frames, config=config)
    after_4_frames = lambda k: k >= 4  # noqa: E731 - 4 hits: too few to be extended so
    assert not run([(5, 5)], rate=0.02, seconds=6.0, since=0.0, within_change=after_4_frames, config=config)


def test_a_tall_blob_is_not():
    assert not run([(3, 8)], rate=0.005, config=TrackerConfig(max_aspect=1.5))  # a pole, a trunk, a crown
    assert run([(8, 3)], rate=0.005, config=TrackerConfig(max_aspect=1.5))  # a quadrotor side on


def test_a_blob_that_fills_little_of_its_box_is_not():
    config = TrackerConfig(min_fill=0.6)
    assert not run([(9, 6)], rate=0.005, fill=0.4, config=config)  # 22 of 54 px: a slanted wing streak
    assert run([(9, 5)], rate=0.005, fill=0.8, config=config)  # 36 of 45 px: a quadrotor's bar


def test_a_close_drone_whose_x_shows_is_reported_and_a_wing_streak_is_not():
    assert run([(15, 10)], rate=0.005, fill=0.57)  # 86 of 150 px: the X frame from below, 9 m away
    assert not run([(15, 10)], rate=0.005, fill=0.48)  # the fullest bird seen


def test_a_track_does_not_take_over_a_blob_of_another_size():
    tracker = Tracker(TrackerConfig(max_size_ratio=3.0))
    ids = []
    for k in range(40):
        w = 5 if k < 20 else 20  # at the same place, a blob four times as wide: another object
        p = Proposal(0.0, 0.0, 0, 0, w, w, int(0.7 * w * w), 80.0, 80.0 * int(0.7 * w * w))
        tracker.step(k / FPS, [Measurement(0.3, 0.05, 0.7 / FOCAL, FOCAL, p)])
        ids.append({tr.track_id for tr in tracker.tracks if tr.hits[-1]})
    assert ids[19] and ids[39] and not ids[19] & ids[39]


def test_one_missed_frame_does_not_restart_the_acquisition_hold():
    steady, missed, twice = [], [], []
    run([(5, 5)], rate=0.02, first=steady)
    run([(5, 5)], rate=0.02, first=missed, seen=lambda k: k != 12)  # one miss inside the 1.4 s hold
    run([(5, 5)], rate=0.02, first=twice, seen=lambda k: k not in (10, 12))  # two: the hold starts over
    assert steady and missed and twice
    # a miss loses the shorter hold of a track seen in every frame, not the hold itself
    assert missed[0] <= TrackerConfig().acquire_time + 1.5 / FPS, (steady, missed)
    assert twice[0] >= missed[0] + 0.5, (missed, twice)


def test_confirmation_counts_the_frames_of_a_second_of_stream_time():
    config = TrackerConfig(confirm_window=1.0, confirm_fraction=0.8, confirm_min_frames=4, confirm_min_hits=3)
    rules = {fps: confirmation_for(config, 1.0 / fps) for fps in (15.0, 10.0, 5.0, 3.0, 1.0)}
    assert {fps: (r.hits, r.window) for fps, r in rules.items()} == {
        15.0: (12, 15), 10.0: (8, 10), 5.0: (4, 5), 3.0: (3, 4), 1.0: (3, 4)}
    assert (confirmation_for(config, None).hits, confirmation_for(config, None).window) == (3, 4)


def test_a_slow_stream_confirms_and_reports_in_about_the_same_stream_time():
    # the same steady target judged at 15 fps and, on a loaded machine, at 3 fps: both reported, the slow stream
    # within a frame or so of the fast one's stream time (12 of 15 frames would take it 4 s at 3 fps)
    times = {}
    for fps in (15.0, 3.0):
        first: list = []
        assert run([(5, 5)], rate=0.02, fps=fps, seconds=4.0, first=first, since=0.0), fps
        times[fps] = first[0]
    assert times[15.0] <= 1.1, times
    assert times[3.0] <= times[15.0] + 1.0 / 3.0 + 1e-9, times


def test_a_slow_stream_lets_a_change_extend_a_track_seen_as_long_in_stream_time():
    # the 6 hits within_change_min_hits asks at 15 fps are 0.4 s: at 3 fps a track seen on its own for its first
    # 3 frames (1 s, confirm_min_hits) is extended inside a crown's sway, one seen for 2 frames is not
    config = TrackerConfig(within_change_min_hits=6)
    after_3_frames = lambda k: k >= 3  # noqa: E731
    assert run([(5, 5)], rate=0.02, fps=3.0, seconds=6.0, within_change=after_3_frames, config=config)
    after_2_frames = lambda k: k >= 2  # noqa: E731
    assert not run([(5, 5)], rate=0.02, fps=3.0, seconds=6.0, since=0.0, within_change=after_2_frames,
                   config=config)


def test_a_slow_stream_forgets_a_swing_of_the_image_in_the_same_stream_time():
    # the first 4 s swing (6 and 45 px silhouettes in turn), then the image holds still; judged at 15 fps and at
    # 3 fps (a loaded machine), the flapping cue forgets the swing in the same stream time, so the slow stream reports
    # within a frame or so of the fast one (a cue over its last 20 blobs holds them 6.7 s at 3 fps). The 3 s holds
    # keep either stream from being reported before its cue has judged the swing
    config = TrackerConfig(acquire_time=3.0, steady_acquire_time=3.0)
    times = {}
    for fps in (15.0, 3.0):
        first: list = []
        swing = [(3, 3), (8, 8)] * round(2 * fps)
        assert run([(5, 5)], rate=0.02, fps=fps, seconds=16.0, opening=swing, first=first, since=0.0, config=config)
        times[fps] = first[0]
    assert 4.0 + 3.0 < times[15.0] <= 10.0, times
    assert times[3.0] <= times[15.0] + 1.0 / 3.0 + 1e-9, times


def test_a_piece_found_inside_a_change_extends_the_track_but_not_its_shape():
    # a drone side on (8x3 px) that merges with an edge the warp misplaces in one frame of seven, where the hat filter
    # finds only a 2x1 px piece of it: the piece keeps the track, and is no wing beat
    boxes = [(8, 3)] * 3 + [(2, 1)] + [(8, 3)] * 3
    assert run(boxes, rate=0.059, fill=0.75, within_change=lambda k: k % 7 == 3)


def test_a_tracks_hit_count_is_its_records_sum_past_the_record_s_length():
    # seen in 3 of every 4 frames for twice the record's length: the oldest entries fall out of both alike
    tracker = Tracker(TrackerConfig())
    for k in range(2 * MAX_HISTORY):
        p = Proposal(0.0, 0.0, 0, 0, 5, 4, 14, 60.0, 840.0)
        tracker.step(k / 15.0, [Measurement(0.3, 0.05, 0.7 / FOCAL, FOCAL, p)] if k % 4 != 3 else [])
        (track,) = tracker.tracks
        assert track.hit_count == sum(track.hits), k
    assert len(track.hits) == MAX_HISTORY and track.hit_count == 3 * MAX_HISTORY // 4
