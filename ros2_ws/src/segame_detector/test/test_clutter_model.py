"""The clutter classifier's model file: exported scikit-learn models evaluate as scikit-learn does, a bad file is
one line naming it, the shipped model is the one its card describes, and the tracker reports by its probability."""

import json
import math
import statistics
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from segame_common.pan_schedule import wrap_angle
from segame_detector import tracks
from segame_detector.background import Proposal
from segame_detector.clutter_model import CAP, DEFAULT_MODEL, FEATURES, ClutterModel, ModelFile, load_clutter_model
from segame_detector.clutter_train import FEATURE_SETS, candidates, export, fit_weighted, without
from segame_detector.proposal_log import read_log
from segame_detector.replay import replay, stage_losses
from segame_detector.scoring import score
from segame_detector.tracks import BLOB_RIM, Measurement, Tracker, TrackerConfig, _std

FOCAL = 674.0


def toy_data(n: int = 600):
    rng = np.random.default_rng(3)
    x = rng.normal(size=(n, len(FEATURES)))
    y = (x[:, 0] + 0.5 * x[:, 3] - x[:, 7] * x[:, 2] + rng.normal(scale=0.5, size=n)) > 0
    return x, y


@pytest.mark.parametrize("kind", ["trees", "logistic"])
def test_an_exported_model_gives_scikit_learns_probabilities(kind):
    x, y = toy_data()
    fitted = fit_weighted(candidates(0)[kind], x, y, np.ones(len(y)))
    spec = export(kind, fitted, {"x": [0.0, 1.0], "y": [0.0, 1.0]}, {})
    model = ClutterModel(ModelFile.model_validate(json.loads(json.dumps(spec))))
    probe = np.random.default_rng(4).normal(size=(300, len(FEATURES)))
    assert np.abs(model.raw(probe) - fitted.predict_proba(probe)[:, 1]).max() < 1e-9


@pytest.mark.parametrize("kind", ["trees", "logistic"])
def test_a_model_fitted_without_features_does_not_read_them(kind):
    # the toy label depends on speed_fraction (x[:, 2]); a candidate fitted without it gives every value of it,
    # however far outside the training range, the same probability
    dropped = FEATURE_SETS["no speed, size, mates"]
    x, y = toy_data()
    fitted = fit_weighted(candidates(0)[kind], without(x, dropped), y, np.ones(len(y)))
    model = ClutterModel(ModelFile.model_validate(export(kind, fitted, {"x": [0.0, 1.0], "y": [0.0, 1.0]}, {})))
    probe = np.random.default_rng(5).normal(size=(200, len(FEATURES)))
    far = probe.copy()
    columns = [FEATURES.index(name) for name in dropped]
    far[:, columns] = np.random.default_rng(6).normal(scale=100.0, size=(200, len(dropped)))
    assert np.array_equal(model.probability(probe), model.probability(far))
    assert np.ptp(model.probability(probe)) > 0.5  # it still reads the others


def write(tmp_path, spec) -> str:
    path = tmp_path / "model.json"
    path.write_text(json.dumps(spec) if not isinstance(spec, str) else spec)
    return str(path)


def small_spec() -> dict:
    return {"format": "segame-clutter-model/1", "features": list(FEATURES), "kind": "logistic",
            "mean": [0.0] * len(FEATURES), "scale": [1.0] * len(FEATURES), "weights": [0.0] * len(FEATURES),
            "bias": 0.0, "calibration": {"x": [0.0, 1.0], "y": [0.0, 1.0]}}


@pytest.mark.parametrize("change, words", [
    (lambda s: s.update(features=list(FEATURES[:-1])), "features"),
    (lambda s: s.update(weights=[0.0]), "weights"),
    (lambda s: s.update(kind="trees", trees=[{"feature": [0, -1], "threshold": [0, 0], "left": [0, -1],
                                              "right": [1, -1], "value": [0, 0]}]), "children"),
    (lambda s: s["calibration"].update(x=[1.0, 0.0]), "calibration"),
    (lambda s: s.update(extra=1), "extra"),
])
def test_a_bad_model_file_is_one_line_naming_it(tmp_path, change, words):
    spec = small_spec()
    change(spec)
    path = write(tmp_path, spec)
    with pytest.raises(ValueError) as err:
        load_clutter_model(path)
    line = str(err.value)
    assert path in line and words in line and "\n" not in line


def test_an_oversized_or_broken_model_file_is_refused(tmp_path):
    with pytest.raises(ValueError, match="model.json"):
        load_clutter_model(write(tmp_path, "{" * 10))
    big = tmp_path / "big.json"
    big.write_bytes(b" " * (5 * 1024 * 1024))
    with pytest.raises(ValueError, match="big.json"):
        load_clutter_model(big)


def test_the_shipped_model_loads_and_its_card_names_both_sources_and_no_held_out_clip():
    model = load_clutter_model(DEFAULT_MODEL)
    card = model.card
    assert set(card["fitted_on"]["clips"]) == {"segame_scenegen", "bench_detector"}
    assert card["fitted_on"]["split"] == "train" and card["chosen_on"]["split"] == "validation"
    from segame_scenegen.splits import split_of

    for part, split in (("fitted_on", "train"), ("chosen_on", "validation")):
        for source, kinds in card[part]["clips"].items():
            for kind, seeds in kinds.items():
                assert {split_of(source, kind, s) for s in seeds} == {split}
    p = model.probability(np.zeros((3, len(FEATURES))))
    assert np.all((p >= 0) & (p <= 1))


def test_the_tracker_reports_what_the_model_calls_the_drone_and_not_what_it_calls_clutter():
    """A logistic model on steadiness alone: a target seen every frame is reported after confirmation plus the
    hold, one seen in 4 of 5 frames never (its steadiness stays 0.8, probability under acquire_probability)."""
    spec = small_spec()
    weights = [0.0] * len(FEATURES)
    weights[FEATURES.index("steadiness")] = 40.0
    spec.update(weights=weights, bias=-36.0)  # p = 0.5 at steadiness 0.9
    model = ClutterModel(ModelFile.model_validate(spec))
    config = TrackerConfig(acquire_probability=0.6, acquire_frames=3, keep_probability=0.3)

    def first_report(seen) -> float | None:
        tracker = Tracker(config, model)
        for k in range(60):
            t = k / 15.0
            p = Proposal(0.0, 0.0, 0, 0, 5, 4, 14, 60.0, 840.0)
            ms = [Measurement(0.3 + 0.02 * t, 0.05, 0.7 / FOCAL, FOCAL, p)] if seen(k) else []
            if tracker.step(t, ms):
                return t
        return None

    steady = first_report(lambda k: True)
    assert steady is not None and math.isclose(steady, 11 / 15.0)  # at its confirmation (hit 12): held since birth
    assert first_report(lambda k: k % 5 != 4) is None


# segame_scenegen train encounter 5 (its proposal log, record_proposals.py), cut down to the proposals within
# 100 px of the drone: a drone of 4-10 px in most frames whose blurred image swings in shape; the hand-set flapping
# cue stops it in 44 of its 63 frames >= 4 px (scripts/bench/diagnose_cues.py on this file), the confirmation in 13
SCENEGEN_TRAIN_DRONE = Path(__file__).with_name("data") / "scenegen_train_encounter_5_near_drone.npz"


def test_the_shipped_model_reports_a_recorded_scenegen_train_drone_that_the_hand_set_cues_throw_away():
    log = read_log(SCENEGEN_TRAIN_DRONE)
    assert log.about == {**log.about, "source": "segame_scenegen", "split": "train", "seed": 5}
    hand_set = score(log.truth, replay(log, TrackerConfig()).sightings)
    assert hand_set.eligible_frames > 50 and hand_set.recalled_frames == 0  # the old decision: never reported
    shipped = score(log.truth, replay(log, TrackerConfig(), load_clutter_model(DEFAULT_MODEL)).sightings)
    assert shipped.first_sighted == shipped.encounters == 1
    assert shipped.recalled_frames >= 0.25 * shipped.eligible_frames and shipped.false_tracks == 0


def test_the_stage_table_names_one_stage_for_each_frame_of_the_drone_and_reported_ones_are_recalls():
    # replay.stage_losses (bench_clutter_model.py --stages): every frame >= 4 px in exactly one stage, its
    # "reported" the frames scoring recalls; the hand-set cues stop this drone after its track (the flapping cue's
    # hold), and a log without its proposals loses it at the proposal stage
    log = read_log(SCENEGEN_TRAIN_DRONE)
    for model in (None, load_clutter_model(DEFAULT_MODEL)):
        counts = stage_losses(log, TrackerConfig(), model)
        s = score(log.truth, replay(log, TrackerConfig(), model).sightings)
        assert sum(counts.values()) == s.eligible_frames and counts["reported"] == s.recalled_frames, counts
    hand_set = stage_losses(log, TrackerConfig())
    assert hand_set["reported"] == 0 and hand_set["confirmed, score under the acquire rule"] > 0, hand_set
    bare = replace(log, proposals=[[] for _ in log.proposals])
    counts = stage_losses(bare, TrackerConfig())
    assert counts["no proposal"] + counts["no proposal, in view since the view began"] == s.eligible_frames, counts


def test_the_tracker_defaults_are_the_shipped_models_reporting_rule():
    """One reporting rule: the one the trainer chose on validation for the shipped model (its card)."""
    choice, config = load_clutter_model(DEFAULT_MODEL).card["choice"], TrackerConfig()
    assert (config.acquire_probability, config.acquire_frames, config.keep_probability) == (
        choice["acquire_probability"], choice["acquire_frames"], choice["keep_probability"])


# bench_detcost's `exact` clip of segame_scenegen train encounter 2 (no lens distortion, an exact pan log), frames
# 240-289 with every proposal Detector.propose gave (the tracking stage run between frames, as the node runs it): a
# crowd of clutter tracks (about 80 scored a frame, most with a mate) and the drone's track reported
SCENEGEN_TRAIN_CROWD = Path(__file__).with_name("data") / "scenegen_train_encounter_2_frames_240_289.npz"


def plain_features(track, flock, c, confirmation) -> np.ndarray:
    """One track's features computed on their own (NumPy per track, its nearest mate searched alone): the
    definition of clutter_model.FEATURES that the frame's batched computation must give number for number."""
    recent = confirmation.recent(track)
    limit = c.target_max_speed / (c.target_span * c.thinnest_span_ratio)
    early = max(0, c.settle_hits - (track.shape_count - len(track.log_sizes)))
    spans = np.maximum(np.array(track.spans), 1.0)
    areas = np.log(np.maximum((spans + BLOB_RIM) ** 2, 1.0))
    others = np.array([mate is not track for mate in flock.mates], bool)
    mate_distance, mate_rate = 200.0, 10.0
    if others.any():
        x, mates, mate_spans = track.x, flock.x[others], flock.spans[others]
        apart = np.hypot(wrap_angle(mates[:, 0] - x[0]) * math.cos(x[1]), mates[:, 1] - x[1]) / (
            track.angular_span + mate_spans)
        k = int(np.argmin(apart))
        rate_off = math.hypot(mates[k, 2] - x[2], mates[k, 3] - x[3]) / (track.sky_rate + math.radians(1.0))
        mate_distance, mate_rate = float(apart[k]), min(rate_off, 10.0)
    values = {
        "hits": sum(track.hits), "steadiness": sum(recent) / len(recent),
        "speed_fraction": track.sky_rate / max(track.angular_span, 1e-6) / limit,
        "flap_silhouette": _std(list(track.log_silhouettes)[early:]),
        "flap_aspect": _std(list(track.log_aspects)[early:]),
        "flap_size": _std(list(np.log(spans))[early:]), "contrast_swing": _std(list(track.log_contrasts)),
        "fill": statistics.median(track.fills), "aspect": statistics.median(track.log_aspects),
        "span": statistics.median(track.spans),
        "silhouette_ratio": float(np.median(np.array(track.log_silhouettes) - areas)),
        "contrast": math.exp(statistics.median(track.log_contrasts)),
        "jitter": math.sqrt(statistics.fmean(x * x for x in track.innovations)) if track.innovations else 0.0,
        "within_change": statistics.fmean(track.within), "mate_distance": mate_distance, "mate_rate": mate_rate,
    }
    row = np.array([min(float(values[name]), CAP.get(name, math.inf)) for name in FEATURES])
    return np.where(np.isfinite(row), row, 0.0)


def plain_log_odds(spec: ModelFile, x: np.ndarray) -> np.ndarray:
    """The trees evaluated one after the other, each row walked down each tree on its own."""
    z = []
    for row in x.astype(np.float32).astype(float):
        total = spec.init
        for tree in spec.trees:
            node = 0
            while tree.feature[node] >= 0:
                go_left = row[tree.feature[node]] <= tree.threshold[node]
                node = tree.left[node] if go_left else tree.right[node]
            total += spec.learning_rate * tree.value[node]
        z.append(total)
    return np.array(z)


@pytest.mark.parametrize("path", [SCENEGEN_TRAIN_DRONE, SCENEGEN_TRAIN_CROWD])
def test_the_frames_scoring_in_one_pass_gives_the_plain_numbers_and_reports_the_same_tracks(path, monkeypatch):
    """The shipped model's features and probabilities, computed for all of a frame's tracks at once, are those of
    each track and each tree on its own, to the last bit: the same tracks are reported at the same frames."""
    log, model = read_log(path), load_clutter_model(DEFAULT_MODEL)
    batched = replay(log, TrackerConfig(), model, collect=True)
    rows = np.array(batched.rows)
    assert len(rows) > 20 * len(log.frame_time) if path == SCENEGEN_TRAIN_CROWD else len(rows) > 500
    assert batched.sightings and np.mean(rows[:, FEATURES.index("mate_distance")] < 200.0) > 0.5
    z = plain_log_odds(model.spec, rows)
    assert np.array_equal(model.raw(rows), 1.0 / (1.0 + np.exp(-np.clip(z, -40.0, 40.0))))

    monkeypatch.setattr(tracks, "track_features", lambda trs, flock, c, confirmation: np.array(
        [plain_features(tr, flock, c, confirmation) for tr in trs]).reshape(-1, len(FEATURES)))
    monkeypatch.setattr(model._forest, "log_odds", lambda x, init: plain_log_odds(model.spec, x))
    plain = replay(log, TrackerConfig(), model, collect=True)
    assert np.array_equal(rows, np.array(plain.rows))
    assert batched.sightings == plain.sightings
