"""Maximum-likelihood fit of the detection model (docs/model.md) to the detector's hit/miss record.

The model's per-step detection probability of one camera at range d and off-axis angle gamma is

    K(d, gamma) = p0 (1 / (alpha d^2 + 1) + sigma) / (1 + sigma) * Psi(gamma)
    alpha = (1/q - 1) / R^2,   Psi = sigmoid(c (cos gamma - cos(theta/2))),   c = k / (1 - cos(theta/2))

with the camera's range R and field of view theta from the site, and the fitted site-file constants
p0 = `peak_detection`, q = `decay_at_range`, k = `fov_sharpness` and (optionally) `sigma`. The paper's K is
per step of the plan (dt), so the record is first folded into steps: all frames of one camera within one step
make one Bernoulli trial, a hit when any frame of the step was a hit, at the range and angle of the step's first
frame (the model evaluates the step at its start, t_k). Frames where truth has the drone hidden by a building are
left out by the caller: the occlusion term is geometry, not fitted here.

The likelihood is maximised over the coordinates logit p0, logit q, log k, log sigma, bounded to the site
schema's range of each parameter (segame_planner.site.ModelParams: p0 <= 0.999, ...), so the fit always loads as
a site file's `model:` section. A record that pushes a parameter past its range (every step a hit: p0 -> 1)
leaves it at the bound, and the fit names it (`Fit.at_bound`); standard errors come from the inverse of the
observed information (central differences of the log-likelihood) of the parameters inside their range, mapped
back to the site's parameters by the delta method; a parameter at its bound has none.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize
from scipy.special import expit, logit
from scipy.stats import chi2
from segame_planner.model import alpha_from_range, sigmoid, sigmoid_sharpness

FITTED = ("peak_detection", "decay_at_range", "fov_sharpness", "sigma")
LOGIT = ("peak_detection", "decay_at_range")  # fitted as logit, the others as log
PROBABILITY_FLOOR = 1e-12  # keeps log(K) and log(1 - K) finite at a trial step of the optimiser
OPEN_BOUND = 1e-6  # a schema bound that excludes its value (gt 0) or that log cannot reach (ge 0), as a fraction
# of the upper bound
AT_BOUND = 1e-6  # [free coordinate] a fitted value this near its bound is reported at it


def schema_bounds(name: str) -> tuple[float, float]:
    """(lowest, highest) value of model parameter `name` that the site schema accepts and the fit's coordinate
    reaches, from segame_planner.site.ModelParams' own constraints."""
    import typing

    from segame_planner.site import ModelParams

    lo, hi, lo_closed = -math.inf, math.inf, True
    hint = typing.get_type_hints(ModelParams, include_extras=True)[name]
    for c in (m for info in getattr(hint, "__metadata__", ()) for m in getattr(info, "metadata", ())):
        lo, lo_closed = (c.ge, True) if hasattr(c, "ge") else (c.gt, False) if hasattr(c, "gt") else (lo, lo_closed)
        hi = c.le if hasattr(c, "le") else c.lt * (1 - OPEN_BOUND) if hasattr(c, "lt") else hi
    if name not in LOGIT and (lo <= 0.0 or not lo_closed):
        lo = max(lo, 0.0) + OPEN_BOUND * hi
    return float(lo), float(hi)


@dataclass(frozen=True)
class Camera:
    range: float  # R [m]
    fov: float  # theta [rad]
    directional: bool = True


@dataclass(frozen=True)
class Trials:
    """One Bernoulli trial per element: the camera's constants and the geometry of the step."""

    range_m: np.ndarray  # camera's nominal range R [m]
    fov: np.ndarray  # camera's field of view theta [rad]
    directional: np.ndarray  # bool
    distance: np.ndarray  # d [m]
    off_axis: np.ndarray  # gamma [rad]
    hit: np.ndarray  # 0/1


@dataclass(frozen=True)
class FrameRecord:
    camera_id: str
    time: float  # [s]
    distance: float  # [m]
    off_axis: float  # [rad]
    hit: bool


@dataclass(frozen=True)
class CalibrationBin:
    trials: int
    predicted: float  # mean predicted K in the bin
    observed: float  # observed hit rate


@dataclass(frozen=True)
class Fit:
    params: dict[str, float]
    standard_errors: dict[str, float]
    log_likelihood: float
    null_log_likelihood: float  # a constant hit rate
    trials: int
    hits: int
    tables: dict[str, list[CalibrationBin]] = field(default_factory=dict)  # by predicted, distance, off_axis
    chi_square_p: dict[str, float] = field(default_factory=dict)  # Hosmer-Lemeshow p-value of each table
    converged: bool = True
    at_bound: dict[str, str] = field(default_factory=dict)  # parameter -> "lower" | "upper": held at its schema bound


def fold_into_steps(records: Sequence[FrameRecord], cameras: dict[str, Camera], dt: float) -> Trials:
    """One trial per (camera, step of dt): hit if any frame of the step hit, geometry of the step's first frame."""
    if dt <= 0:
        raise ValueError(f"dt: must be positive, got {dt}")
    steps: dict[tuple[str, int], list] = {}
    for r in sorted(records, key=lambda r: r.time):
        if r.camera_id not in cameras:
            raise ValueError(f"records.camera_id: {r.camera_id!r} is not a sensor of the site")
        key = (r.camera_id, math.floor(r.time / dt))
        if key in steps:
            steps[key][3] = steps[key][3] or r.hit
        else:
            steps[key] = [r.camera_id, r.distance, r.off_axis, r.hit]
    rows = list(steps.values())
    cams = [cameras[row[0]] for row in rows]
    return Trials(range_m=np.array([c.range for c in cams], float), fov=np.array([c.fov for c in cams], float),
                  directional=np.array([c.directional for c in cams], bool),
                  distance=np.array([row[1] for row in rows], float),
                  off_axis=np.array([row[2] for row in rows], float),
                  hit=np.array([row[3] for row in rows], float))


def detection_per_step(trials: Trials, params: dict[str, float]) -> np.ndarray:
    """K of every trial under the model's constants `params` (the site-file names) [-]."""
    sigma = params["sigma"]
    alpha = alpha_from_range(trials.range_m, params["decay_at_range"])
    decay = (1.0 / (alpha * trials.distance**2 + 1.0) + sigma) / (1.0 + sigma)
    sharp = np.array([sigmoid_sharpness(f, params["fov_sharpness"]) for f in trials.fov])
    psi = np.where(trials.directional, sigmoid(sharp * (np.cos(trials.off_axis) - np.cos(trials.fov / 2.0))), 1.0)
    return params["peak_detection"] * decay * psi


def _to_params(u: np.ndarray, names: tuple[str, ...], fixed: dict[str, float]) -> dict[str, float]:
    p = dict(fixed)
    for name, x in zip(names, u, strict=True):
        p[name] = float(expit(x)) if name in LOGIT else float(math.exp(x))
    return p


def _to_free(params: dict[str, float], names: tuple[str, ...]) -> np.ndarray:
    return np.array([logit(params[n]) if n in LOGIT else math.log(params[n]) for n in names])


def _free_bounds(names: tuple[str, ...]) -> list[tuple[float, float]]:
    return [tuple(float(logit(v)) if n in LOGIT else math.log(v) for v in schema_bounds(n)) for n in names]


def log_likelihood(trials: Trials, params: dict[str, float]) -> float:
    k = np.clip(detection_per_step(trials, params), PROBABILITY_FLOOR, 1.0 - PROBABILITY_FLOOR)
    return float(np.sum(trials.hit * np.log(k) + (1.0 - trials.hit) * np.log1p(-k)))


def _hessian(f, u: np.ndarray, h: float = 1e-4) -> np.ndarray:
    n = u.size
    hess = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            e_i, e_j = np.eye(n)[i] * h, np.eye(n)[j] * h
            hess[i, j] = hess[j, i] = (f(u + e_i + e_j) - f(u + e_i - e_j) - f(u - e_i + e_j) + f(u - e_i - e_j)) / (
                4 * h * h)
    return hess


def calibration_table(trials: Trials, params: dict[str, float], by: str = "predicted",
                      bins: int = 10) -> list[CalibrationBin]:
    """Trials in bins of equal count by predicted K, by distance or by off-axis angle: the mean prediction beside
    the observed rate (a model that leaves out how K varies with a covariate shows in that covariate's table)."""
    k = detection_per_step(trials, params)
    key = {"predicted": k, "distance": trials.distance, "off_axis": trials.off_axis}[by]
    order = np.argsort(key, kind="stable")
    return [CalibrationBin(int(idx.size), float(np.mean(k[idx])), float(np.mean(trials.hit[idx])))
            for idx in np.array_split(order, min(bins, k.size)) if idx.size]


def hosmer_lemeshow(table: list[CalibrationBin]) -> tuple[float, float]:
    """Hosmer-Lemeshow statistic over the table's bins and its chi-square p-value (bins - 2 degrees of freedom)."""
    stat = 0.0
    for b in table:
        var = b.trials * b.predicted * (1.0 - b.predicted)
        if var > 0:
            stat += (b.trials * (b.observed - b.predicted)) ** 2 / var
    dof = max(len(table) - 2, 1)
    return stat, float(chi2.sf(stat, dof))


def fit_model(trials: Trials, start: dict[str, float], fit_sigma: bool = False) -> Fit:
    """Maximum-likelihood constants starting from `start` (every name in FITTED); sigma stays at its start value
    unless fit_sigma (it is barely identified by records that do not reach far beyond the nominal range)."""
    if trials.hit.size == 0:
        raise ValueError("records: no trials to fit")
    names = FITTED if fit_sigma else FITTED[:3]
    fixed = {n: start[n] for n in FITTED if n not in names}

    def nll(u: np.ndarray) -> float:
        return -log_likelihood(trials, _to_params(u, names, fixed))

    bounds = _free_bounds(names)
    u0 = np.clip(_to_free(start, names), [b[0] for b in bounds], [b[1] for b in bounds])
    res = minimize(nll, u0, method="L-BFGS-B", bounds=bounds,
                   options={"ftol": 1e-13, "gtol": 1e-7, "maxiter": 1000})
    params = _to_params(res.x, names, fixed)
    at_bound = {n: side for n, x, b in zip(names, res.x, bounds, strict=True)
                for side, edge in (("lower", b[0]), ("upper", b[1])) if abs(x - edge) <= AT_BOUND}
    se = _standard_errors(nll, res.x, names, params, at_bound)
    hits = int(trials.hit.sum())
    rate = min(max(hits / trials.hit.size, PROBABILITY_FLOOR), 1 - PROBABILITY_FLOOR)
    null = hits * math.log(rate) + (trials.hit.size - hits) * math.log1p(-rate)
    tables = {by: calibration_table(trials, params, by) for by in ("predicted", "distance", "off_axis")}
    return Fit(params=params, standard_errors=se, log_likelihood=-float(res.fun), null_log_likelihood=null,
               trials=int(trials.hit.size), hits=hits, tables=tables,
               chi_square_p={by: hosmer_lemeshow(t)[1] for by, t in tables.items()},
               converged=bool(res.success), at_bound=at_bound)


def _standard_errors(nll, u: np.ndarray, names: tuple[str, ...], params: dict[str, float],
                     at_bound: dict[str, str]) -> dict[str, float]:
    """Delta-method standard errors of the parameters inside their range (the information of those alone: a
    parameter at its bound is held there)."""
    free = [i for i, n in enumerate(names) if n not in at_bound]
    if not free:
        return {}

    def inner(v: np.ndarray) -> float:
        w = u.copy()
        w[free] = v
        return nll(w)

    cov = np.linalg.pinv(_hessian(inner, u[free]))
    out = {}
    for k, i in enumerate(free):
        n = names[i]
        jac = params[n] * (1 - params[n]) if n in LOGIT else params[n]  # d(param)/d(free coordinate)
        out[n] = float(abs(jac) * math.sqrt(max(cov[k, k], 0.0)))
    return out
