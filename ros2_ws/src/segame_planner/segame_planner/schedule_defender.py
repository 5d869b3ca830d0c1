"""The defender best response with the schedules as variables (schedules.py): mounts and sweeps in one NLP.

The same NLP as defender.DefenderNlp (max J subject to R(x_j) = 0, within the buildings' boxes), with each
directional sensor's (psi0, dpsi, T, phi) added, bounded by the pan-rate and wall limits. Its answer ends as
every defender answer does: the mounts on the polygon (mounts.on_boundary, at the answer's schedules) and
within the mounting rules; then each schedule is projected onto the exact wall rule at its final mount.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from . import mounting
from .attacker import NlpResult, ipopt_options
from .defender import mount_residuals, placement_bounds
from .model import (
    boundary_residual,
    cumulative_hazard,
    hazard_per_sensor,
    mounts_of,
    placement_constants,
    sensor_constants,
)
from .mounts import POLISH_SHIFT, boundary_gaps, boundary_stationarity, on_boundary, snap_to_boundary
from .schedules import ScheduleVariables, project_schedules, schedule_residual, with_schedules
from .site import Site

SCHEDULE_ACCEPTABLE = 1e-5  # IPOPT's acceptable_tol for the joint NLP (scaled objective 10 J) [-]
SCHEDULE_MAX_ITERATIONS = 150  # a solve stuck on a kink of J climbs no more after this many (case study: ~100)


class ScheduleDefenderNlp:
    """IPOPT defender best response over mounts and schedules for one site; parameters = the attacker path."""

    def __init__(self, site: Site, tolerance: float = 1e-8, max_iterations: int = 500,
                 objective_scale: float = 10.0) -> None:
        self.site = site
        self.consts = sensor_constants(site)
        N, M = site.mission.steps, len(site.sensors)
        X = ca.MX.sym("X", M, 2)
        Zp = ca.MX.sym("Zp", N + 1, 2)
        self.schedules = ScheduleVariables(site)
        x = ca.vertcat(ca.vec(X), self.schedules.vector)
        J = self.schedules.hazard(Zp, X)
        eps = site.model.boundary_epsilon
        R = ca.vertcat(*mount_residuals(X, site))
        limits, self._lower_limits, self._upper_limits = self.schedules.constraints(X)
        x_prev = ca.MX.sym("x_prev", x.shape[0])
        rho = ca.MX.sym("rho")
        proximal = 0.5 * rho * ca.sumsqr(x - x_prev)  # damping; zero at a fixed point
        p = ca.vertcat(ca.vec(Zp), x_prev, rho)
        options = ipopt_options(tolerance, min(max_iterations, SCHEDULE_MAX_ITERATIONS))
        # J has kinks in the phase and period wherever a step falls on a sweep's turning point (the triangle wave's
        # slope flips), so its maximum can sit on one, where the dual infeasibility never falls to 1e-9: IPOPT may
        # stop at an acceptable level (SCHEDULE_ACCEPTABLE, counted as success); the residual that decides
        # convergence of the game is the same one as ever (`residual`)
        options.update({"ipopt.acceptable_tol": SCHEDULE_ACCEPTABLE, "ipopt.acceptable_iter": 5})
        self._solver = ca.nlpsol("schedule_defender", "ipopt",
                                 {"x": x, "p": p, "f": -objective_scale * (J - proximal), "g": ca.vertcat(R, limits)},
                                 options)
        self._M = M
        mount_lo, mount_hi = placement_bounds(site)
        # a fixed sensor (already installed) keeps its mount in the NLP too, so its schedule is chosen for the wall
        # it is on; its R(x_j) = 0 row then holds at the value R has there (a vertex lies off R = 0)
        self._boundary_target = np.zeros(M)
        for j, position in mounting.site_rules(site).fixed.items():
            mount_lo[j], mount_lo[M + j] = position
            mount_hi[j], mount_hi[M + j] = position
            self._boundary_target[j] = float(boundary_residual(position[0], position[1],
                                                               site.building(site.sensors[j].building), eps))
        sched_lo, sched_hi = self.schedules.bounds()
        self._lbx, self._ubx = np.concatenate([mount_lo, sched_lo]), np.concatenate([mount_hi, sched_hi])
        self._grad = ca.Function("schedule_defender_grad", [x, ca.vec(Zp)], [ca.gradient(J, ca.vec(X))])

    def _pack(self, placement: np.ndarray) -> np.ndarray:
        return np.concatenate([mounts_of(placement).T.ravel(), self.schedules.pack(placement)])

    def solve(self, path: np.ndarray, initial_positions: np.ndarray, proximal_weight: float = 0.0) -> NlpResult:
        """Best response from the placement `initial_positions` (M, 6), ending on the polygon with every schedule
        within its limits there; proximal_weight > 0 damps the move (in metres, radians and seconds alike)."""
        t0 = time.perf_counter()
        start = project_schedules(self.site, initial_positions)
        x0 = np.clip(self._pack(start), self._lbx, self._ubx)
        sol = self._solver(x0=x0, p=np.concatenate([path.T.ravel(), x0, [proximal_weight]]), lbx=self._lbx,
                           ubx=self._ubx, lbg=np.concatenate([self._boundary_target, self._lower_limits]),
                           ubg=np.concatenate([self._boundary_target, self._upper_limits]))
        stats = self._solver.stats()
        x = np.array(sol["x"]).ravel()
        mounts = x[:2 * self._M].reshape(2, self._M).T
        answer = self.schedules.unpack(x[2 * self._M:], mounts, start)
        self.raw_answer = answer  # before the snap: tests check the NLP's own answer keeps the limits
        placement = self.finish(path, answer)
        hazard = cumulative_hazard(path, placement, self.site)
        status, success = str(stats["return_status"]), bool(stats["success"])
        if not success and status == "Maximum_Iterations_Exceeded" and hazard >= cumulative_hazard(
                path, start, self.site) - 1e-12:
            # stuck on a kink of J (a step on a turning point): the answer keeps every limit (finish) and is no
            # worse than the start, so it is a defender response; whether the pair is stationary is the residual's
            success, status = True, f"{status} (at a kink of J in the schedule, kept: no worse than its start)"
        return NlpResult(solution=placement, hazard=hazard, success=success, status=status,
                         iterations=int(stats["iter_count"]), seconds=time.perf_counter() - t0)

    def finish(self, path: np.ndarray, placement: np.ndarray) -> np.ndarray:
        """The mounts of `placement` onto the polygon (polished at its schedules) and into the mounting rules, then
        its schedules projected onto the limits at those mounts. A mount the snap moved (it sat on a rounded
        corner of R = 0, whose smoothed normal let its sweep look round the corner) is also tried at the vertex
        itself, whose cone is the wider one (schedules.wall_cone), and each sensor keeps the higher J."""
        site = self.site
        consts = placement_constants(self.consts, placement)
        sched = placement[:, 2:]
        raw = mounts_of(placement)
        mounts = on_boundary(site, path, raw, consts, lambda p: self.gradient(path, with_schedules(p, sched)))
        best = project_schedules(site, with_schedules(mounting.enforce(site, mounts), sched))
        movers = np.flatnonzero(np.linalg.norm(snap_to_boundary(site, raw) - raw, axis=1) > POLISH_SHIFT)
        if not len(movers):
            return best
        corner = best.copy()
        for j in movers:
            v = site.building(site.sensors[j].building).vertices
            corner[j] = np.concatenate([v[int(np.argmin(np.linalg.norm(v - raw[j], axis=1)))], sched[j]])
        corner = project_schedules(site, with_schedules(mounting.enforce(site, mounts_of(corner)), corner[:, 2:]))
        gain = (hazard_per_sensor(path, corner, site).sum(axis=1) - hazard_per_sensor(path, best, site).sum(axis=1))
        take = movers[gain[movers] > 0.0]
        best[take] = corner[take]
        return project_schedules(site, with_schedules(mounting.enforce(site, mounts_of(best)), best[:, 2:]))

    def gradient(self, path: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """grad J with respect to each mount (M, 2) at the placement's schedules [1/m]."""
        return np.array(self._grad(self._pack(positions), path.T.ravel())).ravel().reshape(2, self._M).T

    def residual(self, path: np.ndarray, positions: np.ndarray) -> float:
        """First-order residual of the placement: the mounts' along their boundaries (as defender.DefenderNlp), the
        schedules' against their active limits (schedules.schedule_residual), and the largest mount gap; the
        2-norm of the first two, or the gap when larger."""
        along = boundary_stationarity(self.site, mounts_of(positions), self.gradient(path, positions))
        stationarity = float(np.hypot(np.linalg.norm(along), schedule_residual(path, positions, self.site)))
        return max(stationarity, float(np.max(boundary_gaps(self.site, positions))))
