"""Detection model of the paper (Sec. III-B), written once for numpy and CasADi.

Every function takes `xp`, either the numpy module or the casadi module: both provide
sqrt, exp, log, log1p and fmax with the same meaning, so the NLPs (CasADi, symbolic) and the
grid search / evaluation (numpy, vectorised) use the very same formulas.

  psi_j(t)  = psi0 + (2 dpsi / pi) asin(sin(2 pi t / T + phi))      pan angle [rad] (phi: the sweep's phase)
  D_j(z)    = 1 / (alpha |x_j - z|^2 + 1) + sigma                   distance decay [-]
  Psi_j     = 1 / (1 + exp(-c (cos gamma - cos(theta / 2))))        sigmoid FOV (1 for omni) [-]
  K_j       = p0 * D_j Psi_j V_j / (1 + sigma)                      per-step detection, < p0 < 1 [-]
  J         = -sum_k sum_j ln(1 - K_j(z_k, t_k))                    cumulative hazard [-]
  P_d       = 1 - exp(-J)

V_j is the smooth line-of-sight factor (1 unless occlusion is switched on).

A placement is an array (M, 2) of mounts, or (M, 6) when the defender also chooses the schedules
(schedules.py): columns 2-5 then hold each sensor's psi0 [rad], signed half-sweep [rad], period [s] and
phase [rad] (omni rows are ignored), and every function here that takes `positions` uses those schedules
(`placement_constants`) instead of the site's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from types import ModuleType
from typing import Any

import numpy as np
from segame_common.pan_schedule import pan_angle

from .site import Building, ModelParams, Site

TINY_DISTANCE_SQ = 1e-6  # [m^2] keeps the bearing defined when z meets x_j


@dataclass(frozen=True)
class SensorConstants:
    """Per-sensor model constants in arrays of length M (positions are decision variables, not here)."""

    directional: np.ndarray  # bool
    alpha: np.ndarray  # [1/m^2]
    cos_half_fov: np.ndarray  # cos(theta/2) [-]
    sharpness: np.ndarray  # c [-]
    psi0: np.ndarray  # [rad]
    half_sweep: np.ndarray  # signed [rad]
    period: np.ndarray  # [s]
    building_index: np.ndarray  # index into site.buildings
    phase: np.ndarray  # phi [rad]: psi(t) = psi0 + (2 dpsi / pi) asin(sin(2 pi t / T + phi))


MOUNT_COLUMNS = 2  # x, y [m]
SCHEDULE_COLUMNS = ("psi0", "half_sweep", "period", "phase")  # columns 2..5 of a placement with schedules


def mounts_of(placement: np.ndarray) -> np.ndarray:
    """The mounts (M, 2) [m] of a placement with or without schedules."""
    return np.asarray(placement)[:, :MOUNT_COLUMNS]


def has_schedules(placement: np.ndarray) -> bool:
    return np.asarray(placement).shape[1] == MOUNT_COLUMNS + len(SCHEDULE_COLUMNS)


def placement_constants(consts: SensorConstants, placement: np.ndarray) -> SensorConstants:
    """`consts` with the schedules a placement carries (columns 2-5), for its directional sensors."""
    if not has_schedules(placement):
        return consts
    placement = np.asarray(placement, dtype=float)
    d = consts.directional
    columns = {name: np.where(d, placement[:, MOUNT_COLUMNS + i], getattr(consts, name))
               for i, name in enumerate(SCHEDULE_COLUMNS)}
    return replace(consts, **columns)


def site_schedules(site: Site) -> np.ndarray:
    """The site's own schedules as placement columns (M, 4): psi0, half_sweep, period, phase."""
    return np.array([[s.psi0, s.half_sweep, s.period, s.phase] for s in site.sensors], dtype=float)


def alpha_from_range(range_m: float, decay_at_range: float) -> float:
    """alpha [1/m^2] such that 1/(alpha R^2 + 1) = decay_at_range."""
    return (1.0 / decay_at_range - 1.0) / range_m**2


def sigmoid_sharpness(fov: float, fov_sharpness: float) -> float:
    """c such that the sigmoid argument at the FOV centreline is fov_sharpness (scale-free in FOV)."""
    return fov_sharpness / max(1.0 - math.cos(fov / 2.0), 1e-9)


def sensor_constants(site: Site) -> SensorConstants:
    ids = [b.id for b in site.buildings]
    s = site.sensors
    return SensorConstants(
        directional=np.array([x.directional for x in s]),
        alpha=np.array([alpha_from_range(x.range, site.model.decay_at_range) for x in s]),
        cos_half_fov=np.array([math.cos(x.fov / 2.0) for x in s]),
        sharpness=np.array([sigmoid_sharpness(x.fov, site.model.fov_sharpness) for x in s]),
        psi0=np.array([x.psi0 for x in s]),
        half_sweep=np.array([x.half_sweep for x in s]),
        period=np.array([x.period for x in s]),
        building_index=np.array([ids.index(x.building) for x in s]),
        phase=np.array([x.phase for x in s]),
    )


def headings(consts: SensorConstants, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of each sensor's heading at each time: arrays (M, T).

    Through the clock the drivers run (segame_common.pan_schedule), the phase as a shift of time: the angle
    the solver scores is the one a camera points at. `sweep_angle` is the same formula for both backends.
    """
    psi = np.stack([pan_angle(times + phi * T / (2.0 * math.pi), p, h, T)
                    for p, h, T, phi in zip(consts.psi0, consts.half_sweep, consts.period, consts.phase, strict=True)])
    return np.cos(psi), np.sin(psi)


def phase_delay(period: float, phase: float) -> float:
    """The time after the epoch at which a sweep of phase phi passes psi0 in its first direction, in [0, T) [s]:
    (-phi T / (2 pi)) mod T. A driver phasing psi0 + (2 dpsi / pi) asin(sin(2 pi (t - e) / T)) from
    e = epoch + this sweeps as the model's sweep with phase phi (conversions.mounts_message)."""
    return (-phase * period / (2.0 * math.pi)) % period


def triangle_wave(u, xp: ModuleType = np):
    """asin(sin(u)) as pi/2 - |w - pi| with w = (u + pi/2) mod 2 pi: the same values, and for CasADi a slope of
    exactly +-1 and a zero second derivative away from the turning points (asin(sin u)'s automatic derivative
    is 0/0 at them)."""
    w = u + 0.5 * math.pi
    w = w - 2.0 * math.pi * xp.floor(w / (2.0 * math.pi))
    return 0.5 * math.pi - xp.fabs(w - math.pi)


def sweep_angle(t, psi0, half_sweep, period, phase, xp: ModuleType = np):
    """psi(t) = psi0 + (2 dpsi / pi) asin(sin(2 pi t / T + phi)) [rad] (paper eq. 3 with a phase), for numpy
    or CasADi; t [s] after the schedule epoch."""
    return psi0 + (2.0 / math.pi) * half_sweep * triangle_wave(2.0 * math.pi * t / period + phase, xp)


def sigmoid(x, xp: ModuleType = np):
    """1 / (1 + exp(-x)) as (1 + tanh(x / 2)) / 2: no overflow and finite gradients for narrow FOVs."""
    if isinstance(x, np.ndarray):  # the same operations in place on one temporary (the lattice's field, J)
        y = np.multiply(x, 0.5)
        np.tanh(y, out=y)
        y += 1.0
        y *= 0.5
        return y
    return 0.5 * (1.0 + xp.tanh(0.5 * x))


def log_sum_exp_terms(values: list, eps: float, xp: ModuleType = np) -> tuple[Any, list, Any]:
    """(m, [exp((v - m) / eps)], their sum) with m = max(v): the stable pieces of a log-sum-exp."""
    m = values[0]
    for v in values[1:]:
        m = xp.fmax(m, v)
    exps = [xp.exp((v - m) / eps) for v in values]
    total = exps[0]
    for e in exps[1:]:
        total = total + e
    return m, exps, total


def smooth_max(values: list, eps: float, xp: ModuleType = np):
    """eps * log(sum exp(v / eps)), evaluated stably; >= max(v), <= max(v) + eps ln(len(v))."""
    m, _, total = log_sum_exp_terms(values, eps, xp)
    return m + eps * xp.log(total)


def boundary_residual(x, y, building: Building, eps: float, xp: ModuleType = np):
    """Paper eq. 21: R(x) = -eps ln sum_k exp((A_k x - b_k) / eps); R = 0 is the smoothed boundary [m]."""
    g = [float(a[0]) * x + float(a[1]) * y - float(b) for a, b in zip(building.A, building.b, strict=True)]
    return -smooth_max(g, eps, xp)


def sight_line_visibility(sx, sy, zx, zy, buildings: tuple[Building, ...], model: ModelParams,
                          xp: ModuleType = np):
    """Smooth line-of-sight factor in (0, 1]: product over buildings of (1 - blocked fraction).

    A building blocks the sight line sensor->target by how deep the segment reaches into it
    (penetration_depth, exact up to a smoothing of occlusion_smoothing), so the factor stays
    differentiable in both the sensor and the target position (building_blocked).
    """
    visibility = 1.0
    for b in buildings:
        visibility = visibility * (1.0 - building_blocked(sx, sy, zx, zy, b, model, xp))
    return visibility


def building_blocked(sx, sy, zx, zy, b: Building, model: ModelParams, xp: ModuleType = np):
    """The fraction of the sight line sensor->target that building b blocks, in [0, 1):
    sigmoid(s (depth - margin)) with depth the smoothed penetration depth of the segment (penetration_depth)."""
    depth = penetration_depth(sx, sy, zx, zy, b, model.occlusion_smoothing, xp)
    return sigmoid(model.occlusion_sharpness * (depth - model.occlusion_margin), xp)


def penetration_depth(sx, sy, zx, zy, b: Building, tau: float, xp: ModuleType = np):
    """How deep the segment x -> z reaches into the convex polygon b, smoothed at temperature tau [m].

    Exact depth: D = max_{t in [0, 1]} min_k l_k(t), with l_k(t) = b_k - A_k p(t) the distance of p(t) = x + t (z - x)
    inside face k (unit normals), so D > 0 iff the segment enters the interior (D < 0: it misses by at least
    -D). By LP duality D = min over lambda in the simplex of max(lambda . c, lambda . q), with c_k = l_k(0) and
    q_k = l_k(1) the distances of the two ends; the minimum sits on a vertex of the simplex (one face:
    max(c_k, q_k)) or on an edge where lambda . a = 0, a = c - q (two faces whose distances cross on the segment,
    weight |a_l| / (|a_k| + |a_l|) on face k). Smoothed: each pair of faces k <= l gets the weight
    h(a_l) / (h(a_k) + h(a_l)) with h(a) = sqrt(a^2 + tau^2) (1 for k = l), its two end values are combined by a
    smooth max and the pairs by a smooth min, both at temperature tau. Every pair's max(., .) bounds D from above
    (weak duality, for any weight), so  D - tau ln(n_pairs) <= depth <= D + tau (1 + ln 2)  (docs/model.md).
    """
    c = [float(off) - float(a[0]) * sx - float(a[1]) * sy for a, off in zip(b.A, b.b, strict=True)]
    q = [float(off) - float(a[0]) * zx - float(a[1]) * zy for a, off in zip(b.A, b.b, strict=True)]
    h = [xp.sqrt((ck - qk) * (ck - qk) + tau * tau) for ck, qk in zip(c, q, strict=True)]
    bounds = []
    for k in range(len(c)):
        bounds.append(smooth_max([c[k], q[k]], tau, xp))
        for m in range(k + 1, len(c)):
            weight = h[m] / (h[k] + h[m])
            bounds.append(smooth_max([c[m] + weight * (c[k] - c[m]), q[m] + weight * (q[k] - q[m])], tau, xp))
    return -smooth_max([-v for v in bounds], tau, xp)


def sight_line_visibility_near(sx, sy, zx, zy, buildings: tuple[Building, ...], model: ModelParams) -> np.ndarray:
    """sight_line_visibility on numpy arrays (any broadcastable shapes), compiled (kernels.py): each building's
    term is taken only where it blocks the line by 2^-60 or more, so 1 - blocked is exact where it is left out."""
    from .kernels import Faces, visibility  # numba takes a second to load: only for occlusion

    return visibility(sx, sy, zx, zy, Faces.of(buildings, model))


def static_detection(dist_sq, sx, sy, zx, zy, j: int, consts: SensorConstants, site: Site, xp: ModuleType = np,
                     visibility=None):
    """The heading-free part of K_j: p0 D_j V_j / (1 + sigma), with dist_sq = |x_j - z|^2 [-]; `visibility`: V of
    these sight lines when the caller has it already (it depends on the geometry only, not on the sensor)."""
    model = site.model
    decay = 1.0 / (float(consts.alpha[j]) * dist_sq + 1.0) + model.sigma
    k = (model.peak_detection / (1.0 + model.sigma)) * decay
    if model.occlusion:
        if visibility is None:
            visibility = (sight_line_visibility_near(sx, sy, zx, zy, site.buildings, model) if xp is np else
                          sight_line_visibility(sx, sy, zx, zy, site.buildings, model, xp))
        k = k * visibility
    return k


def fov_factor(cos_gamma, j: int, consts: SensorConstants, xp: ModuleType = np):
    """Psi_j: the sigmoid field of view at cos of the angle off the heading [-]."""
    if isinstance(cos_gamma, np.ndarray):
        x = np.subtract(cos_gamma, float(consts.cos_half_fov[j]))
        x *= float(consts.sharpness[j])
        return sigmoid(x, xp)
    return sigmoid(float(consts.sharpness[j]) * (cos_gamma - float(consts.cos_half_fov[j])), xp)


def step_hazard(k, xp: ModuleType = np):
    """-ln(1 - K): one step's hazard of a per-step detection probability K [-]."""
    if isinstance(k, np.ndarray):
        y = np.negative(k)
        np.log1p(y, out=y)
        return np.negative(y, out=y)
    return -xp.log1p(-k)


def sensor_hazard(zx, zy, sx, sy, cos_h, sin_h, j: int, consts: SensorConstants, site: Site,
                  xp: ModuleType = np, visibility=None):
    """-ln(1 - K_j) of sensor j at (sx, sy) for targets (zx, zy) with headings (cos_h, sin_h); `visibility` as
    static_detection takes it.

    Arguments broadcast against each other (numpy) or are same-shape columns (CasADi).
    """
    dx = zx - sx
    dy = zy - sy
    dist_sq = dx * dx + dy * dy
    k = static_detection(dist_sq, sx, sy, zx, zy, j, consts, site, xp, visibility)
    if consts.directional[j]:
        k = k * fov_factor((dx * cos_h + dy * sin_h) / xp.sqrt(dist_sq + TINY_DISTANCE_SQ), j, consts, xp)
    return step_hazard(k, xp)


def hazard_per_sensor(path: np.ndarray, positions: np.ndarray, site: Site,
                      consts: SensorConstants | None = None) -> np.ndarray:
    """Hazard terms (M, N) of each sensor at steps k = 0..N-1 of a path (N+1, 2) [-]."""
    consts = placement_constants(consts or sensor_constants(site), positions)
    times = site.mission.step_times[:-1]
    cos_h, sin_h = headings(consts, times)
    zx, zy = path[:-1, 0], path[:-1, 1]
    return np.stack([sensor_hazard(zx, zy, positions[j, 0], positions[j, 1], cos_h[j], sin_h[j], j, consts, site)
                     for j in range(len(site.sensors))])


def cumulative_hazard(path: np.ndarray, positions: np.ndarray, site: Site,
                      consts: SensorConstants | None = None) -> float:
    """J = -sum ln(1 - K) over steps 0..N-1 and all sensors [-]."""
    return float(np.sum(hazard_per_sensor(path, positions, site, consts)))


def detection_probability(hazard: float) -> float:
    """P_d = 1 - exp(-J) (paper eq. 19) [-]."""
    return float(-math.expm1(-hazard))


def hazard_at(points: np.ndarray, times: np.ndarray, positions: np.ndarray, site: Site,
              consts: SensorConstants | None = None) -> np.ndarray:
    """Total hazard of all sensors at points (P, 2) and their own times (P,) [s]: array (P,) [-]."""
    consts = placement_constants(consts or sensor_constants(site), positions)
    cos_h, sin_h = headings(consts, np.asarray(times, dtype=float))
    total = np.zeros(len(points))
    for j in range(len(site.sensors)):
        total += sensor_hazard(points[:, 0], points[:, 1], positions[j, 0], positions[j, 1], cos_h[j], sin_h[j], j,
                               consts, site)
    return total
