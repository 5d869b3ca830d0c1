"""The chi-square gate in closed form, and a cued track coasted through the gaps of a slow detector."""

import math
from dataclasses import replace

import numpy as np
import pytest
from segame_tracker.config import TrackerConfig
from segame_tracker.imm import ImmState
from segame_tracker.synthetic import SweepCamera, observe
from segame_tracker.tracker import FUSED, FusedTracker, Sighting, Step, Track

PLAN = "plan-gate"
RANGE = 10.0  # [m] the track, on the camera's +x axis
POSITION_SIGMA = 0.02  # [m] each axis
BEARING_SIGMA = ELEVATION_SIGMA = 0.005  # [rad] the blob's stated 1-sigmas
GATE_2DOF = -2.0 * math.log(1.0 - TrackerConfig().gate_probability)  # chi-square, 2 dof, closed form


def tracker_holding_one_track(t0: float = 10.0) -> tuple[FusedTracker, int]:
    """A tracker with one 3-D track at (RANGE, 0, 0), at rest, position covariance POSITION_SIGMA^2 I, as of t0."""
    tracker = FusedTracker()
    tracker.set_plan(PLAN, {"cam": np.zeros(3), "other": np.array([0.0, 20.0, 0.0])})
    x = np.array([RANGE, 0.0, 0.0, 0.0, 0.0, 0.0])
    p = np.diag([POSITION_SIGMA ** 2] * 3 + [1e-6] * 3)
    track = Track(100, FUSED, t0, t0, x=x, p=p, updates=20, seen={"cam": t0, "other": t0}, confirmed=True,
                  steps=[Step(t0, x, p, None, modes=ImmState.start(x, p, tracker.imm.stationary()))])
    tracker.tracks[track.track_id] = track
    return tracker, track.track_id


def blob_at(distance: float, t0: float = 10.0) -> Sighting:
    """A blob at Mahalanobis `distance` from the track's predicted ray, off in bearing: at (RANGE, 0, 0) from the
    origin d(bearing)/dy = 1 / RANGE, so S_bearing = (POSITION_SIGMA / RANGE)^2 + BEARING_SIGMA^2 exactly."""
    s_bearing = (POSITION_SIGMA / RANGE) ** 2 + BEARING_SIGMA ** 2
    return Sighting(t0, "cam", PLAN, distance * math.sqrt(s_bearing), 0.0, BEARING_SIGMA, ELEVATION_SIGMA, 7)


@pytest.mark.parametrize("distance", [1.0, 3.6, 3.8, 10.0])
def test_a_blob_is_taken_inside_the_chi_square_gate_and_refused_outside(distance):
    tracker, tid = tracker_holding_one_track()
    tracker.add(blob_at(distance), 10.0)
    tracker.advance(11.0)
    inside = distance ** 2 <= GATE_2DOF  # 3.6^2 = 12.96 inside 13.82, 3.8^2 = 14.44 outside
    track = tracker.tracks[tid]
    assert (track.updates == 21) is inside
    assert tracker.counts["joined"] == int(inside)
    assert tracker.counts["gate_miss"] == int(not inside and distance ** 2 <= 4 * GATE_2DOF)
    if inside:
        assert tracker.nis_sum == pytest.approx(distance ** 2, rel=1e-6)
        assert track.steps[-1].nis == pytest.approx(distance ** 2, rel=1e-6)
    else:  # the false blob did not move the track: it starts a ray track of its own
        assert np.array_equal(track.x[0:3], [RANGE, 0.0, 0.0])
        assert any(t.kind != FUSED for t in tracker.tracks.values())


def test_a_linked_detector_track_jumping_to_a_false_blob_is_refused_and_counted():
    tracker, tid = tracker_holding_one_track()
    tracker.add(blob_at(1.0), 10.0)
    tracker.add(blob_at(5.0, t0=10.05), 10.05)  # the same detector track (7), 25 chi-square off
    tracker.advance(11.0)
    assert tracker.tracks[tid].updates == 21
    assert tracker.counts["gate_miss"] == 1 and tracker.counts["joined"] == 1


SLOW_FPS = 1.25  # [Hz] what a loaded detector judges on the sim
GAP = (8.0, 11.2)  # [s] no sighting from either camera in here: 4 frames missed, more than lost_timeout


def slow_flight(cue_cameras: int, seconds: float, gap: tuple[float, float],
                view: float | None = None) -> tuple[list, FusedTracker]:
    """Two cameras judging SLOW_FPS frames/s each, every frame with the drone sighted, none inside `gap`, none
    after `seconds`, their views as the plan gives them `view` (None: their own); returns (time, live 3-D track
    ids, ended ids) every 0.1 s, and the tracker."""
    cams = [SweepCamera("west", (0.0, 0.0, 4.0), math.radians(45), fps=SLOW_FPS, phase=0.1),
            SweepCamera("east", (30.0, 0.0, 4.0), math.radians(135), fps=SLOW_FPS, phase=0.3)]
    times = np.arange(0.0, 40.0, 0.01)
    positions = np.array([10.0, 12.0, 8.0]) + np.outer(times, [0.3, 0.1, 0.0])
    seen = [o.sighting for o in observe(cams, times, positions, np.random.default_rng(3), PLAN, p_detect=1.0,
                                        acquire_time=0.0, track_gap=10.0)]
    seen = [s for s in seen if not gap[0] < s.t < gap[1] and s.t < seconds]
    cfg = replace(TrackerConfig(), process_noise=0.05, cue_cameras=cue_cameras, confirm_updates=6)
    tracker = FusedTracker(cfg)
    tracker.set_plan(PLAN, {c.camera_id: np.array(c.position) for c in cams},
                     {c.camera_id: view or c.hfov for c in cams})
    out, k = [], 0
    for now in np.arange(0.1, seconds + 12.0, 0.1):
        while k < len(seen) and seen[k].t + 0.1 <= now:
            tracker.add(seen[k], now)
            k += 1
        tracker.advance(now)
        tracks, ended = tracker.snapshot(now)
        out.append((now, [t.track_id for t in tracks if t.kind == FUSED], ended))
    return out, tracker


def test_a_cued_track_is_coasted_through_missed_frames_and_ends_once_truly_lost():
    snaps, tracker = slow_flight(cue_cameras=1, seconds=20.0, gap=GAP)
    interval = 1.0 / SLOW_FPS
    assert tracker.frame_interval("west") == pytest.approx(interval, abs=1e-6)
    during = [ids for now, ids, _ in snaps if GAP[0] + 0.5 < now < GAP[1]]
    assert during and all(ids == during[0] and len(ids) == 1 for ids in during)  # one 3-D track, kept
    ended = [(now, e) for now, _, e in snaps if e]
    assert len(ended) == 1 and ended[0][1] == during[0]  # the same track through the gap, ended once
    last = max(t for t in np.arange(0.1, 20.0, interval) if t < 20.0)  # about the last sighting's capture
    cfg = tracker.cfg
    assert last + cfg.lost_timeout + 0.3 < ended[0][0] <= last + cfg.coast_frames * interval + 1.0


def test_an_uncued_track_ends_at_lost_timeout_in_the_same_gap():
    snaps, _ = slow_flight(cue_cameras=0, seconds=20.0, gap=GAP)
    ended = [(now, e) for now, _, e in snaps if e]
    last_before_gap = GAP[0] - 1.0 / SLOW_FPS
    assert ended and last_before_gap + TrackerConfig().lost_timeout < ended[0][0] < GAP[1]


def test_a_coasted_track_ends_when_its_predicted_bearing_no_longer_fits_the_cameras_view():
    """The same flight, the plan giving the cameras 3 deg views: the prediction's gate outgrows half of that before
    coast_frames are missed."""
    wide = next(now for now, _, e in slow_flight(cue_cameras=1, seconds=20.0, gap=(0.0, 0.0))[0] if e)
    narrow = next(now for now, _, e in slow_flight(cue_cameras=1, seconds=20.0, gap=(0.0, 0.0),
                                                   view=math.radians(3.0))[0] if e)
    assert narrow < wide - 0.5
