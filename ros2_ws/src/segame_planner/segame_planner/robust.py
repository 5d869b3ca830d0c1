"""Robust placement: maximise the global attacker's best response, not the local equilibrium value.

A local Nash equilibrium can be exploitable: the global attacker (grid search + NLP) may find a
route class the local one never tried. This double-oracle refinement (beyond the paper) keeps a
set of attacker paths, starting with the LNE path and the global attacker's answer to d*, and
alternates:
  d <- argmax_d min_i J(a_i, d)      (epigraph NLP: max t s.t. J(a_i, d) >= t, R(x_j) = 0)
  a <- global attacker against d     (added to the set unless it is no better than the set)
It stops when the global attacker finds nothing below the set's minimum (the placement is then
optimal against every path in the set, and no cheaper path exists to the oracle's knowledge), when the
best level seen is within ROBUST_SETTLED of the set's value (below), or after `rounds`. The set's value at a
round's placement, min_i J(a_i, d), is the epigraph NLP's t there: against the whole set no placement the NLP
reaches holds more, and a larger set can only lower it, so the least of these over the rounds bounds what the
rounds can still find (up to the NLP's local optima), and a best level within the tolerance of it has settled.
The placement with the highest security level seen, P_d(global attacker vs d), is returned with that attacker path.
Each NLP placement is snapped onto the polygons (mounts.py) before the oracle answers it, so every level is measured
at mounts on their walls.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import mounting
from .attacker import ipopt_options, occluded_terms, path_hazard_expression
from .defender import mount_residuals, placement_bounds
from .model import cumulative_hazard, detection_probability, has_schedules, mounts_of
from .mounts import check_on_boundary, snap_to_boundary
from .schedules import ScheduleVariables, project_schedules, with_schedules
from .site import Site

# IPOPT iterations of one robust NLP solve: on tuning site 9001 with occlusion they took 34-111; on 9003 and 9004
# a few ran on for 5-9 s of CPU (several times the others); a placement stopped at the cap is on the walls after the
# snap, and the oracle measures its level before it can count
ROBUST_MAX_ITERATIONS = 150
# The rounds stop once the best security level (P_d) is this close, relative, to the least set value (P_d) of the
# rounds: what is left to gain is below it. Occluded, on tuning sites 9001-9009 it ends 9001 after round 3 of 6 (best
# 0.0383, against 0.0385 after all six) and 9004 in its last; on the others the gap stays at 0.16 or more
ROBUST_SETTLED = 0.10


@dataclass
class RobustResult:
    positions: np.ndarray  # (M, 2) [m], or (M, 6) with the schedules the defender chose (model.py)
    path: np.ndarray  # the global attacker's best response to `positions` (N+1, 2) [m]
    hazard: float  # J of that pair = the placement's security level [-]
    detection_probability: float  # [-]
    start_detection_probability: float  # security level of the LNE placement, for comparison [-]
    rounds: int
    paths: int  # attacker paths in the final set
    seconds: float
    levels: tuple[float, ...] = ()  # P_d of the global attacker against each round's placement, in order [-]
    # P_d of the least set value over the rounds, the most more rounds could reach (the round's level when the oracle
    # found no cheaper path) [-]
    bound: float = 1.0
    stop: str = ""  # why the rounds ended (settled, no cheaper path, the rounds or the deadline spent, a failure)
    mission: int = 0  # of several missions (entries.py): the one `path` flies
    mission_detection_probabilities: tuple[float, ...] = ()  # of several: the global attacker's P_d on each [-]


@dataclass(frozen=True)
class RobustStep:
    positions: np.ndarray  # (M, 2) [m]
    success: bool
    status: str  # IPOPT's return status


class RobustDefenderNlp:
    """max t subject to J(a_i, X) >= t for up to `slots` parameter paths and R(x_j) = 0.

    Slots beyond the paths in use get infinite bounds, which IPOPT drops from the problem: no
    duplicated rows, so the active constraints keep independent gradients (LICQ). The placement has
    the defender NLP's box bounds, which keep IPOPT's trial steps near the buildings.
    """

    def __init__(self, site: Site, slots: int, tolerance: float = 1e-8, max_iterations: int = 500,
                 objective_scale: float = 10.0, closed_form: bool = True,
                 placement: tuple[ca.MX, list] | None = None) -> None:
        """`placement`: the placement's symbol and its mount residuals (placement_symbols), shared by the NLPs of
        one robust stage: building the residuals' graph is most of an NLP's build, and the graph is the same."""
        N, M = site.mission.steps, len(site.sensors)
        X, R = placement if placement is not None else placement_symbols(site)
        t = ca.MX.sym("t")
        x = ca.vertcat(ca.vec(X), t)
        paths = [ca.MX.sym(f"A{i}", N + 1, 2) for i in range(slots)]
        # with occlusion, each J(a_i, X) and its derivatives come in closed form, as in the defender NLP (not
        # CasADi's symbolic graph of the occluded J, once per slot);
        # one set of terms per slot, each keeping its last evaluation, so IPOPT's value, Jacobian and Hessian
        # requests at one iterate cost one evaluation per slot. CasADi holds the callbacks by reference only:
        # they must live as long as the solver.
        self._terms = [occluded_terms(site, "sensors") if closed_form else None for _ in range(slots)]
        terms = self._terms[0]
        # the defender choosing the schedules: they are variables here too, with their limits (schedules.py)
        self.schedules = ScheduleVariables(site) if site.schedules.optimise else None
        if self.schedules is not None:
            x = ca.vertcat(ca.vec(X), self.schedules.vector, t)
            values = [self.schedules.hazard(P, X) for P in paths]
        else:
            values = ([path_hazard_expression(P[:N, 0], P[:N, 1], X, site) for P in paths] if terms is None else
                      [slot.objective(ca.vec(X), ca.vec(P)) for slot, P in zip(self._terms, paths, strict=True)])
        g = ca.vertcat(*[v - t for v in values], *R)
        self._limit_bounds = (np.zeros(0), np.zeros(0))
        if self.schedules is not None:
            limits, low, high = self.schedules.constraints(X)
            g = ca.vertcat(g, limits)
            self._limit_bounds = (low, high)
        p = ca.vertcat(*[ca.vec(P) for P in paths])
        options = ipopt_options(tolerance, max_iterations)
        if self.schedules is not None:  # J's kinks in the schedules (schedule_defender.py): stop near one
            from .schedule_defender import SCHEDULE_ACCEPTABLE, SCHEDULE_MAX_ITERATIONS

            options.update({"ipopt.acceptable_tol": SCHEDULE_ACCEPTABLE, "ipopt.acceptable_iter": 5,
                            "ipopt.max_iter": min(max_iterations, SCHEDULE_MAX_ITERATIONS)})
        self.constraints = ca.Function("robust_g", [x, p], [g])
        self.lagrangian_hessian: ca.Function | None = None  # the closed form's (upper triangle), when it is used
        if terms is not None:
            lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", slots + M)
            H = ca.hessian(ca.dot(lam_g[slots:], ca.vertcat(*R)), x)[0]
            for i, (slot, P) in enumerate(zip(self._terms, paths, strict=True)):  # g_i = J(a_i, X) - t: J's blocks
                H = H + lam_g[i] * ca.diagcat(slot.hessian_blocks(ca.vec(X), ca.vec(P)), ca.MX(1, 1))
            self.lagrangian_hessian = ca.Function("robust_hess_l", [x, p, lam_f, lam_g], [ca.triu(H)])
            options["hess_lag"] = self.lagrangian_hessian
        self._M, self._N, self.slots = M, N, slots
        lower, upper = placement_bounds(site)
        if self.schedules is not None:
            sched_lo, sched_hi = self.schedules.bounds()
            lower, upper = np.concatenate([lower, sched_lo]), np.concatenate([upper, sched_hi])
        self._lbx, self._ubx = np.append(lower, -np.inf), np.append(upper, np.inf)
        self._solver = ca.nlpsol("robust_defender", "ipopt", {"x": x, "p": p, "f": -objective_scale * t, "g": g},
                                 options)

    def solve(self, paths: list[np.ndarray], initial: np.ndarray, site: Site, least: float | None = None) -> RobustStep:
        """From `initial` with t at the least J(a_i, initial) over the paths: `least` when the caller has it (the
        same value; robust_placement measures every path at each placement it snaps), else evaluated here."""
        if not 1 <= len(paths) <= self.slots:
            raise ValueError(f"paths: {len(paths)} given, the NLP has room for 1..{self.slots}")
        unused = self.slots - len(paths)
        params = np.concatenate([p.T.ravel() for p in paths] + [np.zeros(2 * (self._N + 1) * unused)])
        if self.schedules is not None:
            initial = project_schedules(site, initial)
        t0 = min(cumulative_hazard(p, initial, site) for p in paths) if least is None else least
        variables = mounts_of(initial).T.ravel()
        if self.schedules is not None:
            variables = np.concatenate([variables, self.schedules.pack(initial)])
        x0 = np.clip(np.concatenate([variables, [t0]]), self._lbx, self._ubx)
        low, high = self._limit_bounds
        sol = self._solver(x0=x0, p=params, lbx=self._lbx, ubx=self._ubx,
                           lbg=np.concatenate([np.zeros(len(paths)), np.full(unused, -np.inf), np.zeros(self._M), low]),
                           ubg=np.concatenate([np.full(self.slots, np.inf), np.zeros(self._M), high]))
        stats = self._solver.stats()
        x = np.array(sol["x"]).ravel()
        mounts = x[:2 * self._M].reshape(2, self._M).T
        placement = mounts if self.schedules is None else self.schedules.unpack(x[2 * self._M:-1], mounts, initial)
        status = str(stats["return_status"])
        # stopped at the iteration cap (beside a kink of J in the schedules, or slow): still a placement, within every
        # limit once snapped, and the oracle measures its security level before it can count (robust_placement keeps
        # the best level seen)
        usable = bool(stats["success"]) or status == "Maximum_Iterations_Exceeded"
        return RobustStep(placement, usable, status)


def placement_symbols(site: Site) -> tuple[ca.MX, list]:
    """The placement X (M, 2) as a CasADi symbol and each mount's boundary residual R_j(X)."""
    X = ca.MX.sym("X", len(site.sensors), 2)
    return X, mount_residuals(X, site)


def robust_placement(solver, positions: np.ndarray, path: np.ndarray, global_path: np.ndarray,
                     rounds: int, more_paths: tuple[np.ndarray, ...] = (), settled: float = ROBUST_SETTLED
                     ) -> RobustResult:
    """Double-oracle refinement from the LNE pair; `solver` is the GameSolver (its global attacker), or the game of
    several missions (entries.MissionGame, whose oracle answers with the cheapest mission's path). `more_paths` join
    the set from the first round (the other missions' answers to `positions`); `settled` is the relative gap
    between the best level and the set's least value that ends the rounds (ROBUST_SETTLED; 0: never)."""
    t_start = time.perf_counter()
    site = solver.site
    # Without occlusion one NLP with room for every path (CasADi's graph of J is slow to build); with occlusion an
    # NLP of exactly as many slots as paths: a slot costs one closed-form evaluation per IPOPT iterate even when
    # unused, and building one of these NLPs is cheap. An occluded solve of tuning site 9002 spent 53 % of its
    # time in three robust NLP solves with 8 slots, 2-4 of them used (cProfile).
    nlps: dict[int, RobustDefenderNlp] = {}
    placement = placement_symbols(site)

    def nlp_for(paths_held: int) -> RobustDefenderNlp:
        slots = paths_held if site.model.occlusion and site.buildings else rounds + 2 + len(more_paths)
        if slots not in nlps:
            nlps[slots] = RobustDefenderNlp(site, slots=slots, tolerance=solver.options.ipopt_tolerance,
                                            max_iterations=min(solver.options.ipopt_max_iterations,
                                                               ROBUST_MAX_ITERATIONS), placement=placement)
        return nlps[slots]

    paths = [path, global_path, *more_paths]
    start_level = cumulative_hazard(global_path, positions, site)
    best = (start_level, positions, global_path)
    d = positions
    least = min(cumulative_hazard(p, positions, site) for p in paths)  # the set's value at d: the NLP's first t
    done = 0
    levels: list[float] = []
    bound = np.inf  # the least set value of the rounds [-]
    stop = f"{rounds} rounds spent"
    while done < rounds:
        if solver.past_deadline():
            stop = f"deadline passed after {done} rounds"
            break
        done += 1
        step = nlp_for(len(paths)).solve(paths, d, site, least)
        if not step.success or not np.all(np.isfinite(step.positions)):
            stop = f"robust NLP: {step.status} in round {done}"
            break
        d = mounting.enforce(site, snap_to_boundary(site, mounts_of(step.positions)))  # on the walls, by the rules
        if has_schedules(step.positions):  # each schedule within its limits at its mount there
            d = project_schedules(site, with_schedules(d, step.positions[:, 2:]))
        g = solver.global_attacker(d)
        if not g.success:
            stop = f"global attacker: {g.status} in round {done}"
            break
        level = cumulative_hazard(g.solution, d, site)
        levels.append(detection_probability(level))
        if level > best[0]:
            best = (level, d.copy(), g.solution)
        set_min = min(cumulative_hazard(p, d, site) for p in paths)
        if level >= set_min - 1e-6 * max(set_min, 1e-12):
            stop = f"no path cheaper than the set's in round {done}"  # d is robust against the oracle
            bound = level  # the set's value is reached: more paths would not change it
            break
        bound = min(bound, set_min)
        best_p, bound_p = detection_probability(best[0]), detection_probability(bound)
        if best_p >= (1.0 - settled) * bound_p:
            stop = (f"settled in round {done}: best P_d {best_p:.4f} within {settled:.0%} of the set's least value "
                    f"{bound_p:.4f}")
            break
        paths.append(g.solution)
        least = min(set_min, level)
    level, d_best, g_best = best
    check_on_boundary(site, d_best, "robust placement")
    return RobustResult(positions=d_best, path=g_best, hazard=level, detection_probability=detection_probability(level),
                        start_detection_probability=detection_probability(start_level), rounds=done,
                        paths=len(paths), seconds=time.perf_counter() - t_start, levels=tuple(levels),
                        bound=detection_probability(bound) if np.isfinite(bound) else 1.0, stop=stop)
