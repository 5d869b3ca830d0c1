"""Defender best response (paper eq. 22): sensors slide on building boundaries (eq. 21), IPOPT via CasADi.

Two solvers that check each other:
- an exact 1-D scan: J separates over sensors once the path is fixed, so each sensor's best
  mount is found independently by evaluating its hazard at `scan_points` spaced along its
  building's perimeter (global on that resolution);
- the paper's NLP: maximise J over all positions subject to the log-sum-exp boundary residual
  R(x_j) = 0, started from the scan. The half-space constraints A x <= b of the paper are left
  out: they are implied by R = 0 and keeping both made IPOPT degenerate.
Both end on the polygon itself (mounts.py): R = 0 cuts the corners, and a mount belongs on the wall.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from . import mounting
from .attacker import NlpResult, ipopt_options, occluded_terms, path_hazard_expression
from .model import (
    boundary_residual,
    cumulative_hazard,
    has_schedules,
    headings,
    mounts_of,
    placement_constants,
    sensor_constants,
    sensor_hazard,
    sight_line_visibility_near,
)
from .mounts import boundary_gaps, boundary_stationarity, on_boundary
from .nlp_cache import kept_functions
from .site import Site


def perimeter_points(site: Site, building_index: int, count: int) -> np.ndarray:
    """`count` points evenly spaced along the building's perimeter (on its edges) [m]."""
    b = site.buildings[building_index]
    return b.point_at(np.linspace(0.0, b.perimeter, count, endpoint=False))


def sensor_candidates(site: Site, count: int) -> list[np.ndarray]:
    """For each sensor, `count` candidate mounts on its building's boundary (shared per building)."""
    per_building: dict[str, np.ndarray] = {}
    ids = [b.id for b in site.buildings]
    out = []
    for s in site.sensors:
        if s.building not in per_building:
            per_building[s.building] = perimeter_points(site, ids.index(s.building), count)
        out.append(per_building[s.building])
    return out


def random_placement(site: Site, rng: np.random.Generator) -> np.ndarray:
    """Each sensor at a uniformly random point of its building's perimeter: (M, 2) [m]; with the site's schedules
    (projected onto their limits there) when the defender chooses them: (M, 6)."""
    out = np.zeros((len(site.sensors), 2))
    for j, s in enumerate(site.sensors):
        b = site.building(s.building)
        out[j] = b.point_at(np.array([rng.uniform(0.0, b.perimeter)]))[0]
    return with_site_schedules(site, mounting.enforce(site, out))


def initial_placement(site: Site, rng: np.random.Generator) -> np.ndarray:
    """The site's given mounts where present, random boundary points elsewhere (with schedules as above)."""
    out = mounts_of(random_placement(site, rng))
    for j, s in enumerate(site.sensors):
        if s.initial_position is not None:
            b = site.building(s.building)
            out[j] = b.nearest_on_boundary(np.array(s.initial_position))[0]
    return with_site_schedules(site, mounting.enforce(site, out))


def with_site_schedules(site: Site, mounts: np.ndarray) -> np.ndarray:
    """The mounts as the placement the defender plays: with schedules (schedules.py) when it chooses them."""
    from .schedules import initial_schedules, optimised

    return initial_schedules(site, mounts) if optimised(site) else mounts


def make_defender_nlp(site: Site, tolerance: float = 1e-8, max_iterations: int = 500):
    """The defender NLP of the site: over mounts, or over mounts and schedules (schedule_defender.py)."""
    from .schedules import optimised

    if optimised(site):
        from .schedule_defender import ScheduleDefenderNlp

        return ScheduleDefenderNlp(site, tolerance, max_iterations)
    return DefenderNlp(site, tolerance, max_iterations)


def scan_best_response(site: Site, path: np.ndarray, scan_points: int = 1000,
                       placement: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Per-sensor argmax of J_j over perimeter samples; returns positions (M, 2) and total J [-], at the
    schedules `placement` carries (if it does), else the site's.

    The candidates are shared per building, and so is the occlusion factor of their sight lines (it depends
    on the geometry only): it is computed once per building.
    """
    consts = sensor_constants(site)
    if placement is not None:
        consts = placement_constants(consts, placement)
    times = site.mission.step_times[:-1]
    cos_h, sin_h = headings(consts, times)
    zx, zy = path[:-1, 0][None, :], path[:-1, 1][None, :]
    best = np.zeros((len(site.sensors), 2))
    total = 0.0
    visibility: dict[str, np.ndarray] = {}
    for j, (sensor, cand) in enumerate(zip(site.sensors, sensor_candidates(site, scan_points), strict=True)):
        sx, sy = cand[:, 0:1], cand[:, 1:2]
        if site.model.occlusion and sensor.building not in visibility:
            visibility[sensor.building] = sight_line_visibility_near(sx, sy, zx, zy, site.buildings, site.model)
        h = sensor_hazard(zx, zy, sx, sy, cos_h[j][None, :], sin_h[j][None, :], j, consts, site,
                          visibility=visibility.get(sensor.building)).sum(axis=1)
        i = int(np.argmax(h))
        best[j] = cand[i]
        total += float(h[i])
    return best, total


def mount_residuals(X, site: Site) -> list:
    """The boundary residual R_j (eq. 21's smoothed polygon boundary) of each sensor's mount row X[j] (CasADi)."""
    eps = site.model.boundary_epsilon
    return [boundary_residual(X[j, 0], X[j, 1], site.building(s.building), eps, ca) for j, s in enumerate(site.sensors)]


def placement_bounds(site: Site) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds of a placement (x of all sensors, then y): each building's box grown by 4 eps [m].

    Never active, since R = 0 lies inside the polygon (within eps ln F of its edges), but they keep
    IPOPT's trial steps near the building; a step thousands of metres away overflows the hazard to NaN.
    """
    margin = 4.0 * site.model.boundary_epsilon
    boxes = [site.building(s.building).vertices for s in site.sensors]
    lower = np.array([v.min(axis=0) - margin for v in boxes])
    upper = np.array([v.max(axis=0) + margin for v in boxes])
    return lower.T.ravel(), upper.T.ravel()


class DefenderNlp:
    """IPOPT defender best response for one site; parameters = the attacker path."""

    def __init__(self, site: Site, tolerance: float = 1e-8, max_iterations: int = 500,
                 objective_scale: float = 10.0) -> None:
        self.site = site
        self.consts = sensor_constants(site)
        # with occlusion, J and its derivatives come in closed form (hazard_jets.py), as in the attacker
        self._terms = occluded_terms(site, "sensors")
        arguments = (site, tolerance, max_iterations, objective_scale)
        functions = (self._functions(*arguments) if self._terms is not None else
                     kept_functions("defender", arguments, lambda: self._functions(*arguments)))
        self._solver, self._grad = functions["solver"], functions["gradient"]
        self._M = len(site.sensors)
        self._lbx, self._ubx = placement_bounds(site)

    def _functions(self, site: Site, tolerance: float, max_iterations: int,
                   objective_scale: float) -> dict[str, ca.Function]:
        """The NLP's CasADi functions: the IPOPT solver and grad J in the mounts."""
        N, M = site.mission.steps, len(site.sensors)
        X = ca.MX.sym("X", M, 2)
        Zp = ca.MX.sym("Zp", N + 1, 2)
        x = ca.vec(X)
        J = path_hazard_expression(Zp[:N, 0], Zp[:N, 1], X, site) if self._terms is None else self._terms.objective(
            x, ca.vec(Zp))
        R = ca.vertcat(*mount_residuals(X, site))
        X_prev = ca.MX.sym("X_prev", M, 2)
        rho = ca.MX.sym("rho")
        proximal = 0.5 * rho * ca.sumsqr(X - X_prev)  # damping; zero at a fixed point
        p = ca.vertcat(ca.vec(Zp), ca.vec(X_prev), rho)
        options = ipopt_options(tolerance, max_iterations)
        if self._terms is not None:
            lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", M)
            H = ca.hessian(ca.dot(lam_g, R), x)[0] - (lam_f * objective_scale) * (
                self._terms.hessian_blocks(x, ca.vec(Zp)) - rho * ca.MX.eye(x.shape[0]))
            options["hess_lag"] = ca.Function("defender_hess_l", [x, p, lam_f, lam_g], [ca.triu(H)])
        solver = ca.nlpsol("defender", "ipopt", {"x": x, "p": p, "f": -objective_scale * (J - proximal), "g": R},
                           options)
        return {"solver": solver, "gradient": ca.Function("defender_grad", [x, ca.vec(Zp)], [ca.gradient(J, x)])}

    def solve(self, path: np.ndarray, initial_positions: np.ndarray, proximal_weight: float = 0.0) -> NlpResult:
        """Best response from `initial_positions`, ending on the polygon (mounts.on_boundary); proximal_weight > 0
        [1/m^2] damps the move."""
        t0 = time.perf_counter()
        x0 = np.clip(initial_positions.T.ravel(), self._lbx, self._ubx)
        sol = self._solver(x0=x0, p=np.concatenate([path.T.ravel(), x0, [proximal_weight]]), lbx=self._lbx,
                           ubx=self._ubx, lbg=0.0, ubg=0.0)
        stats = self._solver.stats()
        positions = mounting.enforce(self.site, on_boundary(self.site, path, np.array(sol["x"]).reshape(2, self._M).T,
                                                            self.consts, lambda p: self.gradient(path, p)))
        return NlpResult(solution=positions, hazard=cumulative_hazard(path, positions, self.site),
                         success=bool(stats["success"]), status=str(stats["return_status"]),
                         iterations=int(stats["iter_count"]), seconds=time.perf_counter() - t0)

    def gradient(self, path: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """grad J with respect to each mount (M, 2) [1/m]."""
        return np.array(self._grad(positions.T.ravel(), path.T.ravel())).ravel().reshape(2, self._M).T

    def residual(self, path: np.ndarray, positions: np.ndarray) -> float:
        """First-order residual on the polygons [1/m]: the 2-norm of each mount's ascent along its boundary
        (mounts.boundary_stationarity), or the largest distance of a mount from its boundary."""
        along = boundary_stationarity(self.site, positions, self.gradient(path, positions))
        return max(float(np.linalg.norm(along)), float(np.max(boundary_gaps(self.site, positions))))


def defender_best_response(site: Site, path: np.ndarray, nlp: DefenderNlp, scan_points: int = 1000,
                           placement: np.ndarray | None = None) -> NlpResult:
    """Scan for the global per-sensor optimum, then polish with the NLP; keep the NLP only if valid.

    With schedules (`placement` carries the current ones): the mounts are scanned at the current schedules,
    then each schedule over its grid at its scanned mount (schedules.scan_schedules), then the joint NLP.
    """
    t0 = time.perf_counter()
    scan = mounting.enforce(site, scan_best_response(site, path, scan_points, placement)[0])  # the mounting rules
    if placement is not None and has_schedules(placement):
        from .schedules import scan_schedules, with_schedules

        scan = scan_schedules(site, path, with_schedules(scan, placement[:, 2:]))
    polished = nlp.solve(path, scan)
    scan_hazard = cumulative_hazard(path, scan, site)
    if polished.success and polished.hazard >= scan_hazard - 1e-9:
        polished.seconds = time.perf_counter() - t0
        return polished
    return NlpResult(solution=scan, hazard=scan_hazard, success=polished.success, status=polished.status,
                     iterations=polished.iterations, seconds=time.perf_counter() - t0)
