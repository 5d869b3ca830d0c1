"""Table II of the paper with 95% confidence intervals, convergence, gains, and the two figures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

# Stopping tolerances at which convergence is also reported [1/m]; 1e-5 is the paper's delta (Sec. IV-A).
# At or above the study's tolerance the rate is exact (the run would have stopped at the first valid round
# below it); below it, a lower bound (the run stopped once it met its own tolerance).
SENSITIVITY_TOLERANCES = (1e-5, 1e-4, 3e-4, 1e-3, 3e-3)


def mean_ci(values) -> tuple[float, float, int]:
    """Mean and the half-width of its normal 95% confidence interval (1.96 s / sqrt(n)), n finite values."""
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    if len(v) == 0:
        return math.nan, math.nan, 0
    half = 1.96 * v.std(ddof=1) / math.sqrt(len(v)) if len(v) > 1 else math.nan
    return float(v.mean()), float(half), len(v)


def _col(records: list[dict], key: str) -> np.ndarray:
    return np.array([r[key] for r in records], dtype=float)


def _settled_by_start(records: list[dict]) -> str:
    """r: (trials converged after r restarts) / (trials that reached restart r), for each r seen."""
    settled = [int(r["reinitializations"]) for r in records if r["converged"]]
    last = max(int(r["reinitializations"]) for r in records)
    parts = []
    for start in range(last + 1):
        reached = sum(1 for r in records if not r["converged"] or int(r["reinitializations"]) >= start)
        parts.append(f"{start}: {settled.count(start)}/{reached}")
    return "  ".join(parts)


def summary_lines(records: list[dict]) -> list[str]:
    n = len(records)
    if n == 0:
        return ["no finished trials"]
    lines = [f"{n} trials", "",
             "Table II (detection probabilities; mean +- 95% CI)",
             f"{'':6} {'initial':>18} {'LNE':>18} {'delta':>18}"]
    for label, a, b in (("J_A", "pd_attacker_init", "pd_attacker_lne"), ("J_D", "pd_defender_init", "pd_defender_lne")):
        m0, c0, _ = mean_ci(_col(records, a))
        m1, c1, _ = mean_ci(_col(records, b))
        md, cd, _ = mean_ci(_col(records, b) - _col(records, a))
        lines.append(f"{label:6} {m0:10.3f} +- {c0:5.3f} {m1:10.3f} +- {c1:5.3f} {md:+10.3f} +- {cd:5.3f}")
    conv = int(sum(r["converged"] for r in records))
    recovered = sum(1 for r in records if r["converged"] and r["reinitializations"] > 0)
    cycles = int(sum(r["limit_cycles"] for r in records))
    trials_with_cycles = sum(1 for r in records if r["limit_cycles"] > 0)
    t_mean, t_ci, _ = mean_ci(_col(records, "wall_seconds"))
    smallest = _col(records, "min_relative_residual")
    at_delta = ", ".join(f"{d:.0e}: {100 * np.mean(smallest < d):.1f}%" for d in SENSITIVITY_TOLERANCES)
    lines += ["",
              f"converged          {conv}/{n} = {100 * conv / n:.1f}%",
              f"converged at delta {at_delta} (exact for delta >= the study's tolerance, else a lower bound)",
              f"limit cycles       {cycles} in {trials_with_cycles} trials; recovered by reinitialisation: "
              f"{recovered} trials",
              f"settled at start   {_settled_by_start(records)}",
              "                   (settled/reached after r restarts; r = R_max + 1 is the descent start)",
              f"time per trial     {t_mean:.1f} +- {t_ci:.1f} s (one core)",
              "",
              "Global (grid + NLP) attacker against each placement (P_d, mean +- 95% CI)"]
    for label, key in (("(a) LNE d*, the site's sweeps", "pd_global_vs_dstar"),
                       ("(b) LNE, chosen sweeps", "pd_global_vs_dstar_schedules"),
                       ("(c) robust, chosen sweeps", "pd_global_vs_robust_schedules"),
                       ("(d) greedy coverage", "pd_global_vs_greedy"), ("(e) random d0", "pd_global_vs_d0"),
                       ("evenly spaced", "pd_global_vs_even")):
        m, c, k = mean_ci(_col(records, key))
        lines.append(f"  {label:30} {m:.4f} +- {c:.4f}  (n = {k})")
    random_mean = np.nanmean(_col(records, "pd_global_vs_d0"))
    ratios = ", ".join(f"{name} {np.nanmean(_col(records, key)) / random_mean:.2f}x" for name, key in
                       (("(a)", "pd_global_vs_dstar"), ("(b)", "pd_global_vs_dstar_schedules"),
                        ("(c)", "pd_global_vs_robust_schedules"), ("(d)", "pd_global_vs_greedy")))
    lines.append(f"  against (e), ratio of means: {ratios}")
    broken = int(np.nansum(_col(records, "mounting_violations")))
    lines.append(f"  mounting rules broken by any scored placement: {broken}")
    g, gc, _ = mean_ci(_col(records, "defender_gain"))
    ratio = np.nanmean(_col(records, "pd_global_vs_dstar")) / np.nanmean(_col(records, "pd_global_vs_d0"))
    paper = np.nanmean(_col(records, "pd_defender_lne")) / np.nanmean(_col(records, "pd_defender_init"))
    e, ec, _ = mean_ci(_col(records, "exploitability"))
    lines += [f"honest defender gain  P_d(global vs d*) / P_d(global vs d0): mean of ratios {g:.2f} +- {gc:.2f}, "
              f"ratio of means {ratio:.2f}",
              f"paper-style gain      J_D* / J_D^0 (means): {paper:.2f}",
              f"exploitability        P_d(a*, d*) - P_d(global, d*): {e:.3f} +- {ec:.3f}"]
    return lines


def write_figures(records: list[dict], out_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    box = out_dir / "montecarlo_boxplot.png"
    fig, ax = plt.subplots(figsize=(7, 4))
    data = [_col(records, k) for k in ("pd_attacker_init", "pd_attacker_lne", "pd_defender_init", "pd_defender_lne")]
    ax.boxplot(data, tick_labels=["J_A^0", "J_A*", "J_D^0", "J_D*"])
    ax.set_ylabel("detection probability [-]")
    ax.set_title(f"{len(records)} Monte Carlo trials: initial vs LNE")
    fig.tight_layout()
    fig.savefig(box, dpi=110)
    plt.close(fig)
    base = out_dir / "montecarlo_baselines.png"
    fig, ax = plt.subplots(figsize=(7, 4))
    keys = ("pd_global_vs_d0", "pd_global_vs_even", "pd_global_vs_greedy", "pd_global_vs_dstar")
    ax.boxplot([_col(records, k)[np.isfinite(_col(records, k))] for k in keys],
               tick_labels=["random d0", "evenly spaced", "greedy coverage", "LNE d*"])
    ax.set_ylabel("P_d of the global attacker [-]")
    ax.set_title("placements against the global attacker")
    fig.tight_layout()
    fig.savefig(base, dpi=110)
    plt.close(fig)
    return [box, base]
