"""The robust placement's NLP with occlusion: its closed-form constraints and Hessian against CasADi's own."""

import gc

import casadi as ca
import numpy as np
import pytest
from segame_planner.defender import random_placement
from segame_planner.robust import RobustDefenderNlp, placement_symbols
from segame_planner.site import parse_site
from segame_testing.sites import tiny_site_dict


def occluded_tiny_site():
    doc = tiny_site_dict(steps=8)
    doc["model"] = {**doc["model"], "occlusion": True}
    return parse_site(doc)


def test_closed_form_robust_nlp_matches_casadi_derivatives():
    """Values, Jacobian and Lagrangian Hessian of J(a_i, X) - t >= 0 and R(x_j) = 0, at random points, against
    CasADi's automatic derivatives of model.py; and both NLPs reach the same placement."""
    site = occluded_tiny_site()
    slots = 3
    closed = RobustDefenderNlp(site, slots=slots, closed_form=True)
    automatic = RobustDefenderNlp(site, slots=slots, closed_form=False)
    assert closed.lagrangian_hessian is not None and automatic.lagrangian_hessian is None
    n_x = 2 * len(site.sensors) + 1
    x, p = ca.MX.sym("x", n_x), ca.MX.sym("p", 2 * (site.mission.steps + 1) * slots)
    lam = ca.MX.sym("lam", slots + len(site.sensors))
    g_auto = automatic.constraints(x, p)
    reference = ca.Function("ref", [x, p, lam], [g_auto, ca.jacobian(g_auto, x),
                                                 ca.triu(ca.hessian(ca.dot(lam, g_auto), x)[0])])
    g_closed = closed.constraints(x, p)
    tested = ca.Function("tested", [x, p], [g_closed, ca.jacobian(g_closed, x)])
    rng = np.random.default_rng(4)
    line = np.linspace(site.mission.start, site.mission.goal, site.mission.steps + 1)
    blocked_lines = 0
    unoccluded = RobustDefenderNlp(site.with_model(occlusion=False), slots).constraints
    for _ in range(4):
        positions = random_placement(site, rng)
        paths = [line + rng.normal(0.0, 2.5, line.shape) for _ in range(slots)]
        xv = np.concatenate([positions.T.ravel(), [0.1]])
        pv = np.concatenate([a.T.ravel() for a in paths])
        lv = rng.uniform(0.5, 2.0, slots + len(site.sensors))
        g_ref, jac_ref, hess_ref = (np.array(ca.densify(v)) for v in reference(xv, pv, lv))
        g_got, jac_got = (np.array(ca.densify(v)) for v in tested(xv, pv))
        hess_got = np.array(ca.densify(closed.lagrangian_hessian(xv, pv, 1.0, lv)))
        np.testing.assert_allclose(g_got, g_ref, rtol=0, atol=1e-12 * np.max(np.abs(g_ref)))
        np.testing.assert_allclose(jac_got, jac_ref, rtol=0, atol=1e-10 * np.max(np.abs(jac_ref)))
        np.testing.assert_allclose(hess_got, hess_ref, rtol=0, atol=1e-10 * np.max(np.abs(hess_ref)))
        blocked_lines += int(np.any(np.abs(np.array(unoccluded(xv, pv)) - g_ref) > 1e-6))
    assert blocked_lines == 4  # the buildings do block these sight lines: occlusion is exercised
    gc.collect()  # the closed form's callbacks must outlive everything but the NLP that uses them
    start = random_placement(site, rng)
    paths = [line + rng.normal(0.0, 1.0, line.shape) for _ in range(2)]
    a, b = closed.solve(paths, start, site), automatic.solve(paths, start, site)
    assert a.success and b.success
    np.testing.assert_allclose(a.positions, b.positions, atol=1e-6)


def test_round_budget_ends_the_alternation_with_the_robust_placement():
    """Occluded, the alternation stops at its round budget (the tiny site settles only in round 4), and the
    placement returned is the robust one, measured by the global attacker; without occlusion no budget."""
    from segame_planner.bilevel import GameSolver, solve_game
    from segame_planner.options import OCCLUDED_ROUND_BUDGET, SolverOptions

    site = occluded_tiny_site()
    assert GameSolver(site).round_budget == OCCLUDED_ROUND_BUDGET
    assert GameSolver(site.with_model(occlusion=False)).round_budget == 0
    sol = solve_game(site, SolverOptions(round_budget=1))
    assert sol.rounds == 1 and len(sol.history) == 1 and "round budget of 1 spent" in sol.status_text
    assert sol.robust is not None and sol.global_path is not None
    assert sol.detection_probability >= sol.robust.start_detection_probability
    # each round's level is the global attacker's against that round's placement: the best of them and the start's
    # is the robust placement's
    r = sol.robust
    assert 1 <= len(r.levels) <= r.rounds
    assert r.detection_probability == pytest.approx(max(r.start_detection_probability, *r.levels), rel=1e-12)


def test_a_robust_nlp_stopped_at_its_iteration_cap_still_offers_its_placement():
    """robust.ROBUST_MAX_ITERATIONS caps each robust NLP solve: the placement IPOPT holds at the cap is offered to the
    oracle (which measures it before it can count), not dropped, which would end the rounds."""
    from segame_planner.mounts import check_on_boundary, snap_to_boundary

    site = occluded_tiny_site()
    nlp = RobustDefenderNlp(site, slots=2, max_iterations=2)
    rng = np.random.default_rng(1)
    start = random_placement(site, rng)
    line = np.linspace(site.mission.start, site.mission.goal, site.mission.steps + 1)
    bent = line + np.sin(np.linspace(0.0, np.pi, len(line)))[:, None] * np.array([1.5, -1.5])
    step = nlp.solve([line, bent], start, site)
    assert step.status == "Maximum_Iterations_Exceeded" and step.success
    check_on_boundary(site, snap_to_boundary(site, step.positions), "capped placement")


def test_the_robust_rounds_stop_once_the_best_level_is_within_the_tolerance_of_the_sets_value():
    """robust.ROBUST_SETTLED: a tolerance of 1 (any level) ends the rounds after the first, and says so; 0 never
    does, and the rounds run on to their count or another stop."""
    from segame_planner.bilevel import GameSolver
    from segame_planner.options import SolverOptions
    from segame_planner.robust import robust_placement

    site = occluded_tiny_site()
    solver = GameSolver(site, SolverOptions(round_budget=1, unconverged_robust_rounds=0))
    sol = solver.solve()
    start = (sol.positions, sol.path, sol.global_path)
    at_once = robust_placement(solver, *start, rounds=3, settled=1.0)
    assert at_once.rounds == 1 and at_once.stop.startswith("settled in round 1")
    assert at_once.bound <= 1.0 and at_once.detection_probability >= at_once.start_detection_probability
    never = robust_placement(solver, *start, rounds=3, settled=0.0)
    assert not never.stop.startswith("settled")
    assert never.rounds == 3 or never.stop.startswith("no path cheaper"), never.stop


def test_robust_nlps_sharing_the_placement_symbols_solve_as_each_on_its_own():
    """The NLPs of one robust stage share the placement's symbol and residual graph (robust.placement_symbols):
    bit for bit the placement and status each NLP reaches when it builds its own."""
    site = occluded_tiny_site()
    rng = np.random.default_rng(7)
    line = np.linspace(site.mission.start, site.mission.goal, site.mission.steps + 1)
    paths = [line + rng.normal(0.0, 1.0, line.shape) for _ in range(3)]
    start = random_placement(site, rng)
    shared = placement_symbols(site)
    for slots in (2, 3):
        alone = RobustDefenderNlp(site, slots=slots).solve(paths[:slots], start, site)
        together = RobustDefenderNlp(site, slots=slots, placement=shared).solve(paths[:slots], start, site)
        assert alone.success and together.status == alone.status
        np.testing.assert_array_equal(together.positions, alone.positions)
