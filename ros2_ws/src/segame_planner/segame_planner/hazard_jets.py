"""Every sensor's step hazard with its gradient and 2x2 Hessian in closed form, numpy-vectorised.

J = sum_k sum_j h_j(z_k, x_j) separates twice: each step's terms see one waypoint z_k, each
sensor's terms one mount x_j. So the attacker's Hessian is one 2x2 block per waypoint and the
defender's one 2x2 block per sensor, and both come from the same per-term derivatives. With
occlusion on, CasADi's automatic Hessian of the sight-line term cost 21 ms against 2.4 ms for J on
the case study; here J, both gradients and one Hessian take about 3 ms (docs/model.md).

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
A building's terms are taken only on the sight lines that pass within its blocking reach
(model.blocking_reach): on the others 1 - blocked is exactly 1, and its derivatives carry the factor
blocked < 2^-60. Checked against CasADi's automatic derivatives of model.py in test/test_hazard_jets.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import TINY_DISTANCE_SQ, SensorConstants, blocking_reach, passes_within
from .site import Site

CHUNK_ELEMENTS = 1 << 21  # sight-line terms per chunk of points: 16 MiB per array of them


POINTS, SENSORS = "points", "sensors"  # what the derivatives are taken in


@dataclass
class HazardJets:
    """Hazard of each sensor at each point, and the sums of its derivatives in the points or the sensors."""

    value: np.ndarray  # (M, n) h_j(z_k) [-]
    grad_points: np.ndarray  # (n, 2) sum over sensors of dh/dz_k [1/m]
    grad_sensors: np.ndarray  # (M, 2) sum over points of dh/dx_j [1/m]
    hess: np.ndarray  # (n, 2, 2) sums over sensors, or (M, 2, 2) over points, as `wrt` asked [1/m^2]


@dataclass(frozen=True)
class BuildingFaces:
    """One building's faces: normals (F, 2), offsets (F,), the rows (n_x, n_y, n_x n_x, n_x n_y, n_y n_y) (5, F)
    that weight a_i and Q_i, and its blocking reach (model.blocking_reach: centre (2,) [m], reach [m])."""

    normals: np.ndarray
    offsets: np.ndarray
    moments: np.ndarray
    centre: np.ndarray
    reach: float


@dataclass(frozen=True)
class Faces:
    """Every building's faces, for the sight-line terms."""

    buildings: tuple[BuildingFaces, ...]

    @classmethod
    def of(cls, site: Site) -> Faces:
        out = []
        for b in site.buildings:
            normals = np.asarray(b.A, dtype=float)
            nx, ny = normals[:, 0], normals[:, 1]
            centre, reach = blocking_reach(b, site.model)
            moments = np.stack([nx, ny, nx * nx, nx * ny, ny * ny])
            out.append(BuildingFaces(normals, np.asarray(b.b, dtype=float), moments, centre, reach))
        return cls(tuple(out))

    @property
    def size(self) -> int:
        """Faces of all buildings."""
        return sum(len(b.offsets) for b in self.buildings)


def sym_outer(u: np.ndarray, v: np.ndarray | None = None) -> np.ndarray:
    """The symmetric part of u v^T as (xx, xy, yy) for 2-vectors stored as (x, y) on the first axis."""
    v = u if v is None else v
    return np.stack([u[0] * v[0], 0.5 * (u[0] * v[1] + u[1] * v[0]), u[1] * v[1]])


IDENTITY = np.array([1.0, 0.0, 1.0])  # the 2x2 identity as (xx, xy, yy)


Jets = tuple[np.ndarray, np.ndarray, np.ndarray]  # a factor, and the gradient and Hessian of its logarithm


def log_decay_jets(d: np.ndarray, r2: np.ndarray, alpha: np.ndarray, sigma: float) -> Jets:
    """D = 1 / (alpha r^2 + 1) + sigma, and z-gradient (2, M, n) and z-Hessian (3, M, n) of ln D; d = z - x."""
    a = alpha[:, None]
    q = 1.0 / (a * r2 + 1.0)
    decay = q + sigma
    grad = (-2.0 * a * q * q) * d
    hess = (8.0 * a * a * q ** 3) * sym_outer(d) - (2.0 * a * q * q) * IDENTITY[:, None, None]
    return decay, grad / decay, hess / decay - sym_outer(grad) / (decay * decay)


def log_fov_jets(d: np.ndarray, r2: np.ndarray, heading: np.ndarray, consts: SensorConstants) -> Jets:
    """Psi (sigmoid field of view, 1 for omni sensors), and z-gradient and z-Hessian of ln Psi."""
    rho = np.sqrt(r2 + TINY_DISTANCE_SQ)
    along = np.sum(d * heading, axis=0)
    cos_gamma = along / rho
    r3 = rho ** -3
    grad_cos = heading / rho - (along * r3) * d
    hess_cos = (-2.0 * r3) * sym_outer(heading, d) - (along * r3) * IDENTITY[:, None, None] + (
        3.0 * along * rho ** -5) * sym_outer(d)
    c = consts.sharpness[:, None]
    fov = 0.5 * (1.0 + np.tanh(0.5 * c * (cos_gamma - consts.cos_half_fov[:, None])))
    miss = 1.0 - fov
    grad = (miss * c) * grad_cos
    hess = (miss * c) * hess_cos - (fov * miss * c * c) * sym_outer(grad_cos)
    omni = ~consts.directional
    fov[omni], grad[:, omni], hess[:, omni] = 1.0, 0.0, 0.0
    return fov, grad, hess


def face_terms(x: np.ndarray, d: np.ndarray, fractions: np.ndarray, faces: BuildingFaces,
               eps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per sample p_i = x + f_i d of K sight lines (x, d: (2, K)) past one building: -L_i (S, K), and a_i (2, S, K)
    and Q_i (3, S, K) of the module docstring.

    g is laid out (face, sample, line): the max and the sum over faces run across contiguous blocks, and
    the face-weighted moments of all samples are one matrix product.
    """
    at_sensor = faces.normals @ x - faces.offsets[:, None]  # (F, K)
    along = faces.normals @ d  # (F, K)
    g = at_sensor[:, None] + fractions[None, :, None] * along[:, None]  # (F, S, K)
    top = g.max(axis=0)
    g -= top
    g *= 1.0 / eps
    weights = np.exp(g, out=g)
    total = weights.sum(axis=0)  # (S, K)
    moments = (faces.moments @ weights.reshape(len(faces.offsets), -1)).reshape(5, *total.shape) / total
    return -(top + eps * np.log(total)), moments[:2], moments[2:]


def near_lines(x: np.ndarray, d: np.ndarray, faces: BuildingFaces) -> tuple[np.ndarray, np.ndarray]:
    """(sensor, point) indices of the sight lines x_j -> x_j + d_jk that pass within the building's reach:
    on the others its blocked fraction is below 2^-60 and 1 - blocked is exactly 1."""
    return np.nonzero(passes_within(x[:, 0:1], x[:, 1:2], d[0], d[1], faces.centre, faces.reach))


def visibility_jets(x: np.ndarray, d: np.ndarray, faces: Faces, site: Site,
                    wrt: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """V = prod_b (1 - blocked_b), the gradients of ln V in z and in x (2, M, n), its Hessian in `wrt` (3, M, n)
    (module docstring). Each building's terms are taken on the lines within its reach only (near_lines).

    Per building, arrays are laid out (component, sample, line): sums over samples run over axis 1.
    """
    model = site.model
    eps, s = model.boundary_epsilon, model.occlusion_sharpness
    f = (np.arange(model.occlusion_samples) + 1.0) / (model.occlusion_samples + 1.0)  # (S,)
    shape = d.shape[1:]
    lines = d.reshape(2, -1)
    visibility, g_points, g_sensors, hess = (np.ones(lines.shape[1]), np.zeros(lines.shape), np.zeros(lines.shape),
                                             np.zeros((3, lines.shape[1])))
    c = (f if wrt == POINTS else 1.0 - f)[:, None]
    for building in faces.buildings:
        j, k = near_lines(x, d, building)
        if not len(j):
            continue
        line = j * shape[1] + k
        inside, a, spread = face_terms(x[j].T, lines[:, line], f, building, eps)
        peak = inside.max(axis=0)
        u = np.exp((inside - peak) / eps)
        sum_u = u.sum(axis=0)
        u /= sum_u
        blocked = 0.5 * (1.0 + np.tanh(0.5 * s * (peak + eps * np.log(sum_u) - model.occlusion_margin)))  # (K,)
        pulled = np.sum((u * f[:, None]) * a, axis=1)  # sum_i u_i f_i a_i (2, K)
        q_points, q_sensors = -pulled, pulled - np.sum(u * a, axis=1)  # grad deepest: c_i = f_i, 1 - f_i
        q = q_points if wrt == POINTS else q_sensors
        hess_deep = (np.sum((u * c * c) * (2.0 * sym_outer(a) - spread), axis=1) - sym_outer(q)) / eps
        visibility[line] *= 1.0 - blocked
        g_points[:, line] -= (s * blocked) * q_points
        g_sensors[:, line] -= (s * blocked) * q_sensors
        hess[:, line] -= (s * blocked) * hess_deep + (s * s * blocked * (1.0 - blocked)) * sym_outer(q)
    return (visibility.reshape(shape), g_points.reshape(2, *shape), g_sensors.reshape(2, *shape),
            hess.reshape(3, *shape))


def as_matrices(hess: np.ndarray) -> np.ndarray:
    """(3, n) as (xx, xy, yy) to (n, 2, 2)."""
    return np.stack([np.stack([hess[0], hess[1]], axis=-1), np.stack([hess[1], hess[2]], axis=-1)], axis=-2)


def hazard_jets(points: np.ndarray, cos_h: np.ndarray, sin_h: np.ndarray, positions: np.ndarray,
                consts: SensorConstants, site: Site, faces: Faces | None = None, wrt: str = POINTS) -> HazardJets:
    """h_j at points (n, 2) with the sensors' headings (M, n) there, both gradients, the Hessian in `wrt`.

    Points are taken in chunks of at most CHUNK_ELEMENTS sight-line terms (buildings x faces x samples
    x sensors x points), so memory stays bounded on a large site.
    """
    faces = faces if faces is not None or not site.buildings else Faces.of(site)
    occluded = site.model.occlusion and faces is not None
    per_point = len(positions) * (faces.size * site.model.occlusion_samples if occluded else 1)
    step = max(1, CHUNK_ELEMENTS // per_point)
    parts = [chunk_jets(points[i:i + step], cos_h[:, i:i + step], sin_h[:, i:i + step], positions, consts, site,
                        faces, wrt) for i in range(0, len(points), step)]
    value = np.concatenate([p.value for p in parts], axis=1)
    grad_points = np.concatenate([p.grad_points for p in parts])
    grad_sensors = np.sum([p.grad_sensors for p in parts], axis=0)
    hess = np.concatenate([p.hess for p in parts]) if wrt == POINTS else np.sum([p.hess for p in parts], axis=0)
    return HazardJets(value, grad_points, grad_sensors, hess)


def chunk_jets(points: np.ndarray, cos_h: np.ndarray, sin_h: np.ndarray, positions: np.ndarray,
               consts: SensorConstants, site: Site, faces: Faces | None, wrt: str) -> HazardJets:
    """hazard_jets on one chunk of points."""
    model = site.model
    d = points.T[:, None, :] - positions.T[:, :, None]  # (2, M, n)
    r2 = np.sum(d * d, axis=0)
    decay, grad, hess = log_decay_jets(d, r2, consts.alpha, model.sigma)
    fov, g_fov, h_fov = log_fov_jets(d, r2, np.stack([cos_h, sin_h]), consts)
    k = (model.peak_detection / (1.0 + model.sigma)) * decay * fov
    grad_points, hess = grad + g_fov, hess + h_fov
    grad_sensors = -grad_points  # d = z - x
    if model.occlusion and site.buildings:
        visibility, g_points, g_sensors, h_v = visibility_jets(positions, d, faces, site, wrt)
        k, hess = k * visibility, hess + h_v
        grad_points, grad_sensors = grad_points + g_points, grad_sensors + g_sensors
    odds = k / (1.0 - k)
    grad, axis = (grad_points, 1) if wrt == POINTS else (grad_sensors, 2)  # the Hessian sums over sensors or points
    total_hess = np.sum(odds * hess + (odds / (1.0 - k)) * sym_outer(grad), axis=axis)
    return HazardJets(-np.log1p(-k), np.sum(odds * grad_points, axis=1).T, np.sum(odds * grad_sensors, axis=2).T,
                      as_matrices(total_hess))
