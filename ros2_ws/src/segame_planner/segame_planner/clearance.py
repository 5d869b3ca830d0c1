"""Smooth lower bound of a point's distance to the nearest building, with its derivatives in closed form.

    l_b(p) = smooth_max_f (a_f . p - c_f) - eps ln F_b     per building b (faces f, unit normals a_f) [m]
    u(p)   = smooth_min_b l_b(p)  (temperature t)          nearest building [m]

smooth_max over faces over-estimates the largest face distance by at most eps ln F_b, so l_b is
below the true signed distance; the smooth min is below the smallest l_b. The attacker keeps
u >= clearance at every checked point. With face weights w_f = softmax(s / eps) and building
weights v_b = softmax(-l / t):
    grad l_b = sum_f w_f a_f                  hess l_b = (sum_f w_f a_f a_f^T - grad l_b grad l_b^T) / eps
    grad u   = sum_b v_b grad l_b             hess u   = sum_b v_b hess l_b
                                                         - (sum_b v_b grad l_b grad l_b^T - grad u grad u^T) / t
The attacker NLP hands IPOPT these second derivatives instead of automatic ones: evaluating them
costs a few function evaluations, where CasADi's Hessian of the same expression cost ten
(docs/model.md). Written once for numpy and CasADi (`xp`), like model.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from .model import log_sum_exp_terms
from .site import Building

NEAREST_BUILDING_SMOOTHING = 0.25  # soft-min temperature across buildings, a fraction of boundary_epsilon [-]


@dataclass
class ClearanceTerms:
    """u and its derivatives at each point (arrays or CasADi columns, one entry per point)."""

    value: Any  # u [m]
    grad_x: Any  # du/dx [-]
    grad_y: Any  # du/dy [-]
    hess_xx: Any  # [1/m]
    hess_xy: Any  # [1/m]
    hess_yy: Any  # [1/m]


def _softmax(values: list, temperature: float, xp: ModuleType) -> tuple[list, Any]:
    """Weights exp(v / T) / sum and T ln sum exp(v / T) (stable, model.log_sum_exp_terms)."""
    top, exps, total = log_sum_exp_terms(values, temperature, xp)
    return [e / total for e in exps], top + temperature * xp.log(total)


def building_bound(px, py, building: Building, eps: float, xp: ModuleType = np) -> ClearanceTerms:
    """l_b and its derivatives: a smooth lower bound of the signed distance to one convex building."""
    normals = [(float(a[0]), float(a[1])) for a in building.A]
    faces = [ax * px + ay * py - float(off) for (ax, ay), off in zip(normals, building.b, strict=True)]
    weights, smooth = _softmax(faces, eps, xp)
    value = smooth - eps * math.log(len(faces))
    gx = gy = sxx = sxy = syy = 0
    for w, (ax, ay) in zip(weights, normals, strict=True):
        gx, gy = gx + w * ax, gy + w * ay
        sxx, sxy, syy = sxx + w * (ax * ax), sxy + w * (ax * ay), syy + w * (ay * ay)
    return ClearanceTerms(value, gx, gy, (sxx - gx * gx) / eps, (sxy - gx * gy) / eps, (syy - gy * gy) / eps)


def nearest_building_bound(px, py, buildings: tuple[Building, ...] | list[Building], eps: float,
                           temperature: float, xp: ModuleType = np) -> ClearanceTerms:
    """u: the smooth min over buildings of l_b (temperature [m]); one building is returned as it is."""
    per = [building_bound(px, py, b, eps, xp) for b in buildings]
    if len(per) == 1:
        return per[0]
    weights, smooth = _softmax([-t.value for t in per], temperature, xp)
    value = -smooth
    gx = gy = hxx = hxy = hyy = 0
    oxx = oxy = oyy = 0  # sum_b v_b grad l_b grad l_b^T
    for v, t in zip(weights, per, strict=True):
        gx, gy = gx + v * t.grad_x, gy + v * t.grad_y
        hxx, hxy, hyy = hxx + v * t.hess_xx, hxy + v * t.hess_xy, hyy + v * t.hess_yy
        oxx, oxy, oyy = oxx + v * t.grad_x * t.grad_x, oxy + v * t.grad_x * t.grad_y, oyy + v * t.grad_y * t.grad_y
    return ClearanceTerms(value, gx, gy, hxx - (oxx - gx * gx) / temperature, hxy - (oxy - gx * gy) / temperature,
                          hyy - (oyy - gy * gy) / temperature)
