"""Monte Carlo scenarios and summary, in-process (the study runner's process tests are in the root tests/)."""

from segame_planner.montecarlo.scenario import scenario_dict


def test_same_seed_same_scenario():
    assert scenario_dict(11) == scenario_dict(11)
    assert scenario_dict(11) != scenario_dict(12)


def test_summary_counts_where_trials_settle():
    """settled/reached per start: a trial that failed reached every start; one settled at r reached 0..r."""
    from segame_planner.montecarlo.summary import summary_lines

    base = {c: 0.1 for c in ("pd_attacker_init", "pd_defender_init", "pd_attacker_lne", "pd_defender_lne",
                             "pd_global_vs_d0", "pd_global_vs_dstar", "pd_global_vs_greedy", "pd_global_vs_even",
                             "pd_global_vs_dstar_schedules", "pd_global_vs_robust_schedules", "mounting_violations",
                             "defender_gain", "exploitability", "min_relative_residual", "wall_seconds")}
    outcomes = [(1, 0), (1, 0), (1, 1), (1, 2), (0, 2)]  # (converged, reinitializations)
    records = [dict(base, seed=i, converged=c, reinitializations=r, limit_cycles=r, status="x")
               for i, (c, r) in enumerate(outcomes)]
    line = next(x for x in summary_lines(records) if x.startswith("settled at start"))
    assert line.split(None, 3)[3] == "0: 2/5  1: 1/3  2: 1/2"
