"""Alg. 1's inner loop on a placement that stands still: the defender's answer is the placement it answered (a
mount held at a vertex of its polygon, or by a mounting rule), while the attacker's answers still converge.

That is not a revisited placement (a cycle): the start must run on to the stationary pair. And the attacker's
answer to a placement that stood still is undamped, since a proximal term there only slows it.
"""

from __future__ import annotations

import numpy as np
from segame_planner.attacker import NlpResult
from segame_planner.bilevel import GameSolver, SolveRun
from segame_planner.options import SolverOptions
from segame_planner.records import CONVERGED, PlayedRound, RoundRecord
from segame_planner.site import bundled_site, load_site


class StandingDefender(GameSolver):
    """Rounds scripted from the real solver's site: the defender keeps the placement; the attacker's residual
    halves per undamped answer and stays put when damped (a proximal step that makes no progress)."""

    def __init__(self, site, options) -> None:
        super().__init__(site, options)
        self.attacker_weights: list[float] = []
        self.attacker_residual = 1e-2

    def play_round(self, run, path, positions, *, restart, round_index, attacker_rho=0.0, defender_rho=0.0,
                   first_round=False):
        self.attacker_weights.append(attacker_rho)
        if attacker_rho == 0.0:
            self.attacker_residual *= 0.5
        record = RoundRecord(restart, round_index, 0.1, 0.1, self.attacker_residual, 0.0, 1, 1, 0.0, 0.0)
        run.record(record)
        answer = NlpResult(positions.copy(), 0.1, True, "Solve_Succeeded", 1, 0.0)
        return PlayedRound(record, path, positions, positions.copy(), answer, answer, True)


def test_a_placement_that_stands_still_is_no_cycle_and_its_attacker_is_undamped():
    site = load_site(bundled_site("case_study"))
    options = SolverOptions(max_rounds=40, tolerance=1e-4)
    solver = StandingDefender(site, options)
    path = np.linspace(site.mission.start, site.mission.goal, site.mission.steps + 1)
    positions = np.array([site.building(s.building).vertices[0] for s in site.sensors], dtype=float)
    outcome = solver.alternate(SolveRun(np.random.default_rng(0)), 0, path, positions)
    assert outcome.status == CONVERGED, outcome.text
    assert all(w == 0.0 for w in solver.attacker_weights[1:]), solver.attacker_weights
    # 1e-2 halved per round to below 1e-4 * J_D = 1e-5: ten rounds
    assert outcome.rounds == int(np.ceil(np.log2(1e-2 / 1e-5)))
