"""Attacker best response: the paper's NLP (eq. 14) with building constraints, solved by IPOPT via CasADi.

Decision variables are the interior waypoints z_1..z_{N-1} (z_0 = start and z_N = goal are
fixed); the sensor positions are NLP parameters, so one solver is built per site and reused
every bilevel round. Beyond the paper: every waypoint and enough points along every segment keep
`clearance` from every building through one smooth log-sum-exp constraint per point that
under-estimates the distance to the nearest building, and map limits are variable bounds.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .clearance import NEAREST_BUILDING_SMOOTHING, nearest_building_bound
from .model import cumulative_hazard, headings, mounts_of, placement_constants, sensor_constants, sensor_hazard
from .nlp_cache import kept_functions
from .site import Mission, Site, SiteError, segments_hit_building

ACTIVE_TOLERANCE = 1e-4  # a normalised constraint within this of its bound counts as active [-]
IPOPT_BARRIER_START = 0.1  # IPOPT's own mu_init, its first barrier parameter [-]


@dataclass
class NlpResult:
    solution: np.ndarray  # path (N+1, 2) for the attacker, positions (M, 2) for the defender [m]
    hazard: float  # J at the solution [-]
    success: bool
    status: str  # IPOPT return status
    iterations: int
    seconds: float


def ipopt_options(tolerance: float = 1e-8, max_iterations: int = 500,
                  barrier_start: float = IPOPT_BARRIER_START) -> dict:
    """IPOPT's settings; barrier_start is its mu_init [-]."""
    return {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "ipopt.tol": tolerance,
        "ipopt.max_iter": max_iterations,
        "ipopt.mu_init": barrier_start,
        "ipopt.hessian_approximation": "exact",
    }


def path_hazard_expression(zx, zy, sensor_xy, site: Site, cos_h=None, sin_h=None):
    """Symbolic J over steps 0..N-1; zx, zy columns of length N, sensor_xy (M, 2) symbols; the headings (M, N)
    are the site's schedules unless given (symbols when the defender chooses the schedules)."""
    consts = sensor_constants(site)
    if cos_h is None:
        cos_h, sin_h = (ca.DM(v) for v in headings(consts, site.mission.step_times[:-1]))
    total = 0
    for j in range(len(site.sensors)):
        h = sensor_hazard(zx, zy, sensor_xy[j, 0], sensor_xy[j, 1], cos_h[j, :].T, sin_h[j, :].T, j, consts,
                          site, ca)
        total = total + ca.sum1(h)
    return total


def separable_hessian(expr: ca.MX, x: ca.MX) -> ca.MX:
    """Hessian of expr = sum_i f_i(u_i, v_i) in x = [u_1..u_n, v_1..v_n], from two directional derivatives.

    J has this shape in the attacker's waypoints (each step's hazard sees one waypoint), so its
    Hessian is n 2x2 blocks, and the gradient differentiated along all-u and along all-v gives every
    block: two forward sweeps over one reverse sweep. With occlusion on, this costs half of what
    ca.hessian of the whole Lagrangian does (22 against 48 ms on the case study), whose coloring
    also has to cover the speed constraints coupling neighbouring waypoints.
    """
    n = x.shape[0] // 2
    grad = ca.gradient(expr, x)
    along_u = ca.jtimes(grad, x, ca.DM(np.r_[np.ones(n), np.zeros(n)]))
    along_v = ca.jtimes(grad, x, ca.DM(np.r_[np.zeros(n), np.ones(n)]))
    uu, uv, vv = along_u[:n], along_u[n:], along_v[n:]
    return ca.blockcat([[ca.diag(uu), ca.diag(uv)], [ca.diag(uv), ca.diag(vv)]])


class AttackerNlp:
    """IPOPT attacker best response for one site; parameters = sensor positions."""

    def __init__(self, site: Site, tolerance: float = 1e-8, max_iterations: int = 500,
                 objective_scale: float = 10.0, barrier_start: float = IPOPT_BARRIER_START) -> None:
        self.site = site
        m = site.mission
        self.N = m.steps
        # the waypoints the NLP chooses: z_1..z_{N-1}, and z_0 on an entry segment, z_N in a goal region
        self._free = free_steps(m)
        self._terms = occluded_terms(site, "points")
        # a defender that chooses the schedules: the headings at the steps are parameters too (sensor_parameters)
        self._schedules = site.schedules.optimise
        if self._terms is not None and (m.entry is not None or m.goal_region is not None):
            raise SiteError("model.occlusion", "is not available with an entry segment or a goal region yet (the "
                            "closed-form occluded terms hold z_0 and z_N fixed); switch one of them off")
        if self._schedules and self._terms is not None:
            raise SiteError("schedules.optimise", "is not available with occlusion on yet (the closed-form occluded "
                            "terms take the site's schedules); switch one of them off")
        arguments = (site, tolerance, max_iterations, objective_scale, barrier_start)
        functions = (self._functions(*arguments) if self._terms is not None else
                     kept_functions("attacker", arguments, lambda: self._functions(*arguments)))
        self._solver, self._kkt = functions["solver"], functions["kkt"]
        self._n_g = (self.N + (len(checked_point_map(site)[0]) if site.buildings else 0)
                     + (0 if m.goal_region is None else len(m.goal_region.b)))
        self._lbx, self._ubx = waypoint_bounds(site, self._free)

    def _functions(self, site: Site, tolerance: float, max_iterations: int, objective_scale: float,
                   barrier_start: float) -> dict[str, ca.Function]:
        """The NLP's CasADi functions: the IPOPT solver and the KKT pieces of `residual`."""
        m = site.mission
        N, M = m.steps, len(site.sensors)
        Z = ca.MX.sym("Z", len(self._free), 2)
        P = ca.MX.sym("P", M, 2)
        zx, zy = (self._free_path(Z[:, c], m.start[c], m.goal[c]) for c in (0, 1))
        x = ca.vec(Z)
        # with occlusion, J and its derivatives come in closed form (hazard_jets.py): CasADi's Hessian of the
        # sight-line term cost 21 ms against 2.4 ms for J, and its graph took 0.6 s to build on the case
        # study; without occlusion the automatic route is the faster (an attacker iteration 1.0 against
        # 1.6 ms: the callbacks' Python overhead, docs/model.md)
        Hc, Hs = ca.MX.sym("Hc", M, N), ca.MX.sym("Hs", M, N)
        sensors = ca.vertcat(ca.vec(P), ca.vec(Hc), ca.vec(Hs)) if self._schedules else ca.vec(P)
        J = (path_hazard_expression(zx[:N], zy[:N], P, site, *((Hc, Hs) if self._schedules else ()))
             if self._terms is None else self._terms.objective(x, ca.vec(P)))
        reach_sq = (m.max_speed * m.dt) ** 2
        dx = zx[1:] - zx[:-1]
        dy = zy[1:] - zy[:-1]
        speed = (dx * dx + dy * dy) / reach_sq - 1.0  # <= 0
        # proximal term rho/2 |Z - Z_prev|^2 damps oscillating rounds; it vanishes at a fixed point
        Z_prev = ca.MX.sym("Z_prev", len(self._free), 2)
        rho = ca.MX.sym("rho")
        p = ca.vertcat(sensors, ca.vec(Z_prev), rho)
        proximal = 0.5 * rho * ca.sumsqr(Z - Z_prev)
        J_hessian = separable_hessian(J, x) if self._terms is None else self._terms.hessian_blocks(x, ca.vec(P))
        f = objective_scale * (J + proximal)
        T, offsets = checked_point_map(site)
        lam_f = ca.MX.sym("lam_f")
        region = m.goal_region
        lam_g = ca.MX.sym("lam_g", N + (len(T) if site.buildings else 0) + (0 if region is None else len(region.b)))
        # Hessian of the Lagrangian and constraint Jacobian: automatic for the speed constraints, J's
        # own 2x2 blocks for the objective, closed form for the building constraints (their automatic
        # Hessian alone took 55% of a round's time; both in closed form halve the round, same iterates).
        g_all, jacobian = speed, ca.jacobian(speed, x)
        H = ca.hessian(ca.dot(lam_g[:N], speed), x)[0] + (lam_f * objective_scale) * (
            J_hessian + rho * ca.MX.eye(x.shape[0]))
        if site.buildings:
            # One constraint per checked point for all buildings (a smooth min of per-building lower
            # bounds, again a lower bound; clearance.py): far buildings drop out of it, and IPOPT's KKT
            # system is B times smaller than with one constraint per point and building. Its temperature
            # is a fraction of eps so that a gap between two buildings narrows by at most
            # 2 eps NEAREST_BUILDING_SMOOTHING ln 2 (0.17 m at eps 0.5 m) beyond the per-building bounds.
            Tm = ca.sparsify(ca.DM(T))  # structural zeros stay zeros: the Hessian stays banded
            px = ca.mtimes(Tm, Z[:, 0]) + ca.DM(offsets[:, 0])
            py = ca.mtimes(Tm, Z[:, 1]) + ca.DM(offsets[:, 1])
            eps = site.model.boundary_epsilon
            bound = nearest_building_bound(px, py, site.buildings, eps, eps * NEAREST_BUILDING_SMOOTHING, ca)
            g_all = ca.vertcat(speed, m.clearance - bound.value)  # <= 0
            jacobian = ca.vertcat(jacobian, ca.horzcat(ca.mtimes(ca.diag(-bound.grad_x), Tm),
                                                       ca.mtimes(ca.diag(-bound.grad_y), Tm)))
            lam_b = lam_g[N:N + len(T)]

            def weighted(h):
                return ca.mtimes([Tm.T, ca.diag(-lam_b * h), Tm])  # sum_i lam_i T_i^T (-d2u_i) T_i

            H = H + ca.blockcat([[weighted(bound.hess_xx), weighted(bound.hess_xy)],
                                 [weighted(bound.hess_xy), weighted(bound.hess_yy)]])
        if region is not None:  # A z_N <= b: linear, nothing to the Hessian
            inside = ca.mtimes(ca.DM(region.A), ca.vertcat(zx[N], zy[N])) - ca.DM(region.b)
            g_all = ca.vertcat(g_all, inside)
            jacobian = ca.vertcat(jacobian, ca.jacobian(inside, x))
        options = ipopt_options(tolerance, max_iterations, barrier_start)
        options["hess_lag"] = ca.Function("attacker_hess_l", [x, p, lam_f, lam_g], [ca.triu(H)])
        options["jac_g"] = ca.Function("attacker_jac_g", [x, p], [g_all, jacobian])
        solver = ca.nlpsol("attacker", "ipopt", {"x": x, "p": p, "f": f, "g": g_all}, options)
        kkt = ca.Function("attacker_kkt", [x, sensors], [ca.gradient(J, x), g_all, jacobian])
        return {"solver": solver, "kkt": kkt}

    def _free_path(self, column, start: float, goal: float):
        """One coordinate of z_0..z_N: the free rows of `column` where the NLP chooses them, else the fixed end."""
        first = column[0] if self._free[0] == 0 else start
        last = column[-1] if self._free[-1] == self.N else goal
        inner = column[int(self._free[0] == 0):len(self._free) - int(self._free[-1] == self.N)]
        return ca.vertcat(first, inner, last)

    def _pack(self, path: np.ndarray) -> np.ndarray:
        return path[self._free].T.ravel()

    def _unpack(self, x: np.ndarray) -> np.ndarray:
        """The path of a solution vector, inside its bounds: IPOPT relaxes them by 1e-8 relative
        (bound_relax_factor), which left waypoints 1.5e-6 m outside a 150 m map."""
        m = self.site.mission
        chosen = np.clip(np.asarray(x), self._lbx, self._ubx).reshape(2, len(self._free)).T
        path = np.vstack([m.start, np.zeros((self.N - 1, 2)), m.goal])
        path[self._free] = chosen
        return path

    def solve(self, positions: np.ndarray, initial_path: np.ndarray, proximal_weight: float = 0.0) -> NlpResult:
        """Best response from `initial_path`; proximal_weight > 0 [1/m^2] penalises moving away from it."""
        t0 = time.perf_counter()
        x0 = np.clip(self._pack(initial_path), self._lbx, self._ubx)
        params = np.concatenate([self.sensor_parameters(positions), x0, [proximal_weight]])
        sol = self._solver(x0=x0, p=params, lbx=self._lbx, ubx=self._ubx,
                           lbg=-np.inf, ubg=np.zeros(self._n_g))
        stats = self._solver.stats()
        path = self._unpack(np.array(sol["x"]).ravel())
        return NlpResult(solution=path, hazard=cumulative_hazard(path, positions, self.site),
                         success=bool(stats["success"]), status=str(stats["return_status"]),
                         iterations=int(stats["iter_count"]), seconds=time.perf_counter() - t0)

    def sensor_parameters(self, positions: np.ndarray) -> np.ndarray:
        """The NLP's sensor parameters of a placement: the mounts, and with schedules the headings at the steps."""
        mounts = mounts_of(positions).T.ravel()
        if not self._schedules:
            return mounts
        consts = placement_constants(sensor_constants(self.site), positions)
        cos_h, sin_h = headings(consts, self.site.mission.step_times[:-1])
        return np.concatenate([mounts, cos_h.T.ravel(), sin_h.T.ravel()])

    def residual(self, path: np.ndarray, positions: np.ndarray) -> float:
        """First-order KKT residual of `path` against `positions` [1/m].

        Multipliers are not taken from IPOPT (they belong to an older placement): they are fitted
        by non-negative least squares on the active constraints, so the number is the distance of
        -grad J from the cone of active constraint normals (2-norm), or the largest constraint violation.
        """
        x = self._pack(path)
        grad, g, G = (np.array(v) for v in self._kkt(x, self.sensor_parameters(positions)))
        grad = grad.ravel()
        g = g.ravel()
        G = G if isinstance(G, np.ndarray) else np.array(G)
        columns = [G[g > -ACTIVE_TOLERANCE].T]
        n = len(x)
        at_lower = x - self._lbx < ACTIVE_TOLERANCE
        at_upper = self._ubx - x < ACTIVE_TOLERANCE
        columns.append(-np.eye(n)[:, at_lower])
        columns.append(np.eye(n)[:, at_upper])
        C = np.hstack(columns)
        if C.shape[1]:
            lam = nonnegative_least_squares(C, -grad, max_iterations=50 * C.shape[1])
            stationarity = float(np.linalg.norm(grad + C @ lam))
        else:
            stationarity = float(np.linalg.norm(grad))
        violation = float(max(0.0, np.max(g)))
        return max(stationarity, violation)


def occluded_terms(site: Site, wrt: str):
    """The closed-form hazard terms (hazard_callbacks.HazardTerms) with respect to "points" or "sensors" when
    buildings block sight, else None; imported here, since their compiled loops (numba) take a second to load."""
    if not (site.model.occlusion and site.buildings):
        return None
    from .hazard_callbacks import HazardTerms

    return HazardTerms(site, wrt)


def nonnegative_least_squares(C: np.ndarray, d: np.ndarray, max_iterations: int) -> np.ndarray:
    """argmin_{lam >= 0} |C lam - d|_2 by an active-set method (Lawson and Hanson, Solving Least Squares
    Problems, 1974, ch. 23) started with every column free: at a KKT point nearly every active constraint
    carries a multiplier, so a few solves on the free set settle it where adding columns one by one from
    none takes one solve per column. A free set whose solution has non-positive entries drops them; with
    all positive, the column of the largest gradient on the rest joins; it stops when none has a positive
    gradient (the KKT conditions of this convex problem). Out of iterations, the last non-negative
    solution: its residual can only overstate the least one."""
    n = C.shape[1]
    free = np.ones(n, dtype=bool)
    lam = np.zeros(n)
    tolerance = 10.0 * np.finfo(float).eps * max(C.shape) * max(float(np.abs(C).sum(axis=0).max()), 1.0)
    for _ in range(max_iterations):
        trial = np.zeros(n)
        if free.any():
            trial[free] = _least_squares(C[:, free], d)
        if np.any(trial[free] <= 0.0):
            free &= trial > 0.0
            continue
        lam = trial
        gradient = np.where(free, -np.inf, C.T @ (d - C @ lam))
        if free.all() or np.max(gradient) <= tolerance:
            break
        free[int(np.argmax(gradient))] = True
    return lam


def _least_squares(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """argmin |A x - b|_2 through a QR factorisation, or the SVD when the columns are (nearly) dependent.

    R is triangular: back substitution, O(n^2), where a general solve factorises it again in O(n^3) (with
    OpenBLAS's threads, 42 ms of CPU a call on a loaded 2-core machine for n = 115, docs/montecarlo.md)."""
    if A.shape[0] >= A.shape[1]:
        Q, R = np.linalg.qr(A)
        diagonal = np.abs(np.diag(R))
        if diagonal.min() > 1e-10 * max(diagonal.max(), 1e-300):
            from scipy.linalg import solve_triangular

            return solve_triangular(R, Q.T @ b)
    return np.linalg.lstsq(A, b, rcond=None)[0]


def free_steps(mission: Mission) -> np.ndarray:
    """The steps k whose waypoint z_k the attacker chooses: 1..N-1, with 0 when it enters on a segment and N when
    it ends in a region."""
    first = 0 if mission.entry is not None else 1
    last = mission.steps if mission.goal_region is not None else mission.steps - 1
    return np.arange(first, last + 1)


def waypoint_bounds(site: Site, free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The map's limits on every chosen waypoint, and the entry's box (mission.start_box) on z_0 (x's, then y's)."""
    x0, x1, y0, y1 = site.bounds
    lo = np.column_stack([np.full(len(free), x0), np.full(len(free), y0)])
    hi = np.column_stack([np.full(len(free), x1), np.full(len(free), y1)])
    if free[0] == 0:
        lo[0], hi[0] = site.mission.start_box()
    return lo.T.ravel(), hi.T.ravel()


def checked_point_map(site: Site) -> tuple[np.ndarray, np.ndarray]:
    """The points kept clear of buildings as linear maps of the waypoints the attacker chooses (free_steps).

    Returns T (P, F) and offsets (P, 2) with points = T @ Z + offsets (Z one coordinate column of the F chosen
    waypoints): those waypoints, then n = ceil(v_max dt / (2 clearance)) evenly spaced points inside every
    segment z_k -> z_{k+1}, k = 0..N-1 (a fixed z_0 = start or z_N = goal enters through the offsets). With n
    interior points every point of a segment of length L is within L / (2 (n + 1)) of a checked one,
    so that n keeps the whole segment outside the buildings.
    """
    m = site.mission
    N = m.steps
    reach = m.max_speed * m.dt
    n_inner = max(1, math.ceil(reach / (2.0 * m.clearance))) if m.clearance > 0 else 1
    free = free_steps(m)
    column = {int(k): i for i, k in enumerate(free)}
    fixed = {k: p for k, p in ((0, m.start), (N, m.goal)) if k not in column}
    rows, offsets = [], []

    def add(weights: dict[int, float]) -> None:
        row, off = np.zeros(len(free)), np.zeros(2)
        for k, w in weights.items():
            if k in fixed:
                off += w * fixed[k]
            else:
                row[column[k]] += w
        rows.append(row)
        offsets.append(off)

    for k in free:
        add({int(k): 1.0})
    for i in range(n_inner):
        f = (i + 1.0) / (n_inner + 1.0)
        for k in range(N):
            add({k: 1.0 - f, k + 1: f})
    return np.array(rows), np.array(offsets)


def path_collisions(path: np.ndarray, site: Site) -> list[tuple[int, str]]:
    """Segments (index k of z_k -> z_{k+1}) that enter a building, checked exactly."""
    hits = [(int(k), b.id) for b in site.buildings
            for k in np.flatnonzero(segments_hit_building(path[:-1], path[1:], b))]
    return sorted(hits, key=lambda hit: hit[0])


def max_speed_violation(path: np.ndarray, site: Site) -> float:
    """Largest step speed above v_max [m/s] (0 when the path respects the limit)."""
    speeds = np.linalg.norm(np.diff(path, axis=0), axis=1) / site.mission.dt
    return float(max(0.0, np.max(speeds) - site.mission.max_speed))
