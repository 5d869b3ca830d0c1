"""The drone keeps its track through association: a fast crossing, a frame rate of a few per second, its image
blurred and growing, and a clutter track beside it that would take its proposal."""

import math

from segame_detector.background import Proposal
from segame_detector.tracks import Measurement, Tracker, TrackerConfig

FOCAL = 674.0  # [px] 1280 px across 87 deg
SIGMA = 0.7 / FOCAL  # [rad] the image tracker's centroid sigma (detector.CENTROID_SIGMA)
SPAN = 0.092  # [m] the drone's rotor-to-rotor span (TrackerConfig.target_span)
EXPOSURE = 1.0 / 60.0  # [s] motion blur: the image smeared over the drone's motion during it


def blob(span_px: float, rate: float) -> Proposal:
    """The drone side on, `span_px` across, smeared by its angular rate [rad/s] over the exposure."""
    w = span_px + 1.5 + abs(rate) * EXPOSURE * FOCAL
    h = max(3.0, 0.5 * span_px + 1.5)
    area = max(1, round(0.75 * w * h))
    return Proposal(0.0, 0.0, 0, 0, round(w), round(h), area, 80.0, 80.0 * area)


def pass_by(speed: float, nearest: float, fps: float, seconds: float = 2.0) -> list[tuple[float, Measurement]]:
    """A straight flight at `speed` [m/s] past the camera at `nearest` [m], nearest at mid-clip."""
    out = []
    for k in range(int(seconds * fps)):
        t = k / fps
        along = speed * (t - seconds / 2.0)
        rate = speed * nearest / (nearest ** 2 + along ** 2)
        span_px = FOCAL * SPAN / math.hypot(nearest, along)
        out.append((t, Measurement(0.3 + math.atan2(along, nearest), 0.05, SIGMA, FOCAL, blob(span_px, rate))))
    return out


def track_ids(config: TrackerConfig, frames: list[tuple[float, Measurement]]) -> list[int]:
    """The id of the track each frame's measurement extended or started."""
    tracker, ids = Tracker(config), []
    for t, m in frames:
        tracker.step(t, [m])
        ids += [tr.track_id for tr in tracker.tracks if tr.hits[-1]]
    return ids


def test_a_drone_crossing_fast_and_near_keeps_one_track():
    # 12 m/s past at 8 m: its bearing turns at up to 1.5 rad/s (67 px a frame at 15 fps, 200 at 5 fps) and bends
    # by up to 1.5 rad/s^2; its image grows from 4.1 to 7.8 px and is smeared up to 17 px along its motion
    for fps in (15.0, 5.0):
        frames = pass_by(12.0, 8.0, fps)
        assert len(set(track_ids(TrackerConfig(), frames))) == 1, fps
    # for a target that flies at most 1 m/s such a crossing is another object's: the gate is the target's
    assert len(set(track_ids(TrackerConfig(target_max_speed=1.0, target_max_accel=1.0), pass_by(12.0, 8.0, 15.0)))) > 1


def test_a_drone_at_the_planners_speed_far_off_keeps_one_track_at_a_few_frames_a_second():
    # the airfield's attacker at 2.5 m/s, 20 m off (2.5 to 3.1 px), judged at 3 fps on a loaded machine
    frames = pass_by(2.5, 20.0, 3.0, seconds=6.0)
    assert len(set(track_ids(TrackerConfig(), frames))) == 1


def drone_and_piece(young_has_own: bool) -> tuple[list[int], list[int]]:
    """A drone flying 0.02 rad/s seen for 20 frames; in frame 20 its blob splits (a piece 3 px ahead of it, which
    starts a young track, its rate unknown); in frame 21 the drone's proposal lies 1 px off its track's prediction
    (and, with `young_has_own`, a clutter blob 12 px off the piece stands in the young track's gate too). Returns
    the ids that held the drone's proposal in frames 19-22, and the tracks alive."""
    tracker, held = Tracker(TrackerConfig()), []
    size = Proposal(0.0, 0.0, 0, 0, 5, 5, 18, 80.0, 80.0 * 18)
    for k in range(23):
        t = k / 15.0
        drone = Measurement(0.3 + 0.02 * t + (1.0 / FOCAL if k == 21 else 0.0), 0.05, SIGMA, FOCAL, size)
        ms = [drone]
        if k == 20:
            ms.append(Measurement(drone.bearing + 3.0 / FOCAL, 0.05, SIGMA, FOCAL, size))
        if k == 21 and young_has_own:
            ms.append(Measurement(0.3 + 0.02 * (20 / 15.0) + 15.0 / FOCAL, 0.05, SIGMA, FOCAL, size))
        tracker.step(t, ms)
        if k >= 19:
            held += [tr.track_id for tr in tracker.tracks if tr.hits[-1] and abs(tr.x[0] - drone.bearing) < 2e-3
                     and sum(tr.hits) > 3]
    return held, [tr.track_id for tr in tracker.tracks]


def test_a_young_clutter_track_does_not_take_an_established_tracks_proposal():
    # nearest first, the young track (a wide gate: its proposal is 0.1 of a sigma off it) took the drone's
    # proposal, 1 sigma off the drone's own track; the least summed cost gives it to the drone's track, with
    # (global assignment) and without (the young track's breadth in its cost) a proposal of its own to take
    for young_has_own in (True, False):
        held, _ = drone_and_piece(young_has_own)
        assert held == [1, 1, 1, 1], (young_has_own, held)


def brute_force(cost, gated):
    """The least summed cost over every set of gated pairs that uses each row and column at most once (an unpaired
    row or column costing nothing), trying every one."""
    import itertools

    n, m = cost.shape
    best = 0.0
    for perm in itertools.permutations(range(max(n, m)), n):
        for keep in itertools.product((False, True), repeat=n):
            pairs = [(i, j) for i, j in enumerate(perm) if keep[i] and j < m and gated[i, j]]
            best = min(best, sum(cost[i, j] for i, j in pairs))
    return best


def test_the_assignment_is_the_least_cost_one_and_makes_no_pair_that_costs():
    import numpy as np
    from segame_detector.assignment import assign

    rng = np.random.default_rng(3)
    for trial in range(60):
        n, m = rng.integers(1, 6, 2)
        cost = rng.uniform(-10.0, 10.0, (n, m))
        gated = rng.uniform(size=(n, m)) < 0.5
        pairs, steps = assign(cost, gated)
        rows, cols = [i for i, _ in pairs], [j for _, j in pairs]
        assert len(set(rows)) == len(rows) and len(set(cols)) == len(cols) and all(gated[i, j] for i, j in pairs)
        assert all(cost[i, j] < 0.0 for i, j in pairs), trial
        assert abs(sum(cost[i, j] for i, j in pairs) - brute_force(cost, gated)) < 1e-9, trial
        k = min(n, m)
        assert steps <= k * (k + 1) // 2, (trial, steps)



NEAR_FOCAL = 337.0  # [px] 640 px across 87 deg
NEAR_DRONE = Proposal(0.0, 0.0, 0, 0, 11, 6, 50, 80.0, 80.0 * 50)  # the drone 5 m off


def drone_track_took_other(fps: float, others) -> int:
    """A drone 5 m off crossing at 0.17 rad/s for 4 s, seen in every frame as an 11 x 6 px blob (its gate, for a
    target as near as its image allows at the top speed, spans several degrees at a few frames a second), beside
    the measurements others(k, t, drone bearing) gives frame k; the frames in which the drone's track (the first)
    took something other than the drone's proposal."""
    tracker, wrong = Tracker(TrackerConfig()), 0
    tracker.collect = True  # its pairs of each step in tracker.features
    for k in range(int(4.0 * fps)):
        t = k / fps
        drone = Measurement(0.3 + 0.17 * t, 0.05, 0.7 / NEAR_FOCAL, NEAR_FOCAL, NEAR_DRONE)
        tracker.step(t, [drone] + others(k, t, drone.bearing))
        wrong += sum(1 for track, m, _ in tracker.features if track.track_id == 1 and m is not drone)
    return wrong


def near(bearing: float, elevation: float, proposal: Proposal) -> Measurement:
    return Measurement(bearing, elevation, 0.7 / NEAR_FOCAL, NEAR_FOCAL, proposal)


def test_a_coasting_track_does_not_take_the_drones_proposal_to_push_the_drones_track_onto_clutter():
    # a drone-sized object 0.8 rad off the drone, tracked for 2 s, then lost: its track coasts, its gate growing
    # over the view; a frame later a small blob 0.15 rad (9 deg) ahead of the drone, inside the drone track's gate.
    # Made for their number, the pairs were the coasting track on the drone's proposal and the drone's track on
    # the blob, and the drone's acquired track reported it (bench_bearing_load.py: 13-22 deg off the drone)
    def others(k, t, drone):
        out = [near(drone - 0.8, 0.05, NEAR_DRONE)] if t < 2.0 else []
        return out + ([near(drone + 0.15, 0.05, Proposal(0.0, 0.0, 0, 0, 2, 2, 3, 40.0, 120.0))] if k == 11 else [])

    assert drone_track_took_other(5.0, others) == 0


def test_a_young_track_beside_the_drone_does_not_take_its_proposal_to_push_its_track_onto_clutter():
    # a young track born on a blob 6 deg beside the drone (a crown's piece); the next frame, a tall blob found inside a
    # larger change (which only an established track may take) 7 deg the other side: the young track took the
    # drone's proposal and the drone's track the tall blob, one likelihood against the other. Confirmed tracks are
    # paired first
    piece = Proposal(0.0, 0.0, 0, 0, 7, 9, 16, 60.0, 60.0 * 16)
    tall = Proposal(0.0, 0.0, 0, 0, 5, 16, 21, 60.0, 60.0 * 21, True)
    for fps in (3.6, 5.0, 7.5):
        first = int(3 * fps)

        def others(k, t, drone, first=first):
            return ([near(drone - 0.06, 0.12, piece)] if k == first else []) + (
                [near(drone + 0.05, 0.05, tall)] if k == first + 1 else [])

        assert drone_track_took_other(fps, others) == 0, fps


def test_a_track_whose_target_cannot_be_seen_where_it_expects_it_takes_nothing():
    # the drone leaves the frame: where its track expects it, the proposal stage proposes nothing (past the edge, or
    # the strip the pan has not judged yet), and the blob 0.07 rad off it is something else: a new track's
    def others(k, t, drone):
        return [near(drone + 0.07, 0.05, Proposal(0.0, 0.0, 0, 0, 6, 24, 100, 60.0, 6000.0))] if k >= 15 else []

    tracker = Tracker(TrackerConfig())
    for k in range(20):
        t = k / 5.0
        drone = near(0.3 + 0.17 * t, 0.05, NEAR_DRONE)
        tracker.step(t, ([drone] if k < 15 else []) + others(k, t, drone.bearing), {1} if k >= 15 else set())
    own = next(tr for tr in tracker.tracks if tr.track_id == 1)
    assert own.confirmed and not any(list(own.hits)[15:]) and len(tracker.tracks) == 2
