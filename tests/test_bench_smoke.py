"""Every bench and diagnostic in scripts/bench runs with tiny arguments and prints its report, so the
commands that docs/benchmarks.md quotes keep working. Figures are not judged here (they depend on the
machine); each run must exit 0 and print the line its report starts with.

The runs that keep no wall clock (solver, renderer and detector on recorded or generated frames, simulated
clocks) start two at a time, one per core, when the module starts; the live ones (nodes as processes, flights
on the wall clock) run one by one after them, with nothing of this module beside them (on two pytest-xdist
workers the other runs other modules meanwhile: no figure is judged here). bench_trial.py resumes
a copy of the session's short trial (conftest.short_trial, which tests/test_trial_system.py judges): every
flight is recorded, so it flies none and prints its table from the records."""

import os
import shutil
import subprocess
import sys
from concurrent.futures import Future, ThreadPoolExecutor, wait
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / "scripts" / "bench"

# (script, tiny arguments, a fragment of the report it must print)
RUNS = [
    ("bench_solver.py", ["--repeats", "1", "--sites", "0", "--skip-occlusion", "--cli", "1", "--cpu", "0"],
     "segame solve case_study --out FILE: wall"),
    ("bench_solver.py", ["--repeats", "0", "--sites", "0", "--skip-occlusion", "--cli-phases", "--cpu", "0"],
     "the interpreter's start and exit"),
    ("bench_solver.py", ["--repeats", "0", "--sites", "0", "--skip-occlusion", "--held-out", "--held-out-quick"],
     "occluded / unoccluded"),
    ("occluded_parts.py", ["9005", "--option", "max_rounds=1", "--option", "max_reinitializations=0",
                           "--option", "unconverged_robust_rounds=1"], "9005: CPU"),
    ("diagnose_site.py", ["0", "--rounds", "1"], "round  1:"),
    ("check_global_attacker.py", ["--quick", "--moves-per-step", "1"], "mean exploitability"),
    ("bench_montecarlo.py", ["--quick", "--trials", "1", "--workers", "1", "--out", "{tmp}/mc.csv",
                             "--schedule-rounds", "1", "--schedule-robust-rounds", "1"], "EXTRAPOLATED from their CPU"),
    ("bench_exploitability.py", ["--robust-rounds", "1"], "robust d_r"),
    ("bench_trial_cost.py", ["--seeds", "1", "--first-start"], '"status": '),
    ("bench_trial_cost.py", ["--seeds", "12", "--robust-starts"], '"robust_best": '),
    ("make_kilometre_site.py", ["--out", "{tmp}/km.yaml"], "wrote"),
    ("bench_schedules.py", ["--sites", "airfield", "--max-rounds", "1", "--restarts", "0", "--robust-rounds", "0"],
     "| airfield | optimised |"),
    ("bad_input_table.py", ["--quick"], "| site: list where an id belongs | 2 |"),
    ("bench_ptz.py", ["--quick", "--minutes", "0.25"], "two cameras on one epoch"),
    ("bench_ptz_cpu.py", ["--rows", "0", "--seconds", "2"], "CPU per tick: mean / p95"),
    ("bench_ptz_turn_bound.py", ["--rows", "4", "--cap", "1.25", "--step", "0.05"], "least RMS"),
    ("bench_sim.py", ["--frames", "2", "--cpu", "0"], "render+H.264 fps"),
    ("bench_sim.py", ["--live", "--cameras", "1", "--size", "160x90", "--seconds", "2"], "cameras at 160x90"),
    ("bench_detector.py", ["--quick", "--passes", "1", "--clutter-minutes", "0.05", "--throughput-frames", "7",
                           "--cpu", "-1"], "clutter only"),
    ("bench_centroid_sigma.py", ["--fit-ranges", "3", "--check-ranges", "4", "--seeds", "1", "--seconds", "1.5"],
     "CHECK set:"),
    ("diagnose_detector_pass.py", ["0", "0", "0.3"], "pass 0, frames at 0-0.3 s"),
    ("bench_detector_live.py", ["--size", "320x180", "--seconds", "1", "--warm-up", "1"], "CPU [cores]:"),
    ("bench_calibrate.py", ["--frames", "2000"], "| peak_detection | 0.3 |"),
    ("bench_tracker.py", ["--runs", "1", "--plan-runs", "1"], "position error there"),
    ("bench_cue.py", ["--cue-time", "2", "--speeds", "2.0"], "central third"),
    ("bench_cue.py", ["--cue-time", "4", "--speeds", "2.0", "--rays", "other", "--fused-time", "1", "--ray-time", "2"],
     "a ray (other)"),
    ("bench_cue.py", ["--live", "--seconds", "12", "--seeds", "1"], "frames in the central third"),
    ("fit_tracker_noise.py", ["--synthetic", "1", "--seconds", "30", "--q", "0.01"], "CHECK q 0.01"),
    ("replay_live_camera.py", ["--demo", "{tmp}/replay"], "blobs at the drone"),
    ("bench_tracker_live.py", ["--site", "two_cameras", "--seconds", "1", "--width", "160", "--height", "90",
                               "--fps", "5", "--min-pixels", "1"], "tracks:"),
    ("bench_detcost.py", ["--encounters", "1", "--seconds", "0.5", "--cache", "{tmp}/clips", "--cpu", "-1"],
     "rlc detection (training split)"),
    ("bench_detector_proposals.py", ["--encounters", "1", "--clutter", "1", "--seconds", "0.5", "--cache",
                                     "{tmp}/clips", "--cpu", "-1"], "CPU per frame [ms]: proposal stage"),
    ("diagnose_proposals.py", ["--encounters", "1", "--seconds", "0.2", "--cache", "{tmp}/clips", "--cpu", "-1"],
     "frames >= 4 px"),
    ("bench_heldout.py", ["--encounters", "0", "--clutter-minutes", "0", "--cache", "{tmp}/clips"], "split validation"),
    ("bench_redteam.py", ["--backends", "px4", "--speeds", "1.0", "--slow-seconds", "3", "--lead", "15"],
     "timing [s]"),
    ("bench_sim_truth.py", ["--seconds", "3", "--clients", "1"], "Odometry at the source"),
    ("bench_bearing_load.py", ["--seconds", "1", "--load", "0", "--warm-up", "1"], "bearing error RMS"),
    ("record_proposals.py", ["--quick", "--sim-passes", "0", "1", "--sim-range", "2", "8", "--sim-still", "--sim-wall",
                              "--sim-camera", "320", "180", "30", "--out", "{tmp}/logs"], "record_proposals:"),
    ("diagnose_cues.py", ["--quick", "--only", "as shipped"], "as shipped"),
    ("diagnose_clutter_model.py", ["--seconds", "1.5", "--every", "1"], "== crossing at 0.05 m/s:"),
    ("bench_clutter_model.py", ["--quick", "--model", "none", "--stages"], "by the first stage that lost the drone"),
    ("diagnose_association.py", ["--quick"], "frames where the drone >= 4 px has a proposal"),
    ("audit_bad_inputs.py", ["--only", "detect", "--log-dir", "{tmp}/audit"], "| detect --pan-log /dev/zero | yes"),
    ("check_sim_clock.py", ["--seconds", "2", "--load", "0", "--size", "160x90"], "Odometry, loaded against idle"),
    ("in_view_forecast.py", ["airfield", "--flights", "1", "--fps", "1", "--width", "160", "--height", "90"],
     "in one stretch:"),
    ("bench_trial.py", ["--site", "short", "--flights", "1", "--scenario", "(a0,d0)", "--out", "{trial}",
                        "--width", "160", "--height", "90", "--fps", "15"], "| live bearing RMS over"),
]


# benches on the wall clock: processes over DDS, a vehicle's flight, a trial
LIVE = {"bench_detector_live.py", "bench_redteam.py", "bench_sim_truth.py", "bench_bearing_load.py",
        "check_sim_clock.py", "bench_trial.py", "bench_tracker_live.py"}


def is_live(script: str, args: list[str]) -> bool:
    return script in LIVE or "--live" in args


def run_bench(script: str, args: list[str], cwd: Path, trial: Path | None = None
              ) -> tuple[list[str], subprocess.CompletedProcess]:
    argv = [sys.executable, str(BENCH / script), *(a.format(tmp=cwd, trial=trial) for a in args)]
    return argv, subprocess.run(argv, capture_output=True, text=True, timeout=300, cwd=cwd,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"})


@pytest.fixture(scope="module")
def offline_runs(request, tmp_path_factory):
    """The selected runs that keep no wall clock, started at once on two workers: {(script, args): future}."""
    selected = [item.callspec.params for item in request.session.items
                if item.module is request.module and item.originalname == "test_bench_runs"]
    pool = ThreadPoolExecutor(max_workers=2)
    futures = {(p["script"], tuple(p["args"])): pool.submit(run_bench, p["script"], p["args"],
                                                             tmp_path_factory.mktemp("bench"))
               for p in selected if not is_live(p["script"], p["args"])}
    try:
        yield futures
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@pytest.mark.parametrize("script, args, expected", RUNS, ids=[f"{s}:{' '.join(a[:2])}" for s, a, _ in RUNS])
def test_bench_runs(script, args, expected, tmp_path, offline_runs: dict[tuple, Future], request):
    resumes = any("{trial}" in a for a in args)
    if is_live(script, args):
        wait(offline_runs.values())  # alone on the machine, as far as this module goes
        trial = None
        if resumes:
            trial = tmp_path / "trial"
            shutil.copytree(request.getfixturevalue("short_trial").out, trial)
        argv, proc = run_bench(script, args, tmp_path, trial)
    else:
        argv, proc = offline_runs[(script, tuple(args))].result()
    assert proc.returncode == 0, f"{' '.join(argv)} exited {proc.returncode}:\n{proc.stdout[-2000:]}\n{proc.stderr}"
    assert expected in proc.stdout, f"{' '.join(argv)} did not print {expected!r}:\n{proc.stdout[-2000:]}"
    if resumes:  # the session's trial recorded every flight: the rerun flies none
        assert " 0 to fly" in proc.stderr, proc.stderr[-2000:]


def test_every_bench_is_run():
    """A bench added to scripts/bench without a tiny run here fails this test."""
    helpers = {"live_facility.py",  # imported by the live benches, not run on its own
               "replay_trial_flight.py",  # run by tests/test_trial_system.py on the session's recorded trial
               "replay_bearing_dump.py"}  # reads a live bench_bearing_load.py --dump phase, which no smoke run writes
    assert {p.name for p in BENCH.glob("*.py")} - helpers == {script for script, _, _ in RUNS}
