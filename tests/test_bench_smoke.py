"""Every bench and diagnostic in scripts/bench runs with tiny arguments and prints its report, so the
commands that docs/benchmarks.md quotes keep working. Figures are not judged here (they depend on the
machine); each run must exit 0 and print the line its report starts with."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / "scripts" / "bench"

# (script, tiny arguments, a fragment of the report it must print)
RUNS = [
    ("bench_solver.py", ["--repeats", "1", "--sites", "0", "--skip-occlusion", "--cpu", "0"], "median wall time"),
    ("bench_solver.py", ["--repeats", "0", "--sites", "0", "--skip-occlusion", "--held-out", "--held-out-quick"],
     "occluded / unoccluded"),
    ("diagnose_site.py", ["0", "--rounds", "1"], "round  1:"),
    ("check_global_attacker.py", ["--quick", "--moves-per-step", "1"], "mean exploitability"),
    ("bench_montecarlo.py", ["--quick", "--trials", "1", "--workers", "1", "--out", "{tmp}/mc.csv"],
     "trials per minute"),
    ("make_kilometre_site.py", ["--out", "{tmp}/km.yaml"], "wrote"),
    ("bench_schedules.py", ["--sites", "airfield", "--max-rounds", "1", "--restarts", "0", "--robust-rounds", "0"],
     "| airfield | optimised |"),
    ("bad_input_table.py", ["--quick"], "| site: list where an id belongs | 2 |"),
    ("bench_ptz.py", ["--quick", "--minutes", "0.25"], "two cameras on one epoch"),
    ("bench_sim.py", ["--frames", "2", "--cpu", "0"], "render+H.264 fps"),
    ("bench_sim.py", ["--live", "--cameras", "1", "--size", "160x90", "--seconds", "2"], "cameras at 160x90"),
    ("bench_detector.py", ["--quick", "--passes", "1", "--clutter-minutes", "0.05", "--throughput-frames", "7",
                           "--cpu", "-1"], "clutter only"),
    ("diagnose_detector_pass.py", ["0", "0", "0.3"], "pass 0, frames at 0-0.3 s"),
    ("bench_detector_live.py", ["--size", "320x180", "--seconds", "2", "--warm-up", "4"], "CPU [cores]:"),
    ("bench_calibrate.py", ["--frames", "2000"], "| peak_detection | 0.3 |"),
    ("bench_tracker.py", ["--runs", "1", "--plan-runs", "1"], "position error there"),
    ("bench_cue.py", ["--cue-time", "2"], "central third"),
    ("bench_detcost.py", ["--encounters", "1", "--seconds", "0.5", "--cache", "{tmp}/clips", "--cpu", "-1"],
     "rlc detection (training split)"),
    ("bench_heldout.py", ["--encounters", "0", "--clutter-minutes", "0", "--cache", "{tmp}/clips"], "split validation"),
    ("bench_redteam.py", ["--backends", "px4", "--speeds", "1.0", "--slow-seconds", "3", "--lead", "8"],
     "timing [s]"),
    ("bench_sim_truth.py", ["--seconds", "3", "--clients", "1"], "Odometry at the source"),
    ("bench_bearing_load.py", ["--seconds", "3", "--load", "0", "--warm-up", "6"], "bearing error RMS"),
    ("record_proposals.py", ["--quick", "--sim-passes", "0", "1", "--out", "{tmp}/logs"], "record_proposals:"),
    ("diagnose_cues.py", ["--quick", "--only", "as shipped"], "as shipped"),
    ("bench_clutter_model.py", ["--quick", "--model", "none"], "both sources"),
    ("check_sim_clock.py", ["--seconds", "2", "--load", "0", "--size", "160x90"], "Odometry, loaded against idle"),
    ("bench_trial.py", ["--site", "short", "--flights", "1", "--scenario", "(a0,d0)", "--out", "{tmp}/trial",
                        "--width", "160", "--height", "90", "--fps", "15"], "| live bearing RMS over"),
]


@pytest.mark.parametrize("script, args, expected", RUNS, ids=[f"{s}:{' '.join(a[:2])}" for s, a, _ in RUNS])
def test_bench_runs(script, args, expected, tmp_path):
    argv = [sys.executable, str(BENCH / script), *(a.format(tmp=tmp_path) for a in args)]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=300, cwd=tmp_path,
                          env={**os.environ, "PYTHONUNBUFFERED": "1"})
    assert proc.returncode == 0, f"{' '.join(argv)} exited {proc.returncode}:\n{proc.stdout[-2000:]}\n{proc.stderr}"
    assert expected in proc.stdout, f"{' '.join(argv)} did not print {expected!r}:\n{proc.stdout[-2000:]}"


def test_every_bench_is_run():
    """A bench added to scripts/bench without a tiny run here fails this test."""
    helpers = {"live_facility.py"}  # imported by the live benches, not run on its own
    assert {p.name for p in BENCH.glob("*.py")} - helpers == {script for script, _, _ in RUNS}
