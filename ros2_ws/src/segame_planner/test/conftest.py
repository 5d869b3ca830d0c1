"""Fixtures shared by the planner's unit tests."""

import pytest


@pytest.fixture(scope="session")
def solution_doc():
    """A real solution document of the case study (few rounds: the content matters, not the optimum)."""
    from segame_planner.bilevel import solve_game
    from segame_planner.options import SolverOptions
    from segame_planner.site import parse_site
    from segame_planner.solution_io import solution_to_dict
    from segame_testing.sites import case_study_dict

    sol = solve_game(parse_site(case_study_dict()), SolverOptions(max_rounds=2, max_reinitializations=0,
                                                                  descent_rounds=0, exploitability=False))
    return solution_to_dict(sol)
