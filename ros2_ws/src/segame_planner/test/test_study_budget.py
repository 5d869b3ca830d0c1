"""The Monte Carlo study's round budget: a trial that does not settle within it ends there, marked, and is still
scored against the global attacker."""

import math
from dataclasses import replace

from segame_planner.montecarlo.runner import StudyConfig, run_trial
from segame_planner.montecarlo.scenario import ScenarioRanges

# seed 0 of these sites takes more than 3 rounds to settle; the chosen sweeps' placements are not the point here
SHORT = StudyConfig(ranges=replace(ScenarioRanges(), steps=30), schedule_rounds=0, round_budget=3)


def test_a_trial_past_its_round_budget_ends_there_marked():
    record = run_trial(0, SHORT)
    assert record["rounds"] <= 3 and record["round_budget_spent"] == 1
    assert record["status"] in ("max_rounds", "limit_cycle") and record["converged"] == 0
    assert math.isfinite(record["pd_global_vs_dstar"])  # the placement returned is still scored


def test_a_trial_within_its_budget_is_not_marked():
    record = run_trial(0, replace(SHORT, round_budget=0))
    assert record["rounds"] > 3 and record["round_budget_spent"] == 0


def test_the_joint_alternation_plays_its_own_rounds_whatever_the_budget():
    """The budget bounds the fixed-sweep solve; the chosen sweeps' alternation has `schedule_rounds` of its own."""
    record = run_trial(1, replace(SHORT, schedule_rounds=3, schedule_robust_rounds=1, round_budget=1))
    assert record["schedule_rounds"] >= 2
