"""Every placement the Monte Carlo study scores keeps the sites' mounting rules: no two sensors nearer than their
separation, every mount on its building's boundary."""

from dataclasses import replace

import numpy as np
import pytest
from segame_planner.bilevel import GameSolver
from segame_planner.defender import initial_placement
from segame_planner.model import mounts_of
from segame_planner.montecarlo.baselines import evenly_spaced_placement, greedy_coverage_placement
from segame_planner.montecarlo.runner import StudyConfig, run_trial, schedule_placements
from segame_planner.montecarlo.scenario import ScenarioRanges, scenario
from segame_planner.mounting import site_rules

# Table I's sites with fewer steps and rounds: the placements' rules are the point, not the optimum
SMALL = StudyConfig(ranges=replace(ScenarioRanges(), steps=30), max_rounds=4, max_reinitializations=0,
                    descent_rounds=0, schedule_rounds=2, schedule_robust_rounds=1)


def closest_pair(site, placement: np.ndarray) -> float:
    """The least gap minus the separation the pair needs, over every pair of sensors [m] (< 0: too close)."""
    mounts, need = mounts_of(placement), site_rules(site).separation
    gaps = np.linalg.norm(mounts[:, None, :] - mounts[None, :, :], axis=2) - need
    gaps[np.diag_indices(len(mounts))] = np.inf
    return float(gaps.min())


@pytest.mark.parametrize("seed", range(6))
def test_the_baselines_keep_the_separation(seed):
    site = scenario(seed, SMALL.ranges)
    assert np.all(site_rules(site).separation[~np.eye(len(site.sensors), dtype=bool)] > 0.0)
    for name, placement in (("greedy", greedy_coverage_placement(site)), ("even", evenly_spaced_placement(site)),
                            ("random", initial_placement(site, np.random.default_rng(seed)))):
        assert closest_pair(site, placement) >= -1e-9, name
        for j, s in enumerate(site.sensors):
            assert site.building(s.building).boundary_distance(placement[j]) <= 1e-6, (name, s.id)


def test_the_solved_placements_keep_the_separation_and_the_record_counts_none():
    seed = 1
    site = scenario(seed, SMALL.ranges)
    fixed = GameSolver(site, SMALL.options(seed)).solve()
    joint = schedule_placements(site, fixed, SMALL, seed)
    for placement in (fixed.positions, joint.lne, joint.robust):
        assert placement is not None and closest_pair(site, placement) >= -1e-9
    record = run_trial(seed, SMALL)
    assert record["mounting_violations"] == 0 and record["status"] in ("converged", "max_rounds", "limit_cycle")
    assert np.isfinite(record["pd_global_vs_robust_schedules"])
    assert record["pd_global_vs_robust_schedules"] >= record["pd_global_vs_dstar_schedules"] - 1e-12
    # the robust rounds are recorded with the set's least value they reached (the most they could still find)
    assert 1 <= record["robust_schedule_rounds"] <= SMALL.schedule_robust_rounds
    assert np.isfinite(record["robust_schedule_bound"]) and 0.0 < record["robust_schedule_bound"] < 1.0
