"""Every sensor's step hazard with its gradient and 2x2 Hessian in closed form, compiled with numba.

J = sum_k sum_j h_j(z_k, x_j) separates twice: each step's terms see one waypoint z_k, each
sensor's terms one mount x_j. So the attacker's Hessian is one 2x2 block per waypoint and the
defender's one 2x2 block per sensor, and both come from the same per-term derivatives. With
occlusion on, CasADi's automatic Hessian of the sight-line term costs many times J itself (docs/model.md);
here J, both gradients and one Hessian come from one compiled loop over the (sensor, point) pairs, where a
pair's sight-line terms are a few dozen numbers in registers rather than numpy arrays over all pairs.

Working in log K (model.py: K = c0 D Psi V with c0 = p0 / (1 + sigma)):
    l = ln D + ln Psi + sum_b ln(1 - blocked_b)          h = -ln(1 - K)
    grad h = K / (1 - K) grad l                          hess h = K / (1 - K) hess l + K / (1 - K)^2 grad l grad l^T
Distance and bearing depend on d = z - x, so their x-derivatives are the z-derivatives with the
sign of the gradient flipped. The sight-line samples p_i = (1 - f_i) x + f_i z move with
coefficient c_i = f_i in z and 1 - f_i in x. With face weights w_ik = softmax_k(g_ik / eps),
a_i = sum_k w_ik A_k, Q_i = sum_k w_ik A_k A_k^T, the per-sample smooth max L_i = smooth_max_k g_ik,
the sample weights u_i = softmax_i(-L_i / eps) and deepest = smooth_max_i(-L_i):
    grad deepest = -sum_i u_i c_i a_i =: q
    hess deepest = (-sum_i u_i c_i^2 Q_i + 2 sum_i u_i c_i^2 a_i a_i^T - q q^T) / eps
    grad ln(1 - blocked) = -s blocked q
    hess ln(1 - blocked) = -s blocked hess deepest - s^2 blocked (1 - blocked) q q^T
The sight-line terms are sight_lines.py's: a building's terms are left out where it blocks less than 2^-60
of the line (1 - blocked is then exactly 1, and its derivatives carry the factor blocked), and a pair whose
K is 0 without them (Psi underflows outside a narrow field of view) skips its sight line: its terms are 0.
Checked against CasADi's automatic derivatives of model.py in test/test_hazard_jets.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .model import TINY_DISTANCE_SQ, SensorConstants
from .sight_lines import GX_X, GX_Y, GZ_X, GZ_Y, H_XX, H_XY, H_YY, Faces, compiled, visibility_jets
from .site import Site

POINTS, SENSORS = "points", "sensors"  # what the derivatives are taken in

@dataclass
class HazardJets:
    """Hazard of each sensor at each point, and the sums of its derivatives in the points or the sensors."""

    value: np.ndarray  # (M, n) h_j(z_k) [-]
    grad_points: np.ndarray  # (n, 2) sum over sensors of dh/dz_k [1/m]
    grad_sensors: np.ndarray  # (M, 2) sum over points of dh/dx_j [1/m]
    hess: np.ndarray  # (n, 2, 2) sums over sensors, or (M, 2, 2) over points, as `wrt` asked [1/m^2]


@compiled
def add_distance_terms(jet: np.ndarray, gx: float, gy: float, hxx: float, hxy: float, hyy: float) -> None:
    """Add the z-derivatives of a term of d = z - x: its x-gradient is the z-gradient negated, its Hessian the same."""
    jet[GZ_X] += gx
    jet[GZ_Y] += gy
    jet[GX_X] -= gx
    jet[GX_Y] -= gy
    jet[H_XX] += hxx
    jet[H_XY] += hxy
    jet[H_YY] += hyy


@compiled
def decay_jets(dx: float, dy: float, r2: float, alpha: float, sigma: float, jet: np.ndarray) -> float:
    """D = 1 / (alpha r^2 + 1) + sigma; the derivatives of ln D go into the jet."""
    q = 1.0 / (alpha * r2 + 1.0)
    decay = q + sigma
    slope = -2.0 * alpha * q * q  # grad D = slope d
    curve = 8.0 * alpha * alpha * q ** 3  # hess D = curve d d^T + slope I
    gx, gy = slope * dx / decay, slope * dy / decay
    add_distance_terms(jet, gx, gy, (curve * dx * dx + slope) / decay - gx * gx, curve * dx * dy / decay - gx * gy,
                       (curve * dy * dy + slope) / decay - gy * gy)
    return decay


@compiled
def fov_jets(dx: float, dy: float, r2: float, hx: float, hy: float, sharpness: float, cos_half_fov: float,
             jet: np.ndarray) -> float:
    """Psi, the sigmoid field of view about the heading (hx, hy); the derivatives of ln Psi go into the jet."""
    rho = math.sqrt(r2 + TINY_DISTANCE_SQ)
    along = dx * hx + dy * hy
    r3 = rho ** -3
    r5 = 3.0 * along * rho ** -5
    cx, cy = hx / rho - along * r3 * dx, hy / rho - along * r3 * dy  # grad cos(gamma)
    cxx = -2.0 * r3 * hx * dx - along * r3 + r5 * dx * dx
    cxy = -r3 * (hx * dy + hy * dx) + r5 * dx * dy
    cyy = -2.0 * r3 * hy * dy - along * r3 + r5 * dy * dy
    fov = 0.5 * (1.0 + math.tanh(0.5 * sharpness * (along / rho - cos_half_fov)))
    first = (1.0 - fov) * sharpness
    second = fov * first * sharpness
    add_distance_terms(jet, first * cx, first * cy, first * cxx - second * cx * cx, first * cxy - second * cx * cy,
                       first * cyy - second * cy * cy)
    return fov


@compiled
def pair_sums(points: np.ndarray, cos_h: np.ndarray, sin_h: np.ndarray, sensors: tuple, model: tuple,
              faces: tuple, occlusion: tuple, wrt_points: bool, value: np.ndarray, grad_points: np.ndarray,
              grad_sensors: np.ndarray, hess: np.ndarray) -> None:
    """h_j(z_k) of every pair into value, its gradients summed into grad_points and grad_sensors, its Hessian in z
    or x summed over sensors or points into hess (rows xx, xy, yy)."""
    positions, alpha, sharpness, cos_half_fov, directional = sensors
    scale, sigma, occluded = model
    terms = np.empty((len(occlusion[0]), 6))  # one building's sample terms on one line
    jet = np.empty(7)
    for j in range(len(positions)):
        for k in range(len(points)):
            jet[:] = 0.0
            dx, dy = points[k, 0] - positions[j, 0], points[k, 1] - positions[j, 1]
            r2 = dx * dx + dy * dy
            detect = scale * decay_jets(dx, dy, r2, alpha[j], sigma, jet)
            if directional[j]:
                detect *= fov_jets(dx, dy, r2, cos_h[j, k], sin_h[j, k], sharpness[j], cos_half_fov[j], jet)
            if occluded and detect > 0.0:  # outside a narrow field of view Psi underflows to 0, and so does K
                detect *= visibility_jets(positions[j, 0], positions[j, 1], dx, dy, faces, occlusion, wrt_points,
                                          terms, jet)
            odds = detect / (1.0 - detect)  # h = -ln(1 - K): grad h = odds grad ln K
            value[j, k] = -math.log1p(-detect)
            grad_points[k, 0] += odds * jet[GZ_X]
            grad_points[k, 1] += odds * jet[GZ_Y]
            grad_sensors[j, 0] += odds * jet[GX_X]
            grad_sensors[j, 1] += odds * jet[GX_Y]
            gx, gy = (jet[GZ_X], jet[GZ_Y]) if wrt_points else (jet[GX_X], jet[GX_Y])
            row, outer = (k if wrt_points else j), odds / (1.0 - detect)
            hess[row, 0] += odds * jet[H_XX] + outer * gx * gx
            hess[row, 1] += odds * jet[H_XY] + outer * gx * gy
            hess[row, 2] += odds * jet[H_YY] + outer * gy * gy


def hazard_jets(points: np.ndarray, cos_h: np.ndarray, sin_h: np.ndarray, positions: np.ndarray,
                consts: SensorConstants, site: Site, faces: Faces | None = None, wrt: str = POINTS) -> HazardJets:
    """h_j at points (n, 2) with the sensors' headings (M, n) there, both gradients, the Hessian in `wrt`."""
    model = site.model
    faces = faces if faces is not None else Faces.of(site.buildings, model)
    n, m = len(points), len(positions)
    value, grad_points, grad_sensors = np.zeros((m, n)), np.zeros((n, 2)), np.zeros((m, 2))
    hess = np.zeros((n if wrt == POINTS else m, 3))
    as_floats = np.ascontiguousarray
    pair_sums(as_floats(points, dtype=float), as_floats(cos_h, dtype=float), as_floats(sin_h, dtype=float),
              (as_floats(positions, dtype=float), consts.alpha.astype(float), consts.sharpness.astype(float),
               consts.cos_half_fov.astype(float), consts.directional.astype(np.bool_)),
              (model.peak_detection / (1.0 + model.sigma), float(model.sigma), bool(model.occlusion and faces.size)),
              faces.arrays, faces.occlusion, wrt == POINTS, value, grad_points, grad_sensors, hess)
    return HazardJets(value, grad_points, grad_sensors, as_matrices(hess.T))


def as_matrices(hess: np.ndarray) -> np.ndarray:
    """(3, n) as (xx, xy, yy) to (n, 2, 2)."""
    return np.stack([np.stack([hess[0], hess[1]], axis=-1), np.stack([hess[1], hess[2]], axis=-1)], axis=-2)
