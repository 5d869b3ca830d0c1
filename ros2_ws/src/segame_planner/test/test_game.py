"""The bilevel solve on the case study, its JSON, the CLI, and an independent recomputation of P_d."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest
import yaml
from segame_planner.attacker import NlpResult
from segame_planner.bilevel import GameSolver, SolveRun, solve_game, straight_path
from segame_planner.options import SolverOptions, parse_options
from segame_planner.records import CONVERGED, LIMIT_CYCLE, PlayedRound, RoundRecord
from segame_planner.site import SiteError, bundled_site, load_site
from segame_planner.solution_io import solution_to_dict
from segame_testing.independent_attacker import lattice_attacker, step_probability

# A Monte Carlo site (and seed) that does not settle in 8 rounds of one start at the default tolerance
# (the tests below check that it still does not)
UNSETTLED_SITE = 24
# Another, whose highest local attacker value is not its last round's (site 24's is, since mounts sit on the walls)
EARLIER_BEST_SITE = 25


@pytest.fixture(scope="module")
def solution():
    return solve_game(load_site(bundled_site("case_study")), SolverOptions(seed=0))


def test_case_study_converges_to_a_stationary_pair(solution):
    assert solution.status == CONVERGED
    assert max(solution.attacker_residual, solution.defender_residual) < solution.options.tolerance * solution.hazard
    last = solution.history[-1]
    assert last.defender_value == pytest.approx(solution.hazard)
    # the defender gains over its random start against the attacker's answer to it
    assert solution.history[0].defender_value > solution.history[0].attacker_value
    # the global attacker can only do as well or better than the local one (up to NLP noise)
    assert solution.global_detection_probability <= solution.detection_probability + 1e-6


def test_min_residual_predicts_convergence_at_a_looser_tolerance():
    """The run is deterministic: with delta just above a strict run's smallest residual it stops there."""
    site = load_site(bundled_site("case_study"))
    strict = solve_game(site, SolverOptions(seed=1, tolerance=1e-12, max_rounds=4, max_reinitializations=0,
                                            exploitability=False))
    assert strict.status != CONVERGED
    smallest = strict.min_relative_residual
    loose_tolerance = smallest * 1.001
    first = next(i for i, r in enumerate(strict.history) if r.valid and r.relative_residual < loose_tolerance)
    loose = solve_game(site, SolverOptions(seed=1, tolerance=loose_tolerance, max_rounds=4, max_reinitializations=0,
                                           exploitability=False))
    assert loose.status == CONVERGED
    assert loose.rounds == first + 1
    assert loose.hazard == pytest.approx(strict.history[first].defender_value, rel=1e-12)


def test_descent_start_settles_a_site_the_alternation_does_not():
    """The case study takes two rounds to settle; given one, the alternation stops unsettled, and the
    last-resort descent start after it converges."""
    site = load_site(bundled_site("case_study"))
    base = SolverOptions(seed=0, max_reinitializations=0, max_rounds=1, exploitability=False)
    without = solve_game(site, replace(base, descent_rounds=0))
    assert without.status != CONVERGED
    with_descent = solve_game(site, base)
    assert with_descent.status == CONVERGED
    assert with_descent.history[-1].restart == 1 and with_descent.reinitializations == 1
    assert with_descent.min_relative_residual < base.tolerance
    assert with_descent.rounds > without.rounds


def independent_detection_probability(doc: dict) -> float:
    """P_d from the JSON alone, through segame_testing/independent_attacker.py (no segame code):
    proves the file is complete."""
    times, pts = doc["path"]["times"], np.asarray(doc["path"]["waypoints"], dtype=float)
    J = -sum(math.log1p(-float(step_probability(pts[k, 0], pts[k, 1], times[k], doc))) for k in range(len(pts) - 1))
    return -math.expm1(-J)


def test_solution_json_recomputes_independently(solution, tmp_path):
    doc = json.loads(json.dumps(solution_to_dict(solution), allow_nan=False))
    assert independent_detection_probability(doc) == pytest.approx(solution.detection_probability, rel=1e-9)
    assert doc["result"]["status"] == CONVERGED and len(doc["path"]["times"]) == len(doc["path"]["waypoints"])


def test_bad_options_name_the_field():
    with pytest.raises(SiteError) as err:
        parse_options({"initializer": "magic"})
    assert err.value.field == "options.initializer"
    with pytest.raises(SiteError) as err:
        parse_options({"max_rounds": -2})
    assert err.value.field == "options.max_rounds"
    with pytest.raises(SiteError) as err:
        parse_options({"tolerence": 1e-3})
    assert err.value.field == "options.tolerence"


def test_solver_failure_reports_status_and_no_nan():
    """One IPOPT iteration cannot converge: the status says so and every number is finite."""
    sol = solve_game(load_site(bundled_site("case_study")),
                     SolverOptions(ipopt_max_iterations=1, max_rounds=2, max_reinitializations=0))
    assert sol.status != CONVERGED
    assert sol.status_text
    doc = solution_to_dict(sol)
    json.dumps(doc, allow_nan=False)
    assert np.all(np.isfinite(sol.path)) and np.all(np.isfinite(sol.positions))


def test_robust_placement_holds_against_an_independent_global_attacker():
    """The README's claim, checked by an attacker that shares no code with the solver: the robust
    placement raises the best attacker's P_d over the LNE placement by at least 30% (README: +35%)."""
    path = bundled_site("case_study")
    sol = solve_game(load_site(path), SolverOptions(seed=0, robust_rounds=6))
    site_doc = yaml.safe_load(path.read_text())
    lne = lattice_attacker(site_doc, solution_to_dict(sol))
    robust = lattice_attacker(site_doc, solution_to_dict(sol.robust_plan()))
    assert robust >= 1.30 * lne, f"robust placement {robust:.4f} vs LNE placement {lne:.4f}"
    # and the solver's own global attacker finds what the exhaustive lattice finds (within lattice error)
    assert sol.global_detection_probability == pytest.approx(lne, abs=0.01)
    assert sol.robust.detection_probability == pytest.approx(robust, abs=0.01)


def test_unconverged_solution_reports_one_pair():
    """Without a stationary pair, J_A* and the returned P_d describe the same pair: the best answer seen
    and the placement it answered (a Table II row must not mix two rounds)."""
    from segame_planner.montecarlo.scenario import scenario

    options = SolverOptions(seed=EARLIER_BEST_SITE, max_rounds=8, max_reinitializations=0, descent_rounds=0,
                            exploitability=False)
    sol = solve_game(scenario(EARLIER_BEST_SITE), options)  # does not settle (asserted below)
    assert sol.status != CONVERGED
    best = max((r for r in sol.history if r.valid), key=lambda r: r.attacker_value)
    assert sol.returned_round is best
    assert sol.attacker_value == pytest.approx(sol.hazard, rel=1e-12)
    assert best is not sol.history[-1]  # the last round is not the best: J_A* from it would mix two pairs


UNSETTLED_OPTIONS = SolverOptions(seed=UNSETTLED_SITE, max_rounds=8, max_reinitializations=1, descent_rounds=0,
                                  unconverged_robust_rounds=0)


@pytest.fixture(scope="module")
def unsettled():
    """The unsettled site solved without the double-oracle placement, and the exhaustive lattice attacker's
    P_d against its placement (the two tests below read both; neither changes them)."""
    from segame_planner.montecarlo.scenario import scenario, scenario_dict

    sol = solve_game(scenario(UNSETTLED_SITE), UNSETTLED_OPTIONS)
    return sol, lattice_attacker(scenario_dict(UNSETTLED_SITE), solution_to_dict(sol), moves_per_step=5)


def test_unconverged_solution_reports_a_security_level(unsettled):
    """Without a stationary pair the reported P_d is what the returned placement guarantees: the global
    attacker's path against it, which an exhaustive lattice written apart does not beat (beyond its
    lattice error), and not the highest local attacker value seen (which it may be far below)."""
    sol, independent = unsettled
    assert sol.status != CONVERGED
    assert sol.detection_probability == pytest.approx(sol.global_detection_probability, rel=1e-12)
    assert sol.exploitability == pytest.approx(0.0, abs=1e-12)
    assert "security level" in sol.status_text
    assert independent >= sol.detection_probability - 0.005
    local = max(r.attacker_value for r in sol.history if r.valid)
    assert sol.hazard <= local + 1e-9


def test_unconverged_solution_returns_the_robust_placement_when_it_is_more_secure(unsettled):
    """Without a stationary pair the double-oracle placement runs by default and is returned when its security
    level is higher; an exhaustive lattice written apart finds it more secure too (beyond its lattice error)."""
    from segame_planner.montecarlo.scenario import scenario, scenario_dict

    candidate, candidate_independent = unsettled
    sol = solve_game(scenario(UNSETTLED_SITE), replace(UNSETTLED_OPTIONS, unconverged_robust_rounds=6))
    assert sol.status == candidate.status != CONVERGED
    assert sol.robust is not None and sol.robust.start_detection_probability == pytest.approx(
        candidate.detection_probability, rel=1e-12)
    assert sol.detection_probability == pytest.approx(sol.robust.detection_probability, rel=1e-12)
    assert sol.detection_probability > candidate.detection_probability + 0.005  # the case this test is about
    assert np.array_equal(sol.positions, sol.robust.positions) and "robust placement" in sol.status_text
    assert (sol.attacker_residual, sol.defender_residual) != (candidate.attacker_residual, candidate.defender_residual)
    site_doc = scenario_dict(UNSETTLED_SITE)
    independent = lattice_attacker(site_doc, solution_to_dict(sol), moves_per_step=5)
    assert independent >= sol.detection_probability - 0.005
    assert independent > candidate_independent


def test_limit_cycle_is_seen_across_a_round_that_raised_the_damping():
    """A 2-cycle whose first half falls on the round where the proximal weight was raised is still a cycle."""
    site = load_site(bundled_site("case_study"))
    options = SolverOptions(stall_rounds=2, max_rounds=8, exploitability=False)
    solver = GameSolver(site, options)
    d0 = np.zeros((len(site.sensors), 2))
    placements = [d0 + c for c in (1.0, 2.0, 3.0, 4.0, 3.0, 4.0, 3.0, 4.0)]
    residuals = [1.0, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1]  # stalls at round 4: damping raised there
    path = straight_path(site)
    rhos = []

    def scripted_round(run, a, d, *, restart, round_index, attacker_rho=0.0, defender_rho=0.0, first_round=False):
        rhos.append(attacker_rho)
        r = residuals[round_index - 1]
        record = RoundRecord(restart, round_index, 1.0, 1.0, r, r, 1, 1, 0.0, 0.0, valid=False)
        run.record(record)
        result = NlpResult(solution=path, hazard=1.0, success=True, status="ok", iterations=1, seconds=0.0)
        return PlayedRound(record, path, d, placements[round_index - 1], result, result, True)

    solver.play_round = scripted_round
    outcome = solver.alternate(SolveRun(np.random.default_rng(0)), 0, path, d0)
    assert rhos[4] > 0.0  # round 5 ran damped: the raise happened at round 4
    assert outcome.status == LIMIT_CYCLE and outcome.rounds == 5, outcome.text


def test_a_deadline_or_a_cancel_stops_the_solve_after_the_round_in_hand(solution):
    """Past its deadline (or cancelled from another thread) a solve begins no new round, start, descent or
    robust round, and returns the pair it has, with mounts on their walls and the reason in its text."""
    from segame_planner.mounts import BOUNDARY_TOLERANCE, boundary_gaps

    site = load_site(bundled_site("case_study"))
    sol = solve_game(site, SolverOptions(deadline=1e-6, exploitability=False))
    assert sol.status != CONVERGED and sol.rounds == 1 and "deadline of 1e-06 s passed" in sol.status_text
    assert sol.robust is None and np.max(boundary_gaps(site, sol.positions)) <= BOUNDARY_TOLERANCE
    solver = GameSolver(site, SolverOptions(exploitability=False))
    solver.cancelled = True
    cancelled = solver.solve()
    assert cancelled.rounds == 1 and "cancelled before round 2" in cancelled.status_text
    assert solution.rounds > 1  # without either (the module's solve, the same options), the case study takes more
