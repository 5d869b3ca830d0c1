"""The paper's analytic stationarity gradients (Sec. III-D), in numpy.

For the cumulative hazard J = -sum_k sum_j ln(1 - K_j(z_k, x_j, t_k)) with
K_j = p0 D_j Psi_j / (1 + sigma):
  grad_{z_k} J = sum_j p0/(1+sigma) (Psi_j grad D_j + D_j grad Psi_j) / (1 - K_j)
  grad D_j     = -2 alpha (z - x_j) / (alpha |x_j - z|^2 + 1)^2
  grad Psi_j   = c Psi_j (1 - Psi_j) / |z - x_j| [h_j - (h_j . r_j) r_j]
and grad_{x_j} K_j = -grad_{z} K_j. Used to verify the CasADi derivatives the solvers use
(tests/test_solver_gradients.py); without occlusion, as in the paper.
"""

from __future__ import annotations

import numpy as np

from .model import TINY_DISTANCE_SQ, headings, sensor_constants, sigmoid
from .site import Site


def _pointwise_terms(path: np.ndarray, positions: np.ndarray, site: Site) -> np.ndarray:
    """d(-ln(1 - K_j))/dz at each step k < N for each sensor: array (M, N, 2)."""
    if site.model.occlusion:
        raise ValueError("the paper's analytic gradients do not cover the occlusion term")
    consts = sensor_constants(site)
    m = site.model
    z = path[:-1]
    cos_h, sin_h = headings(consts, site.mission.step_times[:-1])
    out = np.zeros((len(site.sensors), len(z), 2))
    scale = m.peak_detection / (1.0 + m.sigma)
    for j in range(len(site.sensors)):
        r = z - positions[j]
        dist_sq = np.sum(r * r, axis=1)
        alpha = consts.alpha[j]
        D = 1.0 / (alpha * dist_sq + 1.0) + m.sigma
        grad_D = (-2.0 * alpha * r) / ((alpha * dist_sq + 1.0) ** 2)[:, None]
        if consts.directional[j]:
            norm = np.sqrt(dist_sq + TINY_DISTANCE_SQ)
            h = np.stack([cos_h[j], sin_h[j]], axis=1)
            r_hat = r / norm[:, None]
            cos_gamma = np.sum(r_hat * h, axis=1)
            c = consts.sharpness[j]
            Psi = sigmoid(c * (cos_gamma - consts.cos_half_fov[j]))
            grad_Psi = (c * Psi * (1.0 - Psi) / norm)[:, None] * (h - np.sum(h * r_hat, axis=1)[:, None] * r_hat)
        else:
            Psi = np.ones_like(D)
            grad_Psi = np.zeros_like(grad_D)
        K = scale * D * Psi
        out[j] = scale * (Psi[:, None] * grad_D + D[:, None] * grad_Psi) / (1.0 - K)[:, None]
    return out


def attacker_gradient(path: np.ndarray, positions: np.ndarray, site: Site) -> np.ndarray:
    """grad of J with respect to the waypoints z_0..z_N: array (N+1, 2); z_N carries no hazard."""
    terms = _pointwise_terms(path, positions, site).sum(axis=0)
    return np.vstack([terms, np.zeros((1, 2))])


def defender_gradient(path: np.ndarray, positions: np.ndarray, site: Site) -> np.ndarray:
    """grad of J with respect to the sensor positions x_j: array (M, 2) (= -sum_k of the z terms)."""
    return -_pointwise_terms(path, positions, site).sum(axis=1)


def boundary_residual_gradient(x: np.ndarray, A: np.ndarray, b: np.ndarray, eps: float) -> np.ndarray:
    """Paper's grad R(x) = -sum_k A_k exp((A_k x - b_k)/eps) / sum_k exp((A_k x - b_k)/eps)."""
    g = (A @ x - b) / eps
    w = np.exp(g - g.max())
    return -(w @ A) / w.sum()
