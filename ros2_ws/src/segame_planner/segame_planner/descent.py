"""The last start: a monotone descent of phi(a) = J(a, BR_D(a)), the hazard with the sensors adapting.

Each round the attacker answers the current placement with a proximal weight rho and the
defender answers exactly (its NLP from the current placement); the pair is kept only if phi
fell, else rho grows x4 (a trust region on the attacker's step). phi cannot return to an earlier
value, so this start cannot cycle; where phi is smooth its stationary points are equilibria
(Danskin: grad phi = grad_a J at the defender's answer). It stops at a kink, where a sensor's best
mount jumps, once rho exceeds DESCENT_RHO_LIMIT.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .model import cumulative_hazard
from .records import CONVERGED, LIMIT_CYCLE, SecurityLevel, StartOutcome

if TYPE_CHECKING:
    from .bilevel import GameSolver, SolveRun

DESCENT_RHO_LIMIT = 10.0  # [1/m^2] a descent start whose proximal weight passes this sits at a kink of phi


def descent_start(solver: GameSolver, run: SolveRun, positions: np.ndarray, restart: int) -> StartOutcome:
    """Descend phi from the attacker's answer to `positions` and the defender's answer to that path."""
    o = solver.options
    a = solver.attacker_best_response(positions, None, run.rng).solution
    d = solver.defender_response(a, positions, first_round=True).solution
    phi = cumulative_hazard(a, d, solver.site, solver.consts)
    rho = 0.0
    best: SecurityLevel | None = None
    for k in range(1, o.descent_rounds + 1):
        if k > 1 and solver.no_new_round():
            return StartOutcome(None, best, k - 1, LIMIT_CYCLE, "", a, d)
        rnd = solver.play_round(run, a, d, restart=restart, round_index=k, attacker_rho=rho)
        if rho == 0.0:  # only an undamped answer measures the placement's security level
            security = rnd.security()
            best = security.better(best) if security else best
        if rnd.converged(o.tolerance):
            return StartOutcome(rnd, best, k, CONVERGED, "", rnd.path, rnd.positions)
        if rnd.record.valid and rnd.record.defender_value < phi:
            a, d, phi = rnd.path, rnd.positions, rnd.record.defender_value
            rho = 0.0 if rho <= o.proximal_start else rho / 2.0
        else:
            rho = o.proximal_start if rho == 0.0 else 4.0 * rho
            if rho > DESCENT_RHO_LIMIT:
                return StartOutcome(None, best, k, LIMIT_CYCLE, "", a, d)
    return StartOutcome(None, best, o.descent_rounds, LIMIT_CYCLE, "", a, d)
