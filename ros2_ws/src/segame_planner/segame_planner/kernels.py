"""The solver's hot loops compiled with numba: the line-of-sight factor V of model.py and the hazard jets.

model.py writes the model once for numpy and CasADi; here the same terms are evaluated one sight line and
one (sensor, point) pair at a time: V on numpy arrays (`visibility`, for model.py's numpy evaluations) and
J with both gradients and one Hessian (`pair_sums`, for hazard_jets.py, whose docstring has the formulas).
They live in one module because numba's cache of a compiled function is renewed only when its own file
changes: a kernel here calling a compiled function of another file would keep a stale copy of it.

For a line x -> z past a building with faces A_k p <= b_k (model.penetration_depth has the derivation):
    c_k = b_k - A_k x,  q_k = b_k - A_k z,  a_k = c_k - q_k,  h_k = sqrt(a_k^2 + tau^2)
    pair k <= l:  w = h_l / (h_k + h_l) (1 for k = l),  T_kl = smooth_max(c_l + w (c_k - c_l), q_l + w (q_k - q_l))
    depth = smooth_min_kl T_kl,  blocked = sigmoid(s (depth - margin))
Terms below 2^-60 of the largest beside them are left out, as blocked < 2^-60 leaves 1 - blocked exact:
whole buildings beyond their blocking reach (blocking_reach), buildings with a pair bound that already puts
blocked below it (the search stops at the first), and pairs whose weight in the smooth min is below it; a
two-term smooth max whose terms lie SMOOTH_GAP tau apart is their max to rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from .site import Building, ModelParams

NEGLIGIBLE_LOG_BLOCKED = -60.0 * math.log(2.0)  # ln 2^-60: a blocked fraction below it leaves 1 - blocked exact
SMOOTH_GAP = 40.0  # a two-term smooth max whose terms are this many tau apart is their max: exp(-40) = 4e-18 [-]

# A pair's jet, the derivatives of ln K it gathers: z-gradient, x-gradient, Hessian in z or x as `wrt` asks.
GZ_X, GZ_Y, GX_X, GX_Y, H_XX, H_XY, H_YY = range(7)

compiled = numba.njit(cache=True, nogil=True)  # cached beside the module; nogil: the planner solves off the executor


def blocking_reach(b: Building, model: ModelParams) -> tuple[np.ndarray, float]:
    """The centre c of b's enclosing circle and a distance beyond which a sight line's blocked fraction is
    below 2^-60 (1 - blocked rounds to 1): if the line passes at D >= reach from c, every point of it lies D - R
    outside the circle of radius R, so max_k (A_k p - b_k) >= kappa (D - R) with kappa = b.sharpest_vertex, the
    exact depth is at most -kappa (D - R), the smoothed one at most tau (1 + ln 2) above it
    (model.penetration_depth), and blocked <= exp(s (depth - m))."""
    c, radius = b.enclosing_circle
    tau = model.occlusion_smoothing
    slack = tau * (1.0 + math.log(2.0)) - model.occlusion_margin - NEGLIGIBLE_LOG_BLOCKED / model.occlusion_sharpness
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
    the smoothing tau [m], s [1/m], the margin [m] of the model and the most faces of a building."""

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
        return cls(normals=np.array([n for b in buildings for n in b.A], dtype=float).reshape(-1, 2),
                   offsets=np.array([v for b in buildings for v in b.b], dtype=float),
                   start=np.concatenate([[0], np.cumsum([len(b.b) for b in buildings])]).astype(np.int64),
                   centres=np.array([c for c, _ in reaches], dtype=float).reshape(-1, 2),
                   reach=np.array([r for _, r in reaches], dtype=float),
                   occlusion=(float(model.occlusion_smoothing), float(model.occlusion_sharpness),
                              float(model.occlusion_margin), max([len(b.b) for b in buildings], default=1)))

    @property
    def size(self) -> int:
        """Faces of all buildings."""
        return len(self.offsets)

    @property
    def arrays(self) -> tuple:
        """The face arrays as compiled code takes them."""
        return self.normals, self.offsets, self.start, self.centres, self.reach


def pair_count(faces: int) -> int:
    """Pairs k <= l of a building's faces, each a bound of its depth."""
    return faces * (faces + 1) // 2


pair_count = compiled(pair_count)


@compiled
def smooth_max_pair(a: float, b: float, tau: float) -> float:
    """max(a, b) + tau ln(1 + exp(-|a - b| / tau)): model.smooth_max of two values. Past a gap of SMOOTH_GAP tau the
    added term is below 4e-18 tau, beneath the rounding of the max unless that is within 1e-2 tau of zero, and is
    left out (no exp and log1p for the pairs whose ends lie far apart, most of them)."""
    gap = abs(a - b) / tau
    top = max(a, b)
    return top if gap > SMOOTH_GAP else top + tau * math.log1p(math.exp(-gap))


@compiled
def depth_bounds(sx: float, sy: float, zx: float, zy: float, normals: np.ndarray, offsets: np.ndarray, tau: float,
                 ends: np.ndarray, bounds: np.ndarray, enough: float) -> float:
    """Each pair's bound T_kl of the depth into bounds (pairs k <= l in order), the ends' values (c, q, h) per face
    into ends; returns the least bound (the smoothed depth is below it). Returns early, with bounds unfinished, at
    the first bound below `enough`: the one-face bounds come first, and a line that misses the building by a wide
    margin has a face with both ends far outside it."""
    faces = len(offsets)
    least = np.inf
    i = 0
    for m in range(faces):
        ends[m, 0] = offsets[m] - normals[m, 0] * sx - normals[m, 1] * sy
        ends[m, 1] = offsets[m] - normals[m, 0] * zx - normals[m, 1] * zy
        ends[m, 2] = math.sqrt((ends[m, 0] - ends[m, 1]) ** 2 + tau * tau)
        bounds[i] = smooth_max_pair(ends[m, 0], ends[m, 1], tau)  # pair (m, m): index i of the order k <= l
        if bounds[i] < enough:
            return bounds[i]
        least = min(least, bounds[i])
        i += faces - m
    i = 0
    for k in range(faces):
        i += 1  # (k, k) is done
        for m in range(k + 1, faces):
            w = ends[m, 2] / (ends[k, 2] + ends[m, 2])
            bounds[i] = smooth_max_pair(ends[m, 0] + w * (ends[k, 0] - ends[m, 0]),
                                        ends[m, 1] + w * (ends[k, 1] - ends[m, 1]), tau)
            least = min(least, bounds[i])
            i += 1
    return least


@compiled
def pair_jet(k: int, m: int, normals: np.ndarray, ends: np.ndarray, tau: float, wrt_points: bool,
             out: np.ndarray) -> None:
    """The derivatives of one pair's bound T_km: out = (grad_z (2), grad_x (2), Hessian in z or x (xx, xy, yy)).

    T depends on the ends' distances y = (c_k, c_m, q_k, q_m); grad_x T = -(A_k dT/dc_k + A_m dT/dc_m),
    grad_z T = -(A_k dT/dq_k + A_m dT/dq_m), and the Hessian is sum A_i A_j^T d2T/dy_i dy_j over the c (x) or
    q (z) block, where the weight w = h_m / (h_k + h_m) moves with a_i = c_i - q_i (+1 in c, -1 in q)."""
    ck, cm, qk, qm = ends[k, 0], ends[m, 0], ends[k, 1], ends[m, 1]
    w = 1.0
    wk = wm = wkk = wkm = wmm = 0.0  # dw/da_k, dw/da_m and the second derivatives
    if m != k:
        hk, hm = ends[k, 2], ends[m, 2]
        total = hk + hm
        dk, dm = (ck - qk) / hk, (cm - qm) / hm  # dh/da
        ddk, ddm = tau * tau / hk ** 3, tau * tau / hm ** 3  # d2h/da2
        w = hm / total
        by_hk, by_hm = -hm / total ** 2, hk / total ** 2
        wk, wm = by_hk * dk, by_hm * dm
        wkk = 2.0 * hm / total ** 3 * dk * dk + by_hk * ddk
        wmm = -2.0 * hk / total ** 3 * dm * dm + by_hm * ddm
        wkm = (hm - hk) / total ** 3 * dk * dm
    dc, dq = ck - cm, qk - qm
    near, far = cm + w * dc, qm + w * dq
    # first derivatives of near (alpha) and far (beta) in (c_k, c_m, q_k, q_m)
    n_ck, n_cm, n_qk, n_qm = w + dc * wk, 1.0 - w + dc * wm, -dc * wk, -dc * wm
    f_ck, f_cm, f_qk, f_qm = dq * wk, dq * wm, w - dq * wk, 1.0 - w - dq * wm
    share = 0.5 * (1.0 + math.tanh(0.5 * (near - far) / tau))  # weight of near in the smooth max
    t_ck, t_cm = share * n_ck + (1.0 - share) * f_ck, share * n_cm + (1.0 - share) * f_cm
    t_qk, t_qm = share * n_qk + (1.0 - share) * f_qk, share * n_qm + (1.0 - share) * f_qm
    if m == k:  # one variable per end: its two partials above split it
        t_ck, t_cm, t_qk, t_qm = t_ck + t_cm, 0.0, t_qk + t_qm, 0.0
    akx, aky, amx, amy = normals[k, 0], normals[k, 1], normals[m, 0], normals[m, 1]
    out[0], out[1] = -(akx * t_qk + amx * t_qm), -(aky * t_qk + amy * t_qm)
    out[2], out[3] = -(akx * t_ck + amx * t_cm), -(aky * t_ck + amy * t_cm)
    # block second derivatives: both are (dc or dq) W + the cross terms with the weight's slope along (1, -1)
    if wrt_points:
        g_k, g_m = n_qk - f_qk, n_qm - f_qm
        sk = share * dc + (1.0 - share) * dq
        h_kk = sk * wkk - 2.0 * (1.0 - share) * wk
        h_mm = sk * wmm + 2.0 * (1.0 - share) * wm
        h_km = sk * wkm - (1.0 - share) * (wm - wk)
    else:
        g_k, g_m = n_ck - f_ck, n_cm - f_cm
        sk = share * dc + (1.0 - share) * dq
        h_kk = sk * wkk + 2.0 * share * wk
        h_mm = sk * wmm - 2.0 * share * wm
        h_km = sk * wkm + share * (wm - wk)
    curve = share * (1.0 - share) / tau
    if m == k:
        g_k, g_m, h_kk, h_km, h_mm = g_k + g_m, 0.0, 0.0, 0.0, 0.0
    h_kk += curve * g_k * g_k
    h_mm += curve * g_m * g_m
    h_km += curve * g_k * g_m
    out[4] = h_kk * akx * akx + 2.0 * h_km * akx * amx + h_mm * amx * amx
    out[5] = h_kk * akx * aky + h_km * (akx * amy + amx * aky) + h_mm * amx * amy
    out[6] = h_kk * aky * aky + 2.0 * h_km * aky * amy + h_mm * amy * amy


@compiled
def clear_jets(sx: float, sy: float, zx: float, zy: float, normals: np.ndarray, offsets: np.ndarray,
               occlusion: tuple, wrt_points: bool, ends: np.ndarray, bounds: np.ndarray, jet: np.ndarray,
               one: np.ndarray, derivatives: bool) -> float:
    """1 - blocked of one building (1 exactly where it blocks less than 2^-60 of the line); with `derivatives`,
    those of ln(1 - blocked) go into the jet: grad = -s blocked grad depth, Hessian = -s blocked hess depth
    - s^2 blocked (1 - blocked) grad depth grad depth^T, with the smooth min's hess depth = sum u_i H_i
    - (sum u_i g_i g_i^T - g g^T) / tau over the pairs' weights u_i. `one` is scratch for a pair's jet (7)."""
    tau, sharpness, margin, _ = occlusion
    enough = margin + NEGLIGIBLE_LOG_BLOCKED / sharpness  # a depth below it blocks less than 2^-60
    least = depth_bounds(sx, sy, zx, zy, normals, offsets, tau, ends, bounds, enough)
    if least < enough:
        return 1.0
    cutoff = least - tau * NEGLIGIBLE_LOG_BLOCKED  # a pair's weight in the smooth min is below 2^-60 above it
    total = 0.0
    for i in range(pair_count(len(offsets))):
        if bounds[i] <= cutoff:
            total += math.exp(-(bounds[i] - least) / tau)
    depth = least - tau * math.log(total)
    blocked = 0.5 * (1.0 + math.tanh(0.5 * sharpness * (depth - margin)))
    if not derivatives:
        return 1.0 - blocked
    gzx = gzy = gxx = gxy = hxx = hxy = hyy = oxx = oxy = oyy = 0.0
    i = 0
    for k in range(len(offsets)):
        for m in range(k, len(offsets)):
            if bounds[i] <= cutoff:
                u = math.exp(-(bounds[i] - least) / tau) / total
                pair_jet(k, m, normals, ends, tau, wrt_points, one)
                gzx, gzy, gxx, gxy = gzx + u * one[0], gzy + u * one[1], gxx + u * one[2], gxy + u * one[3]
                hxx, hxy, hyy = hxx + u * one[4], hxy + u * one[5], hyy + u * one[6]
                ox, oy = (one[0], one[1]) if wrt_points else (one[2], one[3])
                oxx, oxy, oyy = oxx + u * ox * ox, oxy + u * ox * oy, oyy + u * oy * oy
            i += 1
    qx, qy = (gzx, gzy) if wrt_points else (gxx, gxy)  # grad depth in the Hessian's variables
    hxx -= (oxx - qx * qx) / tau
    hxy -= (oxy - qx * qy) / tau
    hyy -= (oyy - qy * qy) / tau
    first, second = sharpness * blocked, sharpness * sharpness * blocked * (1.0 - blocked)
    jet[GZ_X] -= first * gzx
    jet[GZ_Y] -= first * gzy
    jet[GX_X] -= first * gxx
    jet[GX_Y] -= first * gxy
    jet[H_XX] -= first * hxx + second * qx * qx
    jet[H_XY] -= first * hxy + second * qx * qy
    jet[H_YY] -= first * hyy + second * qy * qy
    return 1.0 - blocked


def scratch(occlusion: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-line scratch: each face's (c, q, h), each pair's bound and one pair's jet (allocated once per kernel call,
    not once per building and line)."""
    faces = occlusion[3]
    return np.empty((faces, 3)), np.empty(pair_count(faces)), np.empty(7)


scratch = compiled(scratch)


@compiled
def visibility_jets(sx: float, sy: float, dx: float, dy: float, faces: tuple, occlusion: tuple, wrt_points: bool,
                    ends: np.ndarray, bounds: np.ndarray, one: np.ndarray, jet: np.ndarray,
                    derivatives: bool = True) -> float:
    """V = prod_b (1 - blocked_b) of the sight line x -> x + d; with `derivatives`, those of ln V go into the jet.
    Without them, the product stops at a building that leaves exactly 0. `ends`, `bounds` and `one` are scratch
    (scratch())."""
    normals, offsets, start, centres, reach = faces
    visibility = 1.0
    for b in range(len(reach)):
        if not passes_within(sx, sy, dx, dy, centres[b, 0], centres[b, 1], reach[b]):
            continue
        lo, hi = start[b], start[b + 1]
        visibility *= clear_jets(sx, sy, sx + dx, sy + dy, normals[lo:hi], offsets[lo:hi], occlusion, wrt_points,
                                 ends, bounds, jet, one, derivatives)
        if visibility == 0.0 and not derivatives:  # a building blocks the whole line: the rest cannot change V
            break
    return visibility


@compiled
def line_visibilities(sx: np.ndarray, sy: np.ndarray, zx: np.ndarray, zy: np.ndarray, faces: tuple,
                      occlusion: tuple, out: np.ndarray) -> None:
    """V of each sight line (sx, sy) -> (zx, zy) of flat arrays into out."""
    ends, bounds, one = scratch(occlusion)
    unused = np.empty(7)
    for i in range(len(out)):
        out[i] = visibility_jets(sx[i], sy[i], zx[i] - sx[i], zy[i] - sy[i], faces, occlusion, True, ends, bounds,
                                 one, unused, False)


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
    ends, bounds, one = scratch(occlusion)  # one building's terms on one line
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
                                          ends, bounds, one, jet)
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
