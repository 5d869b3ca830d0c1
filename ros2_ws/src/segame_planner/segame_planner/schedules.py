"""The pan schedule as a defender variable: each directional sensor's sweep centre psi0, half-width dpsi, period T
and phase phi, chosen with its mount (site option `schedules.optimise`, docs/model.md).

    psi(t) = psi0 + (2 dpsi / pi) asin(sin(2 pi t / T + phi))                 (model.sweep_angle)

Limits, all of them the hardware's or the wall's:
- pan speed 4 dpsi / T within [min_pan_rate, max_pan_rate]: the speeds the PTZ driver holds between its
  slowest and fastest speed level (docs/ptz.md); two linear constraints in (dpsi, T);
- dpsi >= min_half_sweep; the sign of dpsi is folded into the phase (dpsi -> -dpsi is phi -> phi + pi), so a
  placement's dpsi is never negative;
- the wall: both sweep limits psi0 +- dpsi lie at least half the field of view inside the outward half-plane of
  the mount's wall, h(psi0 +- dpsi) . n >= sin(fov / 2) with n the unit outward normal. Then the whole field of
  view stays out of the wall at every instant of the sweep (dpsi <= pi/2 - fov/2 follows: the sweep arc between
  two limits inside a cone narrower than a half-plane is the short one, inside the cone). At a vertex the rule
  is the geometric one: the field of view misses the building's interior angle there (`wall_cone`). In the NLPs
  the mount slides over the smoothed boundary R = 0 (paper eq. 21), so there n is the normalised -grad R, which
  rotates smoothly round a corner (the union of those cones round a corner is the vertex's cone); after the snap
  onto the polygon (mounts.py) each schedule is projected onto the exact rule at its mount (`project_schedules`),
  and a mount that came from a rounded corner is also tried at the vertex itself
  (schedule_defender.ScheduleDefenderNlp.finish).

The closed-form gradient of J in (psi0, dpsi, T, phi) (`schedule_gradient`) is checked against CasADi's automatic
derivatives of model.py in test/test_schedules.py.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .model import (
    MOUNT_COLUMNS,
    TINY_DISTANCE_SQ,
    SensorConstants,
    has_schedules,
    mounts_of,
    placement_constants,
    sensor_constants,
    sensor_hazard,
    sigmoid,
    static_detection,
    sweep_angle,
    triangle_wave,
)
from .site import Building, Site

TWO_PI = 2.0 * math.pi
ACTIVE_FACE = 1e-6  # [m]: a face this close to a mount carries it (two at a vertex)
ACTIVE_LIMIT = 1e-4  # a schedule constraint within this of its bound is active in the residual (as the attacker's) [-]
KINK_TOLERANCE = 1e-5  # [rad] of u: a step this close to a turning point sits on J's kink there (the residual)
PHASE_BOUND = 4.0 * math.pi  # the NLP's phase box (the phase is wrapped to [0, 2 pi) after it) [rad]


def optimised(site: Site) -> bool:
    return bool(site.schedules.optimise)


def directional_indices(site: Site) -> np.ndarray:
    return np.flatnonzero([s.directional for s in site.sensors])


def canonical(schedules: np.ndarray) -> np.ndarray:
    """Schedules (M, 4) with dpsi >= 0 (a negative one becomes phi + pi) and phi in [0, 2 pi)."""
    out = np.array(schedules, dtype=float)
    negative = out[:, 1] < 0.0
    out[negative, 1] = -out[negative, 1]
    out[negative, 3] += math.pi
    out[:, 3] = np.mod(out[:, 3], TWO_PI)
    return out


def with_schedules(mounts: np.ndarray, schedules: np.ndarray) -> np.ndarray:
    return np.hstack([np.asarray(mounts, dtype=float)[:, :MOUNT_COLUMNS], np.asarray(schedules, dtype=float)])


def schedules_of(placement: np.ndarray) -> np.ndarray:
    return np.asarray(placement, dtype=float)[:, MOUNT_COLUMNS:]


# ---------------------------------------------------------------- the wall and the limits

def wall_cone(building: Building, mount: np.ndarray, fov: float) -> tuple[float, float]:
    """(facing, width) [rad]: the sweep limits psi0 +- dpsi must lie within `width` of the direction `facing` for
    the field of view to miss the mount's own wall. On an edge: its outward normal and pi/2 - fov/2. At a vertex
    (the mount on two faces): the bisector of their normals and pi/2 - fov/2 + turn/2, turn the angle between the
    normals: the directions that miss the building's interior angle there, less half the field of view."""
    faces = np.flatnonzero(np.asarray(mount) @ building.A.T - building.b >= -ACTIVE_FACE)
    if len(faces) == 0:
        faces = np.array([int(np.argmax(np.asarray(mount) @ building.A.T - building.b))])
    n = building.A[faces].sum(axis=0)
    turn = 0.0
    if len(faces) >= 2:
        turn = math.acos(float(np.clip(building.A[faces[0]] @ building.A[faces[1]], -1.0, 1.0)))
    return math.atan2(n[1], n[0]), 0.5 * (math.pi - fov) + 0.5 * turn


def half_sweep_limit(fov: float) -> float:
    """The widest half-sweep the wall rule leaves on an edge: pi/2 - fov/2 [rad]."""
    return 0.5 * (math.pi - fov)


def period_bounds(site: Site, fov: float) -> tuple[float, float]:
    """The periods the pan-rate limits allow for some half-sweep in [min_half_sweep, half_sweep_limit] [s]."""
    r = site.schedules
    return 4.0 * r.min_half_sweep / r.max_pan_rate, 4.0 * max(half_sweep_limit(fov), r.min_half_sweep) / r.min_pan_rate


def project_schedules(site: Site, placement: np.ndarray) -> np.ndarray:
    """The placement with each directional schedule moved to the nearest one that keeps every limit at its
    (exact) mount: dpsi into [min_half_sweep, width], psi0 so both limits are inside the wall's cone (wall_cone),
    T so the pan speed is one the driver holds. Omni rows are left as they are."""
    out = np.array(placement, dtype=float)
    sched = canonical(schedules_of(out))
    r = site.schedules
    for j in directional_indices(site):
        s = site.sensors[j]
        facing, width = wall_cone(site.building(s.building), out[j, :MOUNT_COLUMNS], s.fov)
        half = min(max(sched[j, 1], r.min_half_sweep), max(width, r.min_half_sweep))
        offset = (sched[j, 0] - facing + math.pi) % TWO_PI - math.pi
        room = max(width - half, 0.0)
        sched[j, 0] = facing + min(max(offset, -room), room)
        sched[j, 1] = half
        sched[j, 2] = min(max(sched[j, 2], 4.0 * half / r.max_pan_rate), 4.0 * half / r.min_pan_rate)
    out[:, MOUNT_COLUMNS:] = sched
    return out


def schedule_violations(site: Site, placement: np.ndarray, tolerance: float = 1e-9) -> list[str]:
    """Every schedule limit the placement breaks, one line each (empty: it keeps them all)."""
    found = []
    r = site.schedules
    sched = schedules_of(placement)
    for j in directional_indices(site):
        s = site.sensors[j]
        psi0, half, period, _ = sched[j]
        facing, width = wall_cone(site.building(s.building), placement[j, :MOUNT_COLUMNS], s.fov)
        for name, limit in (("min", psi0 - half), ("max", psi0 + half)):
            if math.cos(limit - facing) - math.cos(width) < -tolerance:
                found.append(f"{s.id}: sweep {name} {math.degrees(limit):.2f} deg puts the field of view into its "
                             f"wall (facing {math.degrees(facing):.2f} deg, limits within {math.degrees(width):.2f})")
        speed = 4.0 * abs(half) / period
        if not r.min_pan_rate * (1 - tolerance) <= speed <= r.max_pan_rate * (1 + tolerance):
            found.append(f"{s.id}: pans at {math.degrees(speed):.3f} deg/s, outside the driver's "
                         f"[{math.degrees(r.min_pan_rate):g}, {math.degrees(r.max_pan_rate):g}] deg/s")
        if half < r.min_half_sweep * (1 - tolerance):
            found.append(f"{s.id}: half-sweep {math.degrees(half):.3f} deg below {math.degrees(r.min_half_sweep):g}")
    return found


def initial_schedules(site: Site, mounts: np.ndarray) -> np.ndarray:
    """The site's schedules at these mounts, projected onto the limits: a placement (M, 6)."""
    from .model import site_schedules

    return project_schedules(site, with_schedules(mounts, site_schedules(site)))


# ---------------------------------------------------------------- closed-form gradient in the schedule

def schedule_step_terms(path: np.ndarray, placement: np.ndarray, site: Site, j: int,
                        consts: SensorConstants | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sensor j's per-step derivatives of J: (smooth (N, 2) in psi0, dpsi; slope-carried (N, 2) in T, phi for a
    slope of +1; the steps' triangle-wave slopes sign(cos u) (N,)). dJ/d(psi0, dpsi) = sum smooth and
    dJ/d(T, phi) = sum slope * carried.

    With h = -ln(1 - K), K = K_s Psi(cos gamma), cos gamma = (d . (cos psi, sin psi)) / rho:
      dh/dpsi = K / (1 - K) c (1 - Psi) (-d_x sin psi + d_y cos psi) / rho
      dpsi/dpsi0 = 1,   dpsi/ddpsi = (2 / pi) tri(u),   dpsi/dphi = (2 dpsi / pi) sign(cos u),
      dpsi/dT = dpsi/dphi * (-2 pi t / T^2),            u = 2 pi t / T + phi, tri = asin o sin
    (sign(cos u) is the triangle wave's slope, which flips at the turning points).
    """
    consts = placement_constants(consts or sensor_constants(site), placement)
    mounts = mounts_of(placement)
    times = site.mission.step_times[:-1]
    zx, zy = path[:-1, 0], path[:-1, 1]
    psi0, half, period, phase = (float(getattr(consts, n)[j]) for n in ("psi0", "half_sweep", "period", "phase"))
    u = TWO_PI * times / period + phase
    psi = psi0 + (2.0 / math.pi) * half * triangle_wave(u)
    dx, dy = zx - mounts[j, 0], zy - mounts[j, 1]
    dist_sq = dx * dx + dy * dy
    rho = np.sqrt(dist_sq + TINY_DISTANCE_SQ)
    k_static = static_detection(dist_sq, mounts[j, 0], mounts[j, 1], zx, zy, j, consts, site)
    cos_gamma = (dx * np.cos(psi) + dy * np.sin(psi)) / rho
    fov = sigmoid(float(consts.sharpness[j]) * (cos_gamma - float(consts.cos_half_fov[j])))
    k = k_static * fov
    across = (-dx * np.sin(psi) + dy * np.cos(psi)) / rho  # d cos(gamma) / d psi
    dh_dpsi = k / (1.0 - k) * float(consts.sharpness[j]) * (1.0 - fov) * across
    carried = dh_dpsi * (2.0 / math.pi) * half
    smooth = np.stack([dh_dpsi, dh_dpsi * (2.0 / math.pi) * triangle_wave(u)], axis=1)
    return smooth, np.stack([carried * (-TWO_PI * times / period**2), carried], axis=1), np.sign(np.cos(u))


def schedule_gradient(path: np.ndarray, placement: np.ndarray, site: Site,
                      consts: SensorConstants | None = None) -> np.ndarray:
    """dJ/d(psi0, dpsi, T, phi) of each sensor (M, 4) against `path` (zero rows for omni sensors), in closed form
    (schedule_step_terms); undefined only where a step falls exactly on a turning point."""
    out = np.zeros((len(site.sensors), 4))
    for j in directional_indices(site):
        smooth, carried, slope = schedule_step_terms(path, placement, site, j, consts)
        out[j] = np.concatenate([smooth.sum(axis=0), (slope[:, None] * carried).sum(axis=0)])
    return out


def on_turning_point(times: np.ndarray, period: float, phase: float) -> np.ndarray:
    """The steps within KINK_TOLERANCE (in u) of a turning point of the sweep, where J has a kink."""
    u = TWO_PI * times / period + phase
    return np.abs(np.mod(u - 0.5 * math.pi + 0.5 * math.pi, math.pi) - 0.5 * math.pi) < KINK_TOLERANCE


def schedule_residual(path: np.ndarray, placement: np.ndarray, site: Site) -> float:
    """First-order residual of the schedules maximising J at fixed mounts (J's gradient units, as the mounts'): per
    sensor the distance of J's generalised gradient from the cone of its active limits' outward normals, 2-norm
    over the sensors. J has a kink wherever a step falls on a turning point (the triangle wave's slope flips), and
    its maximum often sits on one (the sweep reaching furthest just when the target is there): there the
    generalised gradient is the set of every slope in [-1, 1] for those steps (Clarke), and the residual its
    nearest point to the cone, by bounded least squares. The limits: the two wall constraints (in psi0, dpsi at
    the mount's exact cone), the two pan-rate constraints (in dpsi, T) and dpsi >= min_half_sweep."""
    from scipy.optimize import lsq_linear

    r = site.schedules
    times = site.mission.step_times[:-1]
    total = 0.0
    for j in directional_indices(site):
        s = site.sensors[j]
        psi0, half, period, phase = schedules_of(placement)[j]
        smooth, carried, slope = schedule_step_terms(path, placement, site, j)
        kinks = on_turning_point(times, period, phase)
        grad = np.concatenate([smooth.sum(axis=0), (slope[~kinks, None] * carried[~kinks]).sum(axis=0)])
        facing, width = wall_cone(site.building(s.building), placement[j, :MOUNT_COLUMNS], s.fov)
        columns = [np.concatenate([[0.0, 0.0], c]) for c in carried[kinks]]  # free slopes in [-1, 1]
        free = len(columns)
        for sign in (-1.0, 1.0):  # gradients of active constraints g <= 0 in (psi0, dpsi, T, phi), negated
            limit = psi0 + sign * half
            if math.cos(width) - math.cos(limit - facing) > -ACTIVE_LIMIT:
                dg = math.sin(limit - facing)  # d g / d limit
                columns.append(-np.array([dg, sign * dg, 0.0, 0.0]))
        if 4.0 * half - r.max_pan_rate * period > -ACTIVE_LIMIT * period:
            columns.append(-np.array([0.0, 4.0, -r.max_pan_rate, 0.0]))
        if r.min_pan_rate * period - 4.0 * half > -ACTIVE_LIMIT * period:
            columns.append(-np.array([0.0, -4.0, r.min_pan_rate, 0.0]))
        if r.min_half_sweep - half > -ACTIVE_LIMIT:
            columns.append(-np.array([0.0, -1.0, 0.0, 0.0]))
        if columns:  # min |grad + sum_k s_k c_k - sum_i lam_i grad g_i|, s in [-1, 1], lam >= 0
            A = np.array(columns).T
            lower = np.r_[np.full(free, -1.0), np.zeros(len(columns) - free)]
            upper = np.r_[np.full(free, 1.0), np.full(len(columns) - free, np.inf)]
            fit = lsq_linear(A, -grad, bounds=(lower, upper))
            total += float(np.sum((grad + A @ fit.x) ** 2))
        else:
            total += float(np.sum(grad ** 2))
    return math.sqrt(total)


# ---------------------------------------------------------------- a global start: the schedules on a grid

def scan_schedules(site: Site, path: np.ndarray, placement: np.ndarray, half_widths: int = 4, rates: int = 3,
                   centres: int = 7, phases: int = 12) -> np.ndarray:
    """Each directional sensor's best schedule at its mount over a grid of the allowed ones (and its current
    one, projected): J separates over sensors once the path and mounts are fixed, so each is searched alone."""
    placement = project_schedules(site, placement)
    consts = placement_constants(sensor_constants(site), placement)
    times = site.mission.step_times[:-1]
    zx, zy = path[:-1, 0], path[:-1, 1]
    r = site.schedules
    out = placement.copy()
    for j in directional_indices(site):
        s = site.sensors[j]
        mount = placement[j, :MOUNT_COLUMNS]
        facing, width = wall_cone(site.building(s.building), mount, s.fov)
        cone = max(width, r.min_half_sweep)
        grid = [schedules_of(placement)[j]]
        for half in np.linspace(r.min_half_sweep, cone, half_widths):
            room = max(cone - half, 0.0)
            for rate in np.geomspace(r.min_pan_rate, r.max_pan_rate, rates):
                for offset in np.linspace(-room, room, centres):
                    for phase in np.arange(phases) * TWO_PI / phases:
                        grid.append([facing + offset, half, 4.0 * half / rate, phase])
        grid = np.array(grid)  # (G, 4)
        psi = sweep_angle(times[None, :], grid[:, 0:1], grid[:, 1:2], grid[:, 2:3], grid[:, 3:4])  # (G, N)
        h = sensor_hazard(zx[None, :], zy[None, :], mount[0], mount[1], np.cos(psi), np.sin(psi), j, consts, site)
        out[j, MOUNT_COLUMNS:] = grid[int(np.argmax(h.sum(axis=1)))]
    return out


# ---------------------------------------------------------------- the NLP pieces (CasADi)

class ScheduleVariables:
    """The directional sensors' schedules as NLP variables S (D, 4), with their limits as constraints.

    `hazard(Zp, X)`: J over steps 0..N-1 of a parameter path with mounts X (M, 2) and these schedules;
    `constraints(X)`: (g, lbg, ubg) of the pan-rate and wall limits; bounds for vec(S).
    """

    def __init__(self, site: Site) -> None:
        self.site = site
        self.index = directional_indices(site)
        self.S = ca.MX.sym("S", len(self.index), 4)
        self.consts = sensor_constants(site)

    @property
    def vector(self) -> ca.MX:
        return ca.vec(self.S)

    def hazard(self, Zp: ca.MX, X: ca.MX) -> ca.MX:
        site, m = self.site, self.site.mission
        N = m.steps
        times = ca.DM(m.step_times[:-1])
        zx, zy = Zp[:N, 0], Zp[:N, 1]
        row = {int(j): i for i, j in enumerate(self.index)}
        total = 0
        for j in range(len(site.sensors)):
            if j in row:
                i = row[j]
                psi = sweep_angle(times, self.S[i, 0], self.S[i, 1], self.S[i, 2], self.S[i, 3], ca)
                cos_h, sin_h = ca.cos(psi), ca.sin(psi)
            else:
                cos_h = sin_h = ca.DM.zeros(N)
            total = total + ca.sum1(sensor_hazard(zx, zy, X[j, 0], X[j, 1], cos_h, sin_h, j, self.consts, site, ca))
        return total

    def constraints(self, X: ca.MX) -> tuple[ca.MX, np.ndarray, np.ndarray]:
        """Per directional sensor: 4 dpsi - v_max T <= 0, v_min T - 4 dpsi <= 0, and for each sweep limit
        sin(fov/2) |u| - h . u <= 0 with u = -grad R(x_j) (the smoothed boundary's outward normal, unnormalised)."""
        site, r = self.site, self.site.schedules
        eps = site.model.boundary_epsilon
        rows = []
        for i, j in enumerate(self.index):
            s = site.sensors[j]
            b = site.building(s.building)
            u = smoothed_normal(X[j, 0], X[j, 1], b, eps)
            length = ca.sqrt(ca.sumsqr(u))
            psi0, half, period = self.S[i, 0], self.S[i, 1], self.S[i, 2]
            rows += [4.0 * half - r.max_pan_rate * period, r.min_pan_rate * period - 4.0 * half]
            for limit in (psi0 - half, psi0 + half):
                rows.append(math.sin(s.fov / 2.0) * length - (ca.cos(limit) * u[0] + ca.sin(limit) * u[1]))
        g = ca.vertcat(*rows) if rows else ca.MX(0, 1)
        return g, np.full(g.shape[0], -np.inf), np.zeros(g.shape[0])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Box of vec(S) (column-major: all psi0, all dpsi, all T, all phi). Only dpsi >= min_half_sweep is a
        limit; the other bounds are twice as wide as the constraints make them (dpsi <= pi/2 - fov/2 follows from
        the wall constraints, T from the pan rates): a bound active beside the constraints that imply it would
        make three active constraints in two variables, and IPOPT degenerate."""
        site, r = self.site, self.site.schedules
        lo, hi = [], []
        for j in self.index:
            fov = site.sensors[j].fov
            t_lo, t_hi = period_bounds(site, fov)
            lo.append([-PHASE_BOUND, r.min_half_sweep, 0.5 * t_lo, -PHASE_BOUND])
            hi.append([PHASE_BOUND, 0.5 * math.pi, 2.0 * t_hi, PHASE_BOUND])
        lo, hi = np.array(lo).reshape(-1, 4), np.array(hi).reshape(-1, 4)
        return lo.T.ravel(), hi.T.ravel()

    def pack(self, placement: np.ndarray) -> np.ndarray:
        """vec(S) of a placement, psi0 moved within pi of its wall normal (the NLP's box is about +-4 pi)."""
        sched = canonical(schedules_of(placement))[self.index]
        return sched.T.ravel()

    def unpack(self, x: np.ndarray, mounts: np.ndarray, previous: np.ndarray) -> np.ndarray:
        """A placement (M, 6) from the mounts and vec(S); omni rows keep `previous`'s columns."""
        out = with_schedules(mounts, schedules_of(previous))
        out[self.index, MOUNT_COLUMNS:] = np.asarray(x, dtype=float).reshape(4, len(self.index)).T
        out[:, MOUNT_COLUMNS:] = canonical(out[:, MOUNT_COLUMNS:])
        return out


def smoothed_normal(x, y, building: Building, eps: float):
    """-grad R at (x, y) for CasADi: sum_k softmax_k((A_k x - b_k) / eps) A_k, the smoothed boundary's outward
    normal (unnormalised; its length is 1 on an edge's inside and less round a corner)."""
    g = [float(a[0]) * x + float(a[1]) * y - float(off) for a, off in zip(building.A, building.b, strict=True)]
    top = g[0]
    for v in g[1:]:
        top = ca.fmax(top, v)
    weights = [ca.exp((v - top) / eps) for v in g]
    total = sum(weights[1:], weights[0])
    nx = sum((w * float(a[0]) for w, a in zip(weights, building.A, strict=True)), 0) / total
    ny = sum((w * float(a[1]) for w, a in zip(weights, building.A, strict=True)), 0) / total
    return ca.vertcat(nx, ny)


__all__ = ["ScheduleVariables", "canonical", "has_schedules", "initial_schedules", "optimised", "project_schedules",
           "scan_schedules", "schedule_gradient", "schedule_residual", "schedule_violations", "with_schedules"]
