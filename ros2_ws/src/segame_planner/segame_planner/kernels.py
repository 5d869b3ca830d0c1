"""The solver's hot loops compiled with numba: the line-of-sight factor V of model.py and the hazard jets.

model.py writes the model once for numpy and CasADi; here the same terms are evaluated one sight line and
one (sensor, point) pair at a time: V on numpy arrays (`visibility`, for model.py's numpy evaluations) and
J with both gradients and one Hessian (`pair_sums`, for hazard_jets.py, whose docstring has the formulas).
They live in one module because numba's cache of a compiled function is renewed only when its own file
changes: a kernel here calling a compiled function of another file would keep a stale copy of it.

Per sample p_i = x + f_i d of a line x -> x + d past a building with faces A_k p <= b_k:
    g_ik = A_k p_i - b_k,  -L_i = -smooth_max_k g_ik,  deepest = smooth_max_i(-L_i),
    blocked = sigmoid(s (deepest - margin))
Terms below 2^-60 of the largest beside them are left out, as blocked < 2^-60 leaves 1 - blocked exact:
whole buildings beyond their blocking reach (blocking_reach), then, from each sample's top face, whole
buildings, samples and faces whose bound is below it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from .site import Building, ModelParams

NEGLIGIBLE_LOG_BLOCKED = -60.0 * math.log(2.0)  # ln 2^-60: a blocked fraction below it leaves 1 - blocked exact

# A pair's jet, the derivatives of ln K it gathers: z-gradient, x-gradient, Hessian in z or x as `wrt` asks.
GZ_X, GZ_Y, GX_X, GX_Y, H_XX, H_XY, H_YY = range(7)

compiled = numba.njit(cache=True, nogil=True)  # cached beside the module; nogil: the planner solves off the executor


def blocking_reach(b: Building, model: ModelParams) -> tuple[np.ndarray, float]:
    """The centre c of b's enclosing circle and a distance beyond which a sight line's blocked fraction is
    below 2^-60 (1 - blocked rounds to 1): if the line passes at D >= reach from c, every sample lies D - R
    outside the circle of radius R, so max_k g_k >= kappa (D - R) with kappa = b.sharpest_vertex; then
    deepest <= -kappa (D - R) + eps ln S and blocked <= exp(s (deepest - m))."""
    c, radius = b.enclosing_circle
    slack = (model.boundary_epsilon * math.log(model.occlusion_samples) - model.occlusion_margin
             - NEGLIGIBLE_LOG_BLOCKED / model.occlusion_sharpness)
    return c, radius + max(slack, 0.0) / max(b.sharpest_vertex, 1e-12)


@compiled
def passes_within(sx: float, sy: float, dx: float, dy: float, cx: float, cy: float, reach: float) -> bool:
    """Whether the segment (sx, sy) -> (sx + dx, sy + dy) passes within `reach` [m] of (cx, cy)."""
    length_sq = max(dx * dx + dy * dy, 1e-300)
    t = min(max(((cx - sx) * dx + (cy - sy) * dy) / length_sq, 0.0), 1.0)  # the nearest point
    return math.hypot(sx + t * dx - cx, sy + t * dy - cy) < reach


_RECENT_FACES: dict[tuple[int, int], tuple] = {}  # Faces.of's last few: (buildings, model, faces)


@dataclass(frozen=True)
class Faces:
    """Every building's faces in flat arrays: building b's are rows start[b]:start[b + 1] of normals (F, 2) [-] and
    offsets (F,) [m]; centres (B, 2) [m] and reach (B,) [m] are each building's blocking reach; `occlusion` holds
    the sample fractions f_i (S,) and eps [m], s [1/m] and the margin [m] of the model."""

    normals: np.ndarray
    offsets: np.ndarray
    start: np.ndarray
    centres: np.ndarray
    reach: np.ndarray
    occlusion: tuple

    @classmethod
    def of(cls, buildings: tuple[Building, ...], model: ModelParams) -> Faces:
        """The faces of these buildings under this model, kept for the last few pairs (by identity: both are
        frozen), since model.py's numpy evaluations ask for the same pair once per sensor."""
        key = (id(buildings), id(model))
        kept = _RECENT_FACES.get(key)
        if kept is not None and kept[0] is buildings and kept[1] is model:
            return kept[2]
        faces = cls._build(buildings, model)
        if len(_RECENT_FACES) >= 16:
            _RECENT_FACES.pop(next(iter(_RECENT_FACES)))
        _RECENT_FACES[key] = (buildings, model, faces)  # holding both keeps their ids from being reused
        return faces

    @classmethod
    def _build(cls, buildings: tuple[Building, ...], model: ModelParams) -> Faces:
        reaches = [blocking_reach(b, model) for b in buildings]
        samples = model.occlusion_samples
        return cls(normals=np.array([n for b in buildings for n in b.A], dtype=float).reshape(-1, 2),
                   offsets=np.array([v for b in buildings for v in b.b], dtype=float),
                   start=np.concatenate([[0], np.cumsum([len(b.b) for b in buildings])]).astype(np.int64),
                   centres=np.array([c for c, _ in reaches], dtype=float).reshape(-1, 2),
                   reach=np.array([r for _, r in reaches], dtype=float),
                   occlusion=((np.arange(samples) + 1.0) / (samples + 1.0), float(model.boundary_epsilon),
                              float(model.occlusion_sharpness), float(model.occlusion_margin)))

    @property
    def size(self) -> int:
        """Faces of all buildings."""
        return len(self.offsets)

    @property
    def arrays(self) -> tuple:
        """The face arrays as compiled code takes them."""
        return self.normals, self.offsets, self.start, self.centres, self.reach


@compiled
def sample_terms(sx: float, sy: float, dx: float, dy: float, normals: np.ndarray, offsets: np.ndarray,
                 occlusion: tuple, out: np.ndarray) -> bool:
    """Per sample p_i of one sight line past one building's faces: out[i] = (-L_i, a_i, Q_i) with the face weights
    w_ik = softmax_k(g_ik / eps), a_i = sum_k w_ik A_k and Q_i = sum_k w_ik A_k A_k^T (xx, xy, yy); -L_i = -inf for
    a sample whose weight in deepest is below 2^-60. False where the building blocks less than 2^-60 of the line.

    The top face of each sample bounds -L_i within eps ln F below -max_k g_ik, so it bounds deepest and each
    sample's weight before any exponential is taken.
    """
    fractions, eps, sharpness, margin = occlusion
    inverse_eps = 1.0 / eps
    deepest_top = -np.inf
    for i in range(len(fractions)):
        px, py = sx + fractions[i] * dx, sy + fractions[i] * dy
        top = -np.inf
        for m in range(len(offsets)):
            top = max(top, normals[m, 0] * px + normals[m, 1] * py - offsets[m])
        out[i, 0] = -top
        deepest_top = max(deepest_top, -top)
    if sharpness * (deepest_top + eps * math.log(len(fractions)) - margin) < NEGLIGIBLE_LOG_BLOCKED:
        return False
    cutoff = deepest_top - eps * math.log(len(offsets)) + eps * NEGLIGIBLE_LOG_BLOCKED  # u_i < 2^-60 below it
    for i in range(len(fractions)):
        top = -out[i, 0]
        if -top < cutoff:
            out[i, 0] = -np.inf
            continue
        px, py = sx + fractions[i] * dx, sy + fractions[i] * dy
        total = ax = ay = qxx = qxy = qyy = 0.0
        for m in range(len(offsets)):
            nx, ny = normals[m, 0], normals[m, 1]
            exponent = (nx * px + ny * py - offsets[m] - top) * inverse_eps  # 0 for the top face, as in its max
            if exponent >= NEGLIGIBLE_LOG_BLOCKED:
                w = math.exp(exponent) if exponent < 0.0 else 1.0
                total += w
                ax, ay = ax + w * nx, ay + w * ny
                qxx, qxy, qyy = qxx + w * nx * nx, qxy + w * nx * ny, qyy + w * ny * ny
        out[i, 0] = -(top + eps * math.log(total))
        scale = 1.0 / total
        out[i, 1], out[i, 2] = ax * scale, ay * scale
        out[i, 3], out[i, 4], out[i, 5] = qxx * scale, qxy * scale, qyy * scale
    return True


@compiled
def clear_jets(terms: np.ndarray, occlusion: tuple, wrt_points: bool, jet: np.ndarray, derivatives: bool) -> float:
    """1 - blocked of one building from its sample_terms; with `derivatives`, those of ln(1 - blocked) go into the
    jet: in z (c_i = f_i) or x (c_i = 1 - f_i) for the Hessian as wrt_points says (hazard_jets.py's docstring)."""
    fractions, eps, sharpness, margin = occlusion
    peak = -np.inf
    for i in range(len(fractions)):
        peak = max(peak, terms[i, 0])
    sum_u = 0.0
    for i in range(len(fractions)):  # terms[i, 0] becomes u_i before normalising (0 where left out)
        terms[i, 0] = math.exp((terms[i, 0] - peak) / eps) if terms[i, 0] > -np.inf else 0.0
        sum_u += terms[i, 0]
    blocked = 0.5 * (1.0 + math.tanh(0.5 * sharpness * (peak + eps * math.log(sum_u) - margin)))
    if not derivatives:
        return 1.0 - blocked
    px = py = mx = my = hxx = hxy = hyy = 0.0  # sum u f a, sum u a, sum u c^2 (2 a a^T - Q)
    for i in range(len(fractions)):
        if terms[i, 0] == 0.0:
            continue
        u, f = terms[i, 0] / sum_u, fractions[i]
        ax, ay = terms[i, 1], terms[i, 2]
        px, py, mx, my = px + u * f * ax, py + u * f * ay, mx + u * ax, my + u * ay
        w = u * (f if wrt_points else 1.0 - f) ** 2
        hxx += w * (2.0 * ax * ax - terms[i, 3])
        hxy += w * (2.0 * ax * ay - terms[i, 4])
        hyy += w * (2.0 * ay * ay - terms[i, 5])
    qx, qy = (-px, -py) if wrt_points else (px - mx, py - my)  # grad deepest
    first, second = sharpness * blocked, sharpness * sharpness * blocked * (1.0 - blocked)
    jet[GZ_X] += first * px
    jet[GZ_Y] += first * py
    jet[GX_X] -= first * (px - mx)
    jet[GX_Y] -= first * (py - my)
    jet[H_XX] -= first * (hxx - qx * qx) / eps + second * qx * qx
    jet[H_XY] -= first * (hxy - qx * qy) / eps + second * qx * qy
    jet[H_YY] -= first * (hyy - qy * qy) / eps + second * qy * qy
    return 1.0 - blocked


@compiled
def visibility_jets(sx: float, sy: float, dx: float, dy: float, faces: tuple, occlusion: tuple, wrt_points: bool,
                    terms: np.ndarray, jet: np.ndarray, derivatives: bool = True) -> float:
    """V = prod_b (1 - blocked_b) of the sight line x -> x + d; with `derivatives`, those of ln V go into the jet.
    `terms` is scratch of (S, 6)."""
    normals, offsets, start, centres, reach = faces
    visibility = 1.0
    for b in range(len(reach)):
        if not passes_within(sx, sy, dx, dy, centres[b, 0], centres[b, 1], reach[b]):
            continue
        lo, hi = start[b], start[b + 1]
        if sample_terms(sx, sy, dx, dy, normals[lo:hi], offsets[lo:hi], occlusion, terms):
            visibility *= clear_jets(terms, occlusion, wrt_points, jet, derivatives)
    return visibility


@compiled
def line_visibilities(sx: np.ndarray, sy: np.ndarray, zx: np.ndarray, zy: np.ndarray, faces: tuple,
                      occlusion: tuple, out: np.ndarray) -> None:
    """V of each sight line (sx, sy) -> (zx, zy) of flat arrays into out."""
    terms = np.empty((len(occlusion[0]), 6))
    unused = np.empty(7)
    for i in range(len(out)):
        out[i] = visibility_jets(sx[i], sy[i], zx[i] - sx[i], zy[i] - sy[i], faces, occlusion, True, terms, unused,
                                 False)


def visibility(sx, sy, zx, zy, faces: Faces) -> np.ndarray:
    """V of the sight lines sensor (sx, sy) -> target (zx, zy) [m], numpy arrays of any broadcastable shapes."""
    sx, sy, zx, zy = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (sx, sy, zx, zy)))
    out = np.empty(sx.size)
    line_visibilities(*(np.ascontiguousarray(v).ravel() for v in (sx, sy, zx, zy)), faces.arrays, faces.occlusion,
                      out)
    return out.reshape(sx.shape)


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
             tiny_sq: float, jet: np.ndarray) -> float:
    """Psi, the sigmoid field of view about the heading (hx, hy); the derivatives of ln Psi go into the jet."""
    rho = math.sqrt(r2 + tiny_sq)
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
    scale, sigma, tiny_sq, occluded = model
    terms = np.empty((len(occlusion[0]), 6))  # one building's sample terms on one line
    jet = np.empty(7)
    for j in range(len(positions)):
        for k in range(len(points)):
            jet[:] = 0.0
            dx, dy = points[k, 0] - positions[j, 0], points[k, 1] - positions[j, 1]
            r2 = dx * dx + dy * dy
            detect = scale * decay_jets(dx, dy, r2, alpha[j], sigma, jet)
            if directional[j]:
                detect *= fov_jets(dx, dy, r2, cos_h[j, k], sin_h[j, k], sharpness[j], cos_half_fov[j], tiny_sq,
                                   jet)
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
