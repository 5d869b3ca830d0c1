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
The compiled loops are in kernels.py. There a building's terms are left out where it blocks less than 2^-60
of the line (1 - blocked is then exactly 1, and its derivatives carry the factor blocked), and a pair whose
K is 0 without them (Psi underflows outside a narrow field of view) skips its sight line: its terms are 0.
Checked against CasADi's automatic derivatives of model.py in test/test_hazard_jets.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kernels import Faces, pair_sums
from .model import TINY_DISTANCE_SQ, SensorConstants
from .site import Site

POINTS, SENSORS = "points", "sensors"  # what the derivatives are taken in

@dataclass
class HazardJets:
    """Hazard of each sensor at each point, and the sums of its derivatives in the points or the sensors."""

    value: np.ndarray  # (M, n) h_j(z_k) [-]
    grad_points: np.ndarray  # (n, 2) sum over sensors of dh/dz_k [1/m]
    grad_sensors: np.ndarray  # (M, 2) sum over points of dh/dx_j [1/m]
    rows: np.ndarray  # (n, 3) or (M, 3): the Hessian blocks' (xx, xy, yy), as the NLPs' callbacks pass them on [1/m^2]

    @property
    def hess(self) -> np.ndarray:
        """(n, 2, 2) sums over sensors, or (M, 2, 2) over points, as `wrt` asked [1/m^2]."""
        return as_matrices(self.rows.T)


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
              (model.peak_detection / (1.0 + model.sigma), float(model.sigma), TINY_DISTANCE_SQ,
               bool(model.occlusion and faces.size)),
              faces.arrays, faces.occlusion, wrt == POINTS, value, grad_points, grad_sensors, hess)
    return HazardJets(value, grad_points, grad_sensors, hess)


def as_matrices(hess: np.ndarray) -> np.ndarray:
    """(3, n) as (xx, xy, yy) to (n, 2, 2)."""
    return np.stack([np.stack([hess[0], hess[1]], axis=-1), np.stack([hess[1], hess[2]], axis=-1)], axis=-2)
