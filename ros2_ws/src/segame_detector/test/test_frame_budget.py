"""Each stage's work in a frame full of edges is its budget's, not the edges': counted in work units, never timed."""

import math
from dataclasses import replace

import numpy as np
from segame_detector.background import BackgroundConfig, PanningBackground, Proposal
from segame_detector.clutter_model import DEFAULT_MODEL, load_clutter_model
from segame_detector.ego_motion import Warp
from segame_detector.tracks import Measurement, Tracker, TrackerConfig

SKY, BAR = 180, 60  # [grey levels]
IDENTITY = Warp(homography=np.eye(3))
CAPPED = BackgroundConfig(max_area=2000, max_examined=120, max_test_pixels=200_000, change_search_budget=300_000,
                          max_changes=12)
WHOLE_FRAME = np.array([[320.0, 180.0, 800.0, 1.0]])  # one gate over the frame, of a track that takes changes


def barred(count: int, shift: int = 0) -> np.ndarray:
    """A 640x360 sky with `count` dark 40x3 px bars at fixed places, all moved `shift` px down: each bar's moved
    edges are slivers (discarded changes, searched when they reach a gate)."""
    frame = np.full((360, 640), SKY, np.uint8)
    rng = np.random.default_rng(40)
    for u, v in zip(rng.integers(8, 590, count), rng.integers(8, 340, count), strict=True):
        frame[v + shift:v + shift + 3, u:u + 40] = BAR
    return frame


def edge_work(count: int, config: BackgroundConfig = CAPPED):
    model, still = PanningBackground(config), barred(count)
    for _ in range(8):
        model.apply(still, IDENTITY)
    model.apply(barred(count, shift=4), IDENTITY, WHOLE_FRAME)
    return model.work


def test_a_frame_of_more_changes_than_its_budget_searches_the_budget_not_the_changes():
    works = {count: edge_work(count) for count in (20, 80, 320)}
    for w in works.values():
        assert w.changes_searched <= CAPPED.max_changes and w.change_pixels <= CAPPED.change_search_budget, w
        assert w.examined <= CAPPED.max_examined and w.test_pixels <= CAPPED.max_test_pixels, w
    assert works[320].blobs > 8 * works[20].blobs, works  # the edges grow ...
    assert works[320].changes_searched == works[80].changes_searched == CAPPED.max_changes, works  # ... the work not
    assert works[320].changes_skipped > works[80].changes_skipped > 0, works
    # each search is counted with the margin it reads (a 21 px element's on each side), however small its box
    assert works[20].change_pixels > works[20].changes_searched * 42 * 42, works[20]


def measurements(count: int, rng: np.random.Generator, spread: float) -> list[Measurement]:
    """`count` dot-sized proposals scattered `spread` [rad] (1-sigma) around one direction."""
    out = []
    for b, e in zip(rng.normal(0.0, spread, count), rng.normal(0.0, spread, count), strict=True):
        p = Proposal(0.0, 0.0, 0, 0, 3, 3, 9, 40.0, 200.0)
        out.append(Measurement(float(b), float(e), math.radians(0.05), 700.0, p))
    return out


def test_a_crowd_of_proposals_costs_the_tracker_its_caps_not_the_crowd():
    # proposals scattered over 10 deg (few gate each other: new tracks are born until the table is full) and packed
    # within 0.1 deg (every track gates every proposal: the assignment's longest walk)
    config = replace(TrackerConfig(), max_measurements=30, max_tracks=40)
    for spread in (0.1, 0.001):
        steps = {}
        for count in (30, 120, 480):
            tracker, rng = Tracker(config), np.random.default_rng(7)
            most = {"kept": 0, "tracks": 0, "pairs": 0, "steps": 0}
            for k in range(10):
                tracker.step(k / 15.0, measurements(count, rng, spread))
                w = tracker.work
                for key, value in (("kept", w.measurements - w.measurements_dropped), ("tracks", w.tracks),
                                   ("pairs", w.pairs_gated), ("steps", w.assignment_steps)):
                    most[key] = max(most[key], value)
            steps[count] = most
            assert most["kept"] <= 30 and most["tracks"] <= 40 and most["steps"] <= most["pairs"] <= 40 * 30, most
        assert steps[480]["kept"] == steps[120]["kept"] == 30, steps  # four times the crowd, the same work
        assert steps[480]["steps"] <= steps[120]["pairs"], steps
        if spread > 0.01:
            assert steps[480]["tracks"] == steps[120]["tracks"] == 40 and steps[480]["pairs"] == 40 * 30, steps


def test_the_gates_found_column_by_column_are_those_every_pair_finds():
    # checked against the brute-force test of every blob against every gate; a track predicted far off the frame
    # (a wide lens near 90 deg off axis) gives a gate no int holds, and it holds nothing
    from segame_detector.background import _boxes_in_gates, _in_gates

    rng = np.random.default_rng(1)
    points = rng.uniform(0.0, 640.0, (5000, 2))
    gates = np.column_stack([rng.uniform(0.0, 640.0, (40, 2)), rng.uniform(5.0, 60.0, 40), np.ones(40)])
    d2 = (points[:, None, 0] - gates[None, :, 0]) ** 2 + (points[:, None, 1] - gates[None, :, 1]) ** 2
    brute = np.any(d2 <= gates[None, :, 2] ** 2, axis=1)
    assert np.array_equal(_in_gates(points, gates), brute) and 0 < brute.sum() < len(brute)
    far = np.array([[1e12, 5.0, 60.0, 1.0], [12.0, 12.0, 3.0, 1.0]])
    boxes = np.array([[10, 10, 5, 5, 20], [300, 100, 4, 4, 16]])
    assert _boxes_in_gates(boxes, far, (360, 640)).tolist() == [True, False]
    assert _in_gates(np.array([[12.0, 12.0], [300.0, 100.0]]), far).tolist() == [True, False]


class CountingModel:
    """The shipped clutter model, counting its passes and the rows they scored."""

    def __init__(self) -> None:
        self.model, self.passes, self.rows = load_clutter_model(DEFAULT_MODEL), 0, 0

    def probability(self, x: np.ndarray) -> np.ndarray:
        self.passes += 1
        self.rows += len(x)
        return self.model.probability(x)


def test_the_clutter_models_scoring_costs_the_proposal_cap_not_the_track_table():
    # a crowd over 10 deg builds a table of many tracks; a frame scores only the tracks its proposals extended (at
    # most max_measurements), all in one pass of the model, however many tracks the table holds
    for cap in (10, 40):
        config = replace(TrackerConfig(), max_measurements=cap, max_tracks=300)
        model, rng = CountingModel(), np.random.default_rng(7)
        tracker = Tracker(config, model)
        most = {"tracks": 0, "scored": 0}
        for k in range(12):
            model.passes = model.rows = 0
            tracker.step(k / 15.0, measurements(480, rng, 0.1))
            scored = tracker.work.tracks_scored
            assert model.passes == (1 if scored else 0) and model.rows == scored <= cap, (cap, k, scored, model.rows)
            most = {"tracks": max(most["tracks"], tracker.work.tracks), "scored": max(most["scored"], scored)}
        assert most["tracks"] > 2 * cap and most["scored"] > cap // 2, (cap, most)  # the table outgrows the scoring


def test_the_boxes_in_gates_are_those_holding_a_pixel_of_a_disc_drawn_on_the_whole_frame():
    # brute force: every gate's disc drawn on the whole frame, each box's pixels summed; the stage draws only the
    # part of the frame the discs reach, and must find the same boxes (discs cut by the border, boxes past the part)
    import cv2
    from segame_detector.background import _boxes_in_gates

    rng = np.random.default_rng(3)
    h, w = 360, 640
    for trial in range(20):
        count = int(rng.integers(1, 6))
        gates = np.column_stack([rng.uniform(-30.0, 670.0, count), rng.uniform(-30.0, 390.0, count),
                                 rng.uniform(1.0, 60.0, count), np.ones(count)])
        xy = rng.integers(0, [w - 1, h - 1], (300, 2))
        size = rng.integers(1, 40, (300, 2))
        stats = np.column_stack([xy, np.minimum(size, [w, h] - xy), np.ones(300, int)])
        discs = np.zeros((h, w), np.uint8)
        for gu, gv, r in gates[:, :3]:
            cv2.circle(discs, (int(round(gu)), int(round(gv))), int(round(r)), 1, -1)
        brute = np.array([discs[y:y + bh, x:x + bw].any() for x, y, bw, bh, _ in stats])
        assert np.array_equal(_boxes_in_gates(stats, gates, (h, w)), brute), trial


def test_a_detector_leaves_what_was_alive_at_its_start_out_of_the_collectors_walks():
    # a full collection walks every object the collector tracks; what the imports made lives as long as the process
    import gc

    from segame_detector.detector import Detector
    from segame_detector.intrinsics import CameraGeometry

    Detector(CameraGeometry(width=640, height=360, focal=550.0, cx=319.5, cy=179.5))
    assert gc.get_freeze_count() > 1000
