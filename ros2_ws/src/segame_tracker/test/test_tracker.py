"""The tracker core on synthetic sightings of known flights."""

import math
from dataclasses import replace

import numpy as np
import pytest
from segame_tracker.config import TrackerConfig
from segame_tracker.geometry import angles
from segame_tracker.synthetic import SweepCamera, observe
from segame_tracker.tracker import FUSED, LATENCY_MEMORY, RAY, FusedTracker, Sighting

PLAN = "plan-a"
WIDE = math.radians(170.0)


def line_flight(start, end, speed=2.0):
    start, end = np.asarray(start, float), np.asarray(end, float)
    duration = float(np.linalg.norm(end - start)) / speed
    times = np.arange(0.0, duration, 0.01)
    return times, start + np.outer(times / duration, end - start)


def run(tracker, cameras, times, positions, seed=0, delay=0.12, tick=0.1, extra=(), after=0.0):
    """Feed the sightings as they would arrive; returns every snapshot (time, tracks, ended)."""
    tracker.set_plan(PLAN, {c.camera_id: np.array(c.position) for c in cameras})
    seen = [o.sighting for o in observe(cameras, times, positions, np.random.default_rng(seed), PLAN)]
    queue = sorted([(s.t + delay, s) for s in list(seen) + list(extra)], key=lambda a: a[0])
    snaps, k = [], 0
    for now in np.arange(tick, times[-1] + after, tick):
        while k < len(queue) and queue[k][0] <= now:
            tracker.add(queue[k][1], now)
            k += 1
        tracker.advance(now)
        snaps.append((now,) + tracker.snapshot(now))
    return snaps


def at(times, positions, t):
    return np.array([np.interp(t, times, positions[:, i]) for i in range(3)])


def two_cameras():
    return [SweepCamera("west", (0.0, 0.0, 4.0), math.radians(45)), SweepCamera("east", (30.0, 0.0, 4.0),
                                                                                 math.radians(135))]


def test_two_cameras_one_drone_give_one_confirmed_3d_track():
    cams = two_cameras()
    times, pos = line_flight((5, 15, 8), (25, 18, 9))
    tracker = FusedTracker()
    snaps = run(tracker, cams, times, pos)
    now, tracks, _ = snaps[-1]
    assert len(tracks) == 1
    track = tracks[0]
    assert track.kind == FUSED and track.confirmed and track.cameras == ("east", "west")
    assert np.linalg.norm(track.position - at(times, pos, now)) < 0.5
    assert np.linalg.norm(track.velocity - (pos[-1] - pos[0]) / times[-1]) < 0.5
    # the first camera's ray track is promoted by the second camera's first sighting: one id throughout
    assert tracker.counts["promoted"] == 1 and tracker.counts["started"] == 1
    assert {t.track_id for _, ts, _ in snaps for t in ts} == {track.track_id}
    assert track.cue_camera in ("east", "west")


def test_sightings_of_another_plan_an_unknown_camera_or_bad_values_are_counted_and_ignored():
    cams = two_cameras()
    times, pos = line_flight((5, 15, 8), (25, 18, 9))
    b, e = angles(at(times, pos, 5.0)[None], np.array([0.0, 0.0, 4.0]))[0]
    extra = [Sighting(5.0, "west", "plan-b", float(b), float(e), 0.01, 0.01, 77),
             Sighting(5.0, "north", PLAN, float(b), float(e), 0.01, 0.01, 78),
             Sighting(5.0, "west", PLAN, math.nan, float(e), 0.01, 0.01, 79),
             Sighting(5.0, "west", PLAN, float(b), float(e), 0.0, 0.01, 80)]
    tracker = FusedTracker()
    snaps = run(tracker, cams, times, pos, extra=extra)
    assert tracker.counts["other_plan"] == 1 and tracker.counts["unknown_camera"] == 1
    assert tracker.counts["invalid"] == 2
    assert len(snaps[-1][1]) == 1


def test_one_camera_gives_a_ray_track_with_unknown_range():
    cam = two_cameras()[0]
    times, pos = line_flight((5, 15, 8), (15, 20, 8))
    tracker = FusedTracker()
    now, tracks, _ = run(tracker, [cam], times, pos)[-1]
    assert len(tracks) == 1
    track = tracks[0]
    assert track.kind == RAY and not track.confirmed and track.position is None
    truth = angles(at(times, pos, track.last_update)[None], np.array(cam.position))[0]
    assert abs(track.ray.bearing - truth[0]) < 4 * track.ray.bearing_sigma


def test_hand_over_from_one_camera_to_another_keeps_one_track():
    """West sees the first 60% (within 42 m), east the last 60%, a wide camera in the middle all of it:
    one track id from start to end, east joins it and west leaves it."""
    cams = [SweepCamera("west", (0.0, 0.0, 4.0), math.radians(80), hfov=WIDE, max_range=42.0),
            SweepCamera("mid", (30.0, -10.0, 4.0), math.radians(90), hfov=WIDE, max_range=60.0),
            SweepCamera("east", (60.0, 0.0, 4.0), math.radians(100), hfov=WIDE, max_range=42.0)]
    times, pos = line_flight((0, 20, 8), (60, 20, 8))
    tracker = FusedTracker()
    snaps = run(tracker, cams, times, pos)
    ids = {t.track_id for _, ts, _ in snaps for t in ts if t.kind == FUSED}
    assert len(ids) == 1
    final = snaps[-1][1][0]
    assert final.cameras == ("east", "mid")
    assert tracker.counts["handovers"] >= 1
    assert np.linalg.norm(final.position - at(times, pos, snaps[-1][0])) < 1.0
    middle = [t for now, ts, _ in snaps for t in ts if abs(now - times[-1] / 2) < 0.05]
    assert middle and set(middle[0].cameras) == {"west", "mid", "east"}


def test_a_lost_track_ends():
    cams = two_cameras()
    times, pos = line_flight((5, 15, 8), (25, 18, 9))
    cfg = TrackerConfig()
    tracker = FusedTracker(cfg)
    snaps = run(tracker, cams, times, pos, after=cfg.lost_timeout + 1.0)
    last_live = max(now for now, ts, _ in snaps if ts)
    ended = [(now, e) for now, _, e in snaps if e]
    assert snaps[-1][1] == []
    assert len(ended) == 1 and ended[0][0] == pytest.approx(last_live + 0.1)
    assert times[-1] + cfg.lost_timeout - 0.2 < ended[0][0] < times[-1] + cfg.lost_timeout + cfg.reorder_delay + 0.3


def test_clutter_is_capped():
    """Rays in random directions from three cameras, each its own detector track: never more tracks than
    max_tracks, the rest counted."""
    rng = np.random.default_rng(4)
    cams = two_cameras() + [SweepCamera("north", (15.0, 40.0, 4.0), -math.pi / 2)]
    tracker = FusedTracker(replace(TrackerConfig(), max_tracks=8))
    tracker.set_plan(PLAN, {c.camera_id: np.array(c.position) for c in cams})
    for k in range(600):
        t = 0.01 * k
        s = Sighting(t, cams[k % 3].camera_id, PLAN, rng.uniform(-math.pi, math.pi), rng.uniform(0, 0.5), 0.01, 0.01,
                     k + 1)
        tracker.add(s, t)
        tracker.advance(t)
        assert len(tracker.tracks) <= 8
    assert tracker.counts["track_cap"] > 0


def test_sightings_arriving_out_of_order_are_filtered_in_time_order():
    """West's sightings arrive 0.15 s late, east's 0.02 s, each with jitter: the same state as when
    every sighting is filtered in capture order."""
    cams = two_cameras()
    times, pos = line_flight((5, 15, 8), (25, 18, 9))
    seen = [o.sighting for o in observe(cams, times, pos, np.random.default_rng(0), PLAN)]
    mounts = {c.camera_id: np.array(c.position) for c in cams}
    end = times[-1] + TrackerConfig().max_reorder_delay + 0.5
    reference = FusedTracker()
    reference.set_plan(PLAN, mounts)
    for s in seen:
        reference.add(s, s.t)
    reference.advance(end)
    rng = np.random.default_rng(9)
    tracker = FusedTracker()
    tracker.set_plan(PLAN, mounts)
    arrivals = sorted(((s.t + (0.15 if s.camera_id == "west" else 0.02) + rng.uniform(0, 0.03), s) for s in seen),
                      key=lambda a: a[0])
    for now, s in arrivals:
        tracker.add(s, now)
        tracker.advance(now)
    tracker.advance(end)
    assert tracker.counts["late"] == 0 and tracker.counts["filtered"] == len(seen)
    final, expected = tracker.snapshot(end)[0][0], reference.snapshot(end)[0][0]
    assert np.allclose(final.position, expected.position, atol=1e-9)


def test_a_new_plan_ends_every_track():
    cams = two_cameras()
    times, pos = line_flight((5, 15, 8), (25, 18, 9))
    tracker = FusedTracker()
    run(tracker, cams, times, pos)
    tracker.set_plan("plan-b", {c.camera_id: np.array(c.position) for c in cams})
    tracks, ended = tracker.snapshot(times[-1])
    assert tracks == [] and len(ended) == 1


def test_the_cue_goes_to_the_nearest_camera_and_only_one():
    cams = two_cameras()
    times, pos = line_flight((4, 12, 8), (8, 14, 8), speed=0.5)  # far nearer west than east
    now, tracks, _ = run(FusedTracker(), cams, times, pos)[-1]
    assert tracks[0].cue_camera == "west"
    now, tracks, _ = run(FusedTracker(replace(TrackerConfig(), cue_cameras=0)), cams, times, pos)[-1]
    assert tracks[0].confirmed and tracks[0].cue_camera == ""


def test_the_filter_waits_for_a_slow_camera_not_for_one_that_sent_once():
    """East's sightings come 0.8 s after capture, west's 0.05 s: the tracker filters up to east's newest,
    0.8 s back. A third camera's one sighting (0.05 s late, at a bird) does not hold it back further; east,
    silent, is still waited for its latency (LATENCY_MEMORY), then not."""
    cams = {"west": np.zeros(3), "east": np.array([30.0, 0.0, 0.0]), "north": np.array([15.0, 30.0, 0.0])}
    tracker = FusedTracker()
    tracker.set_plan(PLAN, cams)
    arrivals = sorted([(t + 0.05, "west", t) for t in np.arange(0.0, 3.0, 0.1)]
                      + [(t + 0.8, "east", t) for t in np.arange(0.0, 3.0, 0.1)] + [(2.95, "north", 2.9)])
    for came, cam, t in arrivals:
        tracker.add(Sighting(t, cam, PLAN, 1.0, 0.1, 0.01, 0.01, 1), came)
        tracker.advance(came)
        if came > 2.0:  # (before east's first came, nothing was known to wait for)
            assert 0.7 < came - tracker.horizon < 0.95, (came, cam)
    # east silent since 3.7 is waited for its latency, north's one sighting (2.9) is not waited past
    assert tracker.cutoff(3.9) == pytest.approx(3.9 - 0.8, abs=1e-6)
    assert tracker.cutoff(5.0) == pytest.approx(5.0 - 0.8, abs=1e-6)
    assert tracker.cutoff(3.8 + LATENCY_MEMORY + 0.1) == pytest.approx(3.8 + LATENCY_MEMORY + 0.1 - 0.2)
