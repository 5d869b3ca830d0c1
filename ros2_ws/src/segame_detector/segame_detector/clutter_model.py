"""The clutter classifier: a track's features -> the calibrated probability that it is the drone.

It replaces hand-set cue thresholds (flapping limits, fill, flock radius, acquire holds) with a model fitted on
the training split of both scene sources (`segame detect-train`, clutter_train.py; its card beside the model
file says what it saw). The model file is JSON (schema `ModelFile`), evaluated here with NumPy alone, so the
node needs no scikit-learn and a model file is data, never code:

- `features`: the names of FEATURES in order (a file for other features is refused);
- `kind` "trees": gradient-boosted regression trees on the log-odds (`init` + `learning_rate` x the sum of
  the trees' leaves), each tree as flat arrays (feature index, threshold, left, right, value; a leaf has
  feature -1; x <= threshold goes left); kind "logistic": `weights` and `bias` on standardised features
  (`mean`, `scale`);
- `calibration`: isotonic map from the raw probability to the calibrated one (`x` increasing, `y` in [0, 1]),
  fitted on clips the model was not fitted on.

The features are those of one track at one frame (`track_features`), each chosen to carry across scenes: sizes
in the track's own spans, rates in spans per second over the fastest the target may fly (`target_max_speed`,
a parameter: the model never learns a speed limit of its own), shape swings as standard deviations of logs.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator
from segame_common.bounded_load import load_json, read_bounded
from segame_common.validation import validate

MAX_MODEL_BYTES = 4 * 1024 * 1024
MAX_NODES = 200_000  # over all trees
DEFAULT_MODEL = Path(__file__).with_name("models") / "clutter_model.json"

FEATURES = (
    "hits",  # [frames] hits since birth (at most 64 remembered)
    "steadiness",  # [-] share of the last 15 frames with a hit (since birth while younger)
    "speed_fraction",  # [-] crossing rate in the track's spans per second over the target's fastest
    "flap_silhouette",  # [-] std of ln(contrast mass / peak contrast) over the settled blobs
    "flap_aspect",  # [-] std of ln(box height / width)
    "flap_size",  # [-] std of ln(blob span)
    "contrast_swing",  # [-] std of ln(peak contrast)
    "fill",  # [-] median blob area / box area
    "aspect",  # [-] median ln(box height / width)
    "span",  # [px] median blob span (sqrt(area) less the rim)
    "silhouette_ratio",  # [-] median ln(contrast mass / peak contrast / area): the blob's contrast profile
    "contrast",  # [grey levels] median peak contrast
    "jitter",  # [-] RMS of the last hits' innovations over their predicted 1-sigma
    "within_change",  # [-] share of the hits found inside a larger change
    "mate_distance",  # [-] nearest other track in units of the two spans, capped
    "mate_rate",  # [-] its angular velocity off this one's, over this one's speed plus 1 deg/s
)
CAP = {"mate_distance": 200.0, "speed_fraction": 5.0, "jitter": 20.0}
_CAPS = np.array([CAP.get(name, math.inf) for name in FEATURES])


class Tree(BaseModel):
    model_config = ConfigDict(extra="forbid")
    feature: list[Annotated[int, Field(strict=True, ge=-1)]]
    threshold: list[Annotated[float, Field(allow_inf_nan=False)]]
    left: list[Annotated[int, Field(strict=True, ge=-1)]]
    right: list[Annotated[int, Field(strict=True, ge=-1)]]
    value: list[Annotated[float, Field(allow_inf_nan=False)]]

    @model_validator(mode="after")
    def _shape(self) -> Tree:
        n = len(self.feature)
        if n == 0 or any(len(a) != n for a in (self.threshold, self.left, self.right, self.value)):
            raise ValueError("feature, threshold, left, right and value must be equally long, at least 1")
        for k in range(n):
            if self.feature[k] >= len(FEATURES):
                raise ValueError(f"node {k}: feature {self.feature[k]} is not one of the {len(FEATURES)}")
            if self.feature[k] >= 0 and not (k < self.left[k] < n and k < self.right[k] < n):
                raise ValueError(f"node {k}: children must be later nodes of the tree")
        return self


class Calibration(BaseModel):
    model_config = ConfigDict(extra="forbid")
    x: list[Annotated[float, Field(allow_inf_nan=False, ge=0.0, le=1.0)]] = Field(min_length=2, max_length=10_000)
    y: list[Annotated[float, Field(allow_inf_nan=False, ge=0.0, le=1.0)]] = Field(min_length=2, max_length=10_000)

    @model_validator(mode="after")
    def _monotone(self) -> Calibration:
        if len(self.x) != len(self.y):
            raise ValueError("x and y must be equally long")
        if any(b < a for a, b in zip(self.x, self.x[1:], strict=False)):
            raise ValueError("x must not decrease")
        return self


class ModelFile(BaseModel):
    model_config = ConfigDict(extra="forbid")
    format: Literal["segame-clutter-model/1"]
    features: list[str]
    kind: Literal["trees", "logistic"]
    init: Annotated[float, Field(allow_inf_nan=False)] = 0.0
    learning_rate: Annotated[float, Field(allow_inf_nan=False, gt=0.0, le=10.0)] = 1.0
    trees: list[Tree] = Field(default_factory=list, max_length=5000)
    mean: list[Annotated[float, Field(allow_inf_nan=False)]] = Field(default_factory=list)
    scale: list[Annotated[float, Field(allow_inf_nan=False, gt=0.0)]] = Field(default_factory=list)
    weights: list[Annotated[float, Field(allow_inf_nan=False)]] = Field(default_factory=list)
    bias: Annotated[float, Field(allow_inf_nan=False)] = 0.0
    calibration: Calibration
    card: dict = Field(default_factory=dict)  # sources, seeds, splits, metrics (written by the trainer)

    @model_validator(mode="after")
    def _consistent(self) -> ModelFile:
        if tuple(self.features) != FEATURES:
            raise ValueError(f"features must be {','.join(FEATURES)} (this detector's), got {','.join(self.features)}")
        if self.kind == "trees" and not self.trees:
            raise ValueError("a trees model needs trees")
        if sum(len(t.feature) for t in self.trees) > MAX_NODES:
            raise ValueError(f"more than {MAX_NODES} tree nodes")
        if self.kind == "logistic" and not (len(self.weights) == len(self.mean) == len(self.scale) == len(FEATURES)):
            raise ValueError(f"weights, mean and scale must each hold {len(FEATURES)} numbers")
        return self


class ClutterModel:
    """A loaded model: probability(X) for feature rows X (n, len(FEATURES))."""

    def __init__(self, spec: ModelFile) -> None:
        self.spec = spec
        self._forest = _Forest(spec.trees, spec.learning_rate) if spec.trees else None
        self._cal_x, self._cal_y = np.asarray(spec.calibration.x), np.asarray(spec.calibration.y)

    @property
    def card(self) -> dict:
        return self.spec.card

    def raw(self, x: np.ndarray) -> np.ndarray:
        """The model's own probability, before calibration."""
        x = np.atleast_2d(np.asarray(x, float))
        s = self.spec
        if s.kind == "logistic":
            z = ((x - np.asarray(s.mean)) / np.asarray(s.scale)) @ np.asarray(s.weights) + s.bias
        else:
            z = self._forest.log_odds(x, s.init)
        return 1.0 / (1.0 + np.exp(-np.clip(z, -40.0, 40.0)))

    def probability(self, x: np.ndarray) -> np.ndarray:
        """Calibrated probability that each row's track is the drone."""
        return np.interp(self.raw(x), self._cal_x, self._cal_y)


class _Forest:
    """The trees as one set of flat arrays, every row down every tree at once (one step per level of the deepest
    tree): a frame's scoring is one pass over its tracks, not a pass per tree."""

    def __init__(self, trees: list[Tree], learning_rate: float) -> None:
        offsets = np.cumsum([0] + [len(t.feature) for t in trees])
        self.roots = offsets[:-1]
        self.feature = np.concatenate([t.feature for t in trees])
        self.threshold = np.concatenate([t.threshold for t in trees])
        self.step = np.concatenate([t.value for t in trees]) * learning_rate  # each leaf's share of the log-odds
        split, here = self.feature >= 0, np.arange(len(self.feature))
        # a leaf's children are itself, so that a row that reached its leaf stays there at the later levels
        self.left, self.right = (
            np.where(split, np.concatenate([np.asarray(side(t)) + o for t, o in zip(trees, self.roots, strict=True)]),
                     here) for side in (lambda t: t.left, lambda t: t.right))
        self.depth = max(_depth(t.feature, t.left, t.right) for t in trees)

    def log_odds(self, x: np.ndarray, init: float) -> np.ndarray:
        """init plus each tree's leaf for each row of x, added tree after tree (the trees' own order)."""
        x = x.astype(np.float32).astype(float)  # scikit-learn's trees compare float32 features
        rows = np.arange(len(x))[:, None]
        node = np.broadcast_to(self.roots, (len(x), len(self.roots)))
        for _ in range(self.depth - 1):
            go_left = x[rows, np.maximum(self.feature[node], 0)] <= self.threshold[node]
            node = np.where(go_left, self.left[node], self.right[node])
        terms = np.column_stack([np.full(len(x), init), self.step[node]])
        return np.cumsum(terms, axis=1)[:, -1]  # a running sum: the same additions in the same order as tree by tree


def _depth(feature: list[int], left: list[int], right: list[int]) -> int:
    depth = [0] * len(feature)
    for k in range(len(feature)):  # children come after their parent (checked by Tree)
        if feature[k] >= 0:
            depth[left[k]] = depth[right[k]] = depth[k] + 1
    return max(depth) + 1


def load_clutter_model(path: str | Path = DEFAULT_MODEL) -> ClutterModel:
    """The model file; ValueError (LoadError / SchemaError, one line naming the file and field) otherwise."""
    field = f"clutter model {path}"
    raw = read_bounded(path, field, MAX_MODEL_BYTES)
    return ClutterModel(validate(ModelFile, load_json(raw, field, MAX_MODEL_BYTES), field))


def chosen_clutter_model(name: str) -> ClutterModel | None:
    """The clutter test a user names: '' the shipped model, 'none' the hand-set cues (None), else a model file."""
    return None if name == "none" else load_clutter_model(name or DEFAULT_MODEL)


def capped(rows: np.ndarray) -> np.ndarray:
    """Feature rows (n, len(FEATURES)) capped where CAP says, non-finite values as 0."""
    rows = np.minimum(rows, _CAPS)
    return np.where(np.isfinite(rows), rows, 0.0)
