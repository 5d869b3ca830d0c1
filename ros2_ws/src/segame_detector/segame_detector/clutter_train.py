"""`segame detect-train`: fit the clutter classifier (clutter_model.py) on proposal logs, choose it on others.

    segame detect-train --logs DIR [DIR ...] --out clutter_model.json [--seed 0] [--card clutter_model.md]

Logs (proposal_log.py, one .npz per clip; scripts/bench/record_proposals.py writes them) name their source and
split. Fitting uses the train split's logs only; the candidates (logistic regression, gradient-boosted trees,
each on every feature or without those of FEATURE_SETS that may not carry) and the reporting rule
(TrackerConfig's acquire_probability, acquire_frames) are chosen on the validation split's;
logs of the held-out split are refused. Each scored track at each frame is one example, labelled by whether the
blob that extended it is the drone's; examples are weighted so that every clip's drone and clutter count alike
(a long clutter clip does not outweigh a short encounter). The calibration is isotonic, fitted on out-of-fold
predictions (folds by clip), so that it maps scores of clips a model has not seen to the share of the drone
among the scored tracks of the training clips. Deterministic for a seed.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
from pathlib import Path

import numpy as np

from .clutter_model import FEATURES, ClutterModel, ModelFile
from .proposal_log import ProposalLog, read_log
from .replay import Replay, Totals, replay, rule_sightings
from .scoring import score
from .tracks import TrackerConfig

RULES = [(p, n) for p in (0.3, 0.5, 0.7, 0.85, 0.95) for n in (1, 3, 6, 10)]  # (acquire_probability, acquire_frames)

# Features a candidate is fitted without (held at 0 in its fit, so that no tree splits on them and the logistic
# weight is 0): features whose drone values on the planner's targets fall outside those of the training drones
# (a hovering drone's speed_fraction, a near drone's span and silhouette_ratio, a lone drone's mate_distance) push
# a model to "clutter" by themselves; which set carries is decided on the validation split.
FEATURE_SETS = {
    "all": (),
    "no speed": ("speed_fraction",),
    "no speed, profile": ("speed_fraction", "silhouette_ratio"),
    "no speed, size, mates": ("speed_fraction", "span", "silhouette_ratio", "mate_distance", "mate_rate"),
}


MAX_CLUTTER_PER_CLIP = 1500  # clutter examples kept per clip (drawn with the seed): the fit's cost stays bounded


def examples(replays: list[Replay], seed: int = 0) -> tuple[np.ndarray, ...]:
    """(features, labels, clip index, fit weights, frequency weights) of the scored tracks and frames: every one
    of the drone, at most MAX_CLUTTER_PER_CLIP others per clip. The fit weights balance each clip's drone against
    its clutter; the frequency weights undo the subsampling (the calibration's)."""
    rng = np.random.default_rng(seed)
    xs, ys, groups, weights, frequency = [], [], [], [], []
    for g, r in enumerate(replays):
        if not r.rows:
            continue
        y = np.array(r.labels, bool)
        keep = np.flatnonzero(y)
        others = np.flatnonzero(~y)
        keep = np.sort(np.concatenate([keep, rng.choice(others, min(len(others), MAX_CLUTTER_PER_CLIP),
                                                         replace=False)]))
        frequency.append(np.where(y[keep], 1.0, len(others) / max(min(len(others), MAX_CLUTTER_PER_CLIP), 1)))
        y = y[keep]
        r = Replay([], [r.rows[k] for k in keep])
        w = np.where(y, 1.0 / max(y.sum(), 1), 1.0 / max((~y).sum(), 1))
        xs.append(np.array(r.rows))
        ys.append(y)
        groups.append(np.full(len(y), g))
        weights.append(w)
    x, y, w = np.concatenate(xs), np.concatenate(ys), np.concatenate(weights)
    return x, y, np.concatenate(groups), w * len(w) / w.sum(), np.concatenate(frequency)


def candidates(seed: int) -> dict:
    from sklearn.ensemble import GradientBoostingClassifier
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    return {"logistic": lambda: make_pipeline(StandardScaler(), LogisticRegression(C=1.0, max_iter=2000)),
            "trees": lambda: GradientBoostingClassifier(n_estimators=80, max_depth=3, learning_rate=0.15,
                                                        subsample=0.8, min_samples_leaf=20, random_state=seed)}


def without(x: np.ndarray, dropped: tuple[str, ...]) -> np.ndarray:
    """x with the `dropped` features' columns held at 0 (what a candidate is fitted on)."""
    x = np.array(x, float)
    x[:, [FEATURES.index(name) for name in dropped]] = 0.0
    return x


def fit_weighted(make, x, y, w):
    model = make()
    if hasattr(model, "steps"):
        model.fit(x, y, logisticregression__sample_weight=w)
    else:
        model.fit(x, y, sample_weight=w)
    return model


def out_of_fold(make, x, y, w, groups, seed: int) -> np.ndarray:
    """Each example's probability from a model fitted without its clip (at most 3 folds by clip)."""
    from sklearn.model_selection import GroupKFold

    folds = GroupKFold(n_splits=min(3, len(np.unique(groups))), shuffle=True, random_state=seed)
    p = np.zeros(len(y))
    for fit_idx, test_idx in folds.split(x, y, groups):
        if y[fit_idx].all() or not y[fit_idx].any():
            p[test_idx] = y[fit_idx].mean()
            continue
        p[test_idx] = fit_weighted(make, x[fit_idx], y[fit_idx], w[fit_idx]).predict_proba(x[test_idx])[:, 1]
    return p


def isotonic(p: np.ndarray, y: np.ndarray, frequency: np.ndarray) -> dict:
    """The map to the share of the drone among the training split's scored tracks at each score (the fit's class
    balancing and the clutter's subsampling taken out again: the probability is a frequency of the scenes trained
    on)."""
    from sklearn.isotonic import IsotonicRegression

    iso = IsotonicRegression(y_min=0.0, y_max=1.0, out_of_bounds="clip").fit(p, y.astype(float),
                                                                           sample_weight=frequency)
    xs = np.concatenate([[0.0], iso.X_thresholds_, [1.0]])
    ys = np.concatenate([[iso.y_thresholds_[0]], iso.y_thresholds_, [iso.y_thresholds_[-1]]])
    return {"x": [float(v) for v in np.clip(xs, 0, 1)], "y": [float(v) for v in np.clip(ys, 0, 1)]}


def export(kind: str, model, calibration: dict, card: dict) -> dict:
    """The fitted scikit-learn model as clutter_model.ModelFile's JSON."""
    out = {"format": "segame-clutter-model/1", "features": list(FEATURES), "kind": kind, "calibration": calibration,
           "card": card}
    if kind == "logistic":
        scaler, lr = model.steps[0][1], model.steps[1][1]
        out.update(mean=scaler.mean_.tolist(), scale=[float(s) if s > 0 else 1.0 for s in scaler.scale_],
                   weights=lr.coef_[0].tolist(), bias=float(lr.intercept_[0]))
        return out
    init = float(model._raw_predict_init(np.zeros((1, len(FEATURES))))[0, 0])
    trees = []
    for est in model.estimators_[:, 0]:
        t = est.tree_
        leaf = t.children_left < 0
        trees.append({"feature": np.where(leaf, -1, t.feature).tolist(),
                      "threshold": np.where(leaf, 0.0, t.threshold).tolist(),
                      "left": t.children_left.tolist(), "right": t.children_right.tolist(),
                      "value": t.value[:, 0, 0].tolist()})
    out.update(init=init, learning_rate=float(model.learning_rate), trees=trees)
    return out


def objective(t: Totals) -> float:
    """What the choice on validation maximises: the two recall floors' shares less half the false tracks per
    hour of clutter and 0.05 for each false track in the encounter clips (other things than the drone reported
    beside it: a cued camera turned to one is a miss), then (a tie-break for validation clips without an
    encounter) the drone's sightings at any size, 1e-4 each (stated on the card)."""
    enc = 0.0 if math.isnan(t.encounter_share) else t.encounter_share
    recall = 0.0 if math.isnan(t.recall) else t.recall
    fph = 0.0 if math.isnan(t.false_per_hour) else t.false_per_hour
    return enc + recall - 0.5 * fph - 0.05 * t.false_tracks_encounter + 1e-4 * t.matched


OBJECTIVE = ("encounters share + frame recall - 0.5 x false tracks per clutter hour - 0.05 x false tracks in the "
             "encounter clips + 1e-4 x the drone's sightings")


def describe(logs: list[ProposalLog]) -> dict:
    """source -> kind -> sorted seeds."""
    out: dict = {}
    for log in logs:
        a = log.about
        out.setdefault(a["source"], {}).setdefault(a["kind"], []).append(int(a["seed"]))
    return {s: {k: sorted(v) for k, v in kinds.items()} for s, kinds in out.items()}


def rule_config(acquire_p: float, frames: int) -> TrackerConfig:
    return dataclasses.replace(TrackerConfig(), acquire_probability=acquire_p, acquire_frames=frames,
                               keep_probability=min(0.3, acquire_p))


def probabilities(replays: list[Replay], model: ClutterModel) -> list[np.ndarray]:
    """The model's probability of each replay's rows (one pass per replay, shared by every rule)."""
    return [model.probability(np.array(r.rows)) if r.rows else np.zeros(0) for r in replays]


def totals_of(logs: list[ProposalLog], replays: list[Replay], model: ClutterModel | list[np.ndarray],
              config: TrackerConfig) -> Totals:
    """The floors' figures of the rule `config` on collected replays, scored by a model or its probabilities."""
    ps = probabilities(replays, model) if isinstance(model, ClutterModel) else model
    totals = Totals()
    for log, r, p in zip(logs, replays, ps, strict=True):
        totals.add(score(log.truth, rule_sightings(r, p, config)), log.about.get("kind") == "clutter")
    return totals


def train(train_logs: list[ProposalLog], val_logs: list[ProposalLog], seed: int, say=print) -> tuple[dict, dict]:
    """(model file JSON, choices) fitted on train_logs, chosen on val_logs."""
    train_replays = [replay(log, collect=True) for log in train_logs]
    val_replays = [replay(log, collect=True) for log in val_logs]
    x, y, groups, w, frequency = examples(train_replays, seed)
    say(f"detect-train: {len(y)} examples ({int(y.sum())} of the drone) from {len(train_logs)} training clips")
    best = None
    table = []
    for (kind, make), (features, dropped) in itertools.product(candidates(seed).items(), FEATURE_SETS.items()):
        xd = without(x, dropped)
        p = out_of_fold(make, xd, y, w, groups, seed)
        spec = export(kind, fit_weighted(make, xd, y, w), isotonic(p, y, frequency), {})
        ps = probabilities(val_replays, ClutterModel(ModelFile.model_validate(spec)))
        for acquire_p, frames in RULES:
            totals = totals_of(val_logs, val_replays, ps, rule_config(acquire_p, frames))
            table.append({"kind": kind, "features": features, "acquire_probability": acquire_p,
                          "acquire_frames": frames, "objective": objective(totals), **totals.as_dict()})
            say(f"  {kind}, {features}, acquire {acquire_p} x {frames}: {totals.line()}")
            if best is None or objective(totals) > best[0] + 1e-9:
                best = (objective(totals), kind, features, spec, acquire_p, frames, totals)
    _, kind, features, spec, acquire_p, frames, totals = best
    train_totals = totals_of(train_logs, train_replays, ClutterModel(ModelFile.model_validate(spec)),
                             rule_config(acquire_p, frames))
    spec["card"] = {
        "trained_by": "segame detect-train", "seed": seed,
        "fitted_on": {"split": "train", "clips": describe(train_logs)},
        "chosen_on": {"split": "validation", "clips": describe(val_logs),
                      "objective": OBJECTIVE},
        "examples": {"total": int(len(y)), "drone": int(y.sum())},
        "choice": {"kind": kind, "features": features, "ignored_features": list(FEATURE_SETS[features]),
                   "acquire_probability": acquire_p, "acquire_frames": frames,
                   "keep_probability": min(0.3, acquire_p)},
        "metrics": {"train": train_totals.as_dict(), "validation": totals.as_dict()},
        "candidates_on_validation": table,
    }
    return spec, spec["card"]["choice"]


def card_markdown(spec: dict) -> str:
    c = spec["card"]
    lines = ["# Clutter classifier card", "",
             f"Written by `{c['trained_by']}` (seed {c['seed']}); the model: `clutter_model.json` "
             f"({c['choice']['kind']}), features `{', '.join(spec['features'])}`"
             f"{ignored(c['choice'])}.", "",
             f"- fitted on the **train** split: {json.dumps(c['fitted_on']['clips'])}",
             f"- chosen on the **validation** split: {json.dumps(c['chosen_on']['clips'])}, maximising "
             f"{c['chosen_on']['objective']}",
             f"- examples (a scored track at a frame): {c['examples']['total']}, {c['examples']['drone']} of the drone",
             f"- reporting rule: acquire at p >= {c['choice']['acquire_probability']} in "
             f"{c['choice']['acquire_frames']} successive frames, keep while p >= {c['choice']['keep_probability']}",
             "- the held-out split was not used.", "", "| split | metrics (scoring.py's definitions) |", "|---|---|"]
    for split, m in c["metrics"].items():
        lines.append(f"| {split} | {json.dumps(m)} |")
    return "\n".join(lines) + "\n"


def ignored(choice: dict) -> str:
    names = choice.get("ignored_features", [])
    return f" (fitted without `{', '.join(names)}`: the model does not read them)" if names else ""


def run(args: argparse.Namespace) -> int:
    paths = sorted(p for d in args.logs for p in (Path(d).glob("*.npz") if Path(d).is_dir() else [Path(d)]))
    logs = [read_log(p) for p in paths]
    held = [str(p) for p, log in zip(paths, logs, strict=True) if log.about.get("split") not in ("train", "validation")]
    if held:
        raise ValueError(f"--logs: {held[0]} is not of the train or validation split (held-out logs are never used)")
    train_logs = [log for log in logs if log.about["split"] == "train"]
    val_logs = [log for log in logs if log.about["split"] == "validation"]
    if not train_logs or not val_logs:
        raise ValueError("--logs: need logs of both the train and the validation split")
    spec, choice = train(train_logs, val_logs, args.seed)
    Path(args.out).write_text(json.dumps(spec, separators=(",", ":")) + "\n")
    if args.card:
        Path(args.card).write_text(card_markdown(spec))
    print(f"detect-train: {choice} -> {args.out}")
    return 0
