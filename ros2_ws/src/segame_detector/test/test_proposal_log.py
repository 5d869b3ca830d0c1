"""Proposal logs: what is written is read back, and a file that is not a log (or holds pickled objects) is one
line naming it; the replay labels a track's examples by the truth and scores its sightings."""

import json

import numpy as np
import pytest
from segame_detector.background import Proposal
from segame_detector.intrinsics import CameraGeometry
from segame_detector.proposal_log import read_log, write_log
from segame_detector.replay import evaluate, replay
from segame_detector.scoring import Truth

GEOMETRY = CameraGeometry(640, 360, 400.0, 319.5, 179.5, 0.05, (-0.05, 0.0, 0.0, 0.0, 0.0))
FPS = 15.0


def drone_clip(tmp_path, frames: int = 45):
    """A compact blob drifting across the frame's middle at a steady pan, with its truth."""
    times = 10.0 + np.arange(frames) / FPS
    yaws = 0.5 + 0.02 * np.arange(frames) / FPS
    proposals, u = [], 300.0 + 2.0 * np.arange(frames)
    for k in range(frames):
        proposals.append([Proposal(float(u[k]), 180.0, int(u[k]) - 3, 177, 7, 5, 26, 70.0, 70.0 * 24),
                          Proposal(100.0, 50.0 + k, 98, 48 + k, 4, 4, 9, 30.0, 30.0 * 6)])
    bearing, _ = GEOMETRY.bearing_elevation(np.column_stack([u, np.full(frames, 180.0)]), 0.0)
    truth = Truth(times, bearing, u, np.full(frames, 180.0), np.full(frames, 6.0), np.ones(frames, bool))
    path = tmp_path / "clip.npz"
    write_log(path, times, yaws, proposals, GEOMETRY, FPS, truth, {"source": "test", "kind": "encounter",
                                                                    "seed": 7, "split": "train"})
    return path, proposals


def test_a_log_reads_back_as_written(tmp_path):
    path, proposals = drone_clip(tmp_path)
    log = read_log(path)
    assert log.geometry == GEOMETRY and log.fps == FPS and log.about["seed"] == 7
    assert log.proposals == proposals
    assert np.allclose(log.truth.u, [p[0].u for p in proposals])


def test_the_replay_labels_the_drone_and_scores_it(tmp_path):
    log = read_log(drone_clip(tmp_path)[0])
    r = replay(log, collect=True)
    labels = np.array(r.labels)
    assert labels.any() and not labels.all()  # the drone's blob, and the other one
    drone_tracks = {t for t, y in zip(r.track_ids, r.labels, strict=True) if y}
    assert len(drone_tracks) == 1
    totals = evaluate([log])
    assert totals.encounters == 1 and totals.eligible == 45 and 0 < totals.recalled <= 45


def test_a_file_that_is_not_a_log_is_one_line_naming_it(tmp_path):
    bad = tmp_path / "bad.npz"
    np.savez(bad, frame_time=np.zeros(3), frame_yaw=np.zeros(3), proposals=np.zeros((1, 11)),
             camera=np.zeros(12), truth=np.zeros((3, 7)), about=np.array([{"x": 1}], dtype=object))
    with pytest.raises(ValueError, match="bad.npz") as err:
        read_log(bad)
    assert "\n" not in str(err.value)
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="broken.npz"):
        read_log(broken)
    path, _ = drone_clip(tmp_path)
    z = dict(np.load(path))
    z["proposals"] = np.array([[99.0] + [1.0] * 10])
    np.savez(tmp_path / "far.npz", **z)
    with pytest.raises(ValueError, match="frame 99"):
        read_log(tmp_path / "far.npz")
    assert json.loads(str(z["about"]))["split"] == "train"


def test_the_reporting_rule_on_collected_features_gives_the_trackers_own_sightings(tmp_path):
    """Model choice replays the rule on one collection of features (rule_sightings); it must report what the
    tracker with that model reports, frame by frame."""
    from segame_detector.clutter_model import FEATURES, ClutterModel, ModelFile
    from segame_detector.replay import rule_sightings
    from segame_detector.tracks import TrackerConfig

    weights = [0.0] * len(FEATURES)
    weights[FEATURES.index("fill")], weights[FEATURES.index("steadiness")] = 8.0, 6.0
    model = ClutterModel(ModelFile.model_validate({
        "format": "segame-clutter-model/1", "features": list(FEATURES), "kind": "logistic",
        "mean": [0.0] * len(FEATURES), "scale": [1.0] * len(FEATURES), "weights": weights, "bias": -11.0,
        "calibration": {"x": [0.0, 1.0], "y": [0.0, 1.0]}}))
    log = read_log(drone_clip(tmp_path)[0])
    collected = replay(log, collect=True)
    p = model.probability(np.array(collected.rows))
    assert p.min() < 0.5 < p.max()
    for rule in ((0.5, 1), (0.6, 4), (0.9, 2)):
        config = TrackerConfig(acquire_probability=rule[0], acquire_frames=rule[1], keep_probability=0.3)
        direct = replay(log, config, model).sightings
        assert rule_sightings(collected, p, config) == direct
