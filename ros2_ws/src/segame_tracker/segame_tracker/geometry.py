"""Rays from a camera to the drone: the angles a point shows, their Jacobian, and triangulation.

A sighting is a bearing (CCW from +x) and an elevation (above the horizontal) from the camera's
mount, map frame, each with a 1-sigma. Triangulation is the weighted least squares fit of a point to
two or more such rays in the angles themselves (Gauss-Newton), so each ray counts with the weight its
stated sigmas give it, and the covariance of the point is (J^T R^-1 J)^-1 at the solution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MIN_HORIZONTAL = 1e-6  # [m] a point this close to straight above a camera has no bearing


def wrap(a):
    """Angles wrapped to [-pi, pi) [rad]."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def direction(bearing: float, elevation: float) -> np.ndarray:
    """Unit vector of a ray, map frame."""
    ce = math.cos(elevation)
    return np.array([ce * math.cos(bearing), ce * math.sin(bearing), math.sin(elevation)])


def angles(points: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """(bearing, elevation) [rad] of `points` (..., 3) seen from `origin` (..., 3): shape (..., 2)."""
    d = np.asarray(points, dtype=float) - np.asarray(origin, dtype=float)
    rho = np.hypot(d[..., 0], d[..., 1])
    return np.stack((np.arctan2(d[..., 1], d[..., 0]), np.arctan2(d[..., 2], rho)), axis=-1)


def angle_jacobian(points: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """d(bearing, elevation) / d(point) of `points` (..., 3) from `origin`: shape (..., 2, 3)."""
    d = np.asarray(points, dtype=float) - np.asarray(origin, dtype=float)
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    rho2 = np.maximum(dx * dx + dy * dy, MIN_HORIZONTAL ** 2)
    rho = np.sqrt(rho2)
    r2 = rho2 + dz * dz
    zero = np.zeros_like(dx)
    row_b = np.stack((-dy / rho2, dx / rho2, zero), axis=-1)
    row_e = np.stack((-dx * dz / (r2 * rho), -dy * dz / (r2 * rho), rho / r2), axis=-1)
    return np.stack((row_b, row_e), axis=-2)


@dataclass(frozen=True)
class Ray:
    """One camera's line of sight to the drone at one instant."""

    origin: np.ndarray  # [m] camera position, map frame
    bearing: float  # [rad]
    elevation: float  # [rad]
    bearing_sigma: float  # [rad] 1-sigma
    elevation_sigma: float  # [rad] 1-sigma


@dataclass(frozen=True)
class Triangulation:
    position: np.ndarray  # [m]
    covariance: np.ndarray  # [m^2] 3x3
    chi2: float  # sum of squared normalised angle residuals; chi-square with 2 n - 3 dof if the sigmas are right
    ranges: np.ndarray  # [m] distance from each ray's origin, signed: negative = behind the camera


def closest_point(origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """The point nearest (least squares in distance) to lines through `origins` along unit `directions`."""
    eye = np.eye(3)
    proj = eye[None, :, :] - directions[:, :, None] * directions[:, None, :]
    a = proj.sum(axis=0)
    b = np.einsum("nij,nj->i", proj, origins)
    return np.linalg.solve(a, b)


def triangulate(rays: list[Ray], iterations: int = 10, tolerance: float = 1e-9) -> Triangulation | None:
    """Weighted least squares point of two or more rays in their angles; None when the rays are (nearly)
    parallel (the normal matrix is singular) or the fit does not settle."""
    if len(rays) < 2:
        return None
    origins = np.array([r.origin for r in rays], dtype=float)
    dirs = np.array([direction(r.bearing, r.elevation) for r in rays])
    measured = np.array([[r.bearing, r.elevation] for r in rays])
    inv_sigma = 1.0 / np.array([[r.bearing_sigma, r.elevation_sigma] for r in rays])
    try:
        p = closest_point(origins, dirs)
    except np.linalg.LinAlgError:
        return None
    normal = np.eye(3)
    for _ in range(iterations):
        resid = measured - angles(p[None, :], origins)
        resid[:, 0] = wrap(resid[:, 0])
        jac = angle_jacobian(p[None, :], origins)  # (n, 2, 3)
        weighted_j = (jac * inv_sigma[:, :, None]).reshape(-1, 3)
        weighted_r = (resid * inv_sigma).reshape(-1)
        normal = weighted_j.T @ weighted_j
        if np.linalg.cond(normal) > 1e12:
            return None
        step = np.linalg.solve(normal, weighted_j.T @ weighted_r)
        p = p + step
        if float(np.linalg.norm(step)) < tolerance * (1.0 + float(np.linalg.norm(p))):
            break
    else:
        return None
    resid = measured - angles(p[None, :], origins)
    resid[:, 0] = wrap(resid[:, 0])
    jac = angle_jacobian(p[None, :], origins)
    weighted_j = (jac * inv_sigma[:, :, None]).reshape(-1, 3)
    normal = weighted_j.T @ weighted_j
    ranges = np.einsum("ni,ni->n", p[None, :] - origins, dirs)
    return Triangulation(p, np.linalg.inv(normal), float(np.sum((resid * inv_sigma) ** 2)), ranges)


def chi2_quantile(probability: float, dof: int) -> float:
    """Chi-square quantile for 1 or 2 degrees of freedom, in closed form (2) or by bisection of
    erf (1), so that the node needs no scipy."""
    if not 0.0 < probability < 1.0:
        raise ValueError(f"probability: must be in (0, 1), got {probability!r}")
    if dof == 2:
        return -2.0 * math.log1p(-probability)
    if dof != 1:
        raise ValueError(f"dof: only 1 or 2, got {dof!r}")
    lo, hi = 0.0, 100.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if math.erf(math.sqrt(mid / 2.0)) < probability:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
