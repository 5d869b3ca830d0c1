"""Monte Carlo study: same records on Dask and local processes, crash-safe resume, clear errors."""

import math
import signal
import subprocess
import time
from dataclasses import replace

import pytest
from harness import executable
from segame_planner.montecarlo.runner import TIMING_COLUMNS, StudyConfig, read_records, run_study
from segame_planner.montecarlo.scenario import ScenarioRanges

# Small trials so the test is about the machinery, not the solver: few steps, few rounds.
FAST = StudyConfig(ranges=replace(ScenarioRanges(), steps=40, sensors_max=6), max_rounds=6,
                   max_reinitializations=1, schedule_rounds=2, schedule_robust_rounds=1)
FAST_ARGS = ["--steps", "40", "--sensors-max", "6", "--max-rounds", "6", "--max-reinitializations", "1",
             "--schedule-rounds", "2", "--schedule-robust-rounds", "1"]


def _strip(records):
    """Records without timing, NaN as None so that equal records compare equal."""
    def clean(v):
        return None if isinstance(v, float) and math.isnan(v) else v
    return sorted(({k: clean(v) for k, v in r.items() if k not in TIMING_COLUMNS} for r in records),
                  key=lambda r: r["seed"])


def test_dask_cluster_and_local_processes_give_identical_records(tmp_path):
    from distributed import LocalCluster

    local = tmp_path / "local.csv"
    assert run_study(local, 2, FAST, workers=2) == 2  # one trial on each worker
    with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None,
                      processes=True) as cluster:
        remote = tmp_path / "dask.csv"
        assert run_study(remote, 2, FAST, scheduler=cluster.scheduler_address) == 2
    a, b = _strip(read_records(local)), _strip(read_records(remote))
    assert [r["seed"] for r in a] == list(range(2))
    assert a == b
    assert all(r["pd_global_vs_dstar"] is not None for r in a)  # the global attacker found valid paths
    assert all(r["pd_global_vs_robust_schedules"] is not None for r in a)  # and against the chosen sweeps


def test_killed_run_resumes_with_each_trial_once(tmp_path):
    out = tmp_path / "study.csv"
    segame = str(executable("segame_planner", "segame"))
    argv = [segame, "montecarlo", "run", "--trials", "3", "--out", str(out), "--workers", "1", "--quiet", *FAST_ARGS]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 300
    while len(read_records(out)) < 1:
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)  # killed in the middle of a later trial
    proc.wait()
    partial = len(read_records(out))
    assert 1 <= partial < 3
    done = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert f"{3 - partial} trials run" in done.stdout
    seeds = [r["seed"] for r in read_records(out)]
    assert sorted(seeds) == list(range(3))

    # a different configuration never writes into this file
    before = out.read_bytes()
    other = subprocess.run([*argv[:-len(FAST_ARGS)], "--steps", "41"], capture_output=True, text=True, timeout=120)
    assert other.returncode == 2 and "different configuration" in other.stderr
    assert "Traceback" not in other.stderr and out.read_bytes() == before

    summary = subprocess.run([segame, "montecarlo", "summary", str(out), "--figures", str(tmp_path / "fig")],
                             capture_output=True, text=True, timeout=120)
    assert summary.returncode == 0, summary.stderr
    assert "Table II" in summary.stdout and "3 trials" in summary.stdout
    assert (tmp_path / "fig" / "montecarlo_boxplot.png").stat().st_size > 5000


@pytest.mark.parametrize("args,words", [
    (["--trials", "0"], "--trials: must be > 0"),
    (["--trials", "3", "--range-min", "20"], "--range-min: 20.0 is larger than --range-max"),
    (["--trials", "3", "--map-size", "-150"], "--map-size: must be >= 40"),
    (["--trials", "3", "--steps", "0"], "--steps: must be >= 2"),
    (["--trials", "3", "--peak-detection", "2"], "--peak-detection: must be <= 0.999"),
    (["--trials", "3", "--horizon", "inf"], "--horizon: must be a finite number"),
    (["--trials", "3", "--tolerance", "0"], "--tolerance: must be > 0"),
    (["--trials", "1000000000"], "at most 1000000 trials"),
    (["--trials", "3", "--scheduler-timeout", "0"], "--scheduler-timeout: must be in (0, 3600) s"),
    (["--trials", "3", "--schedule-rounds", "-1"], "--schedule-rounds: must be >= 0"),
    (["--trials", "3", "--round-budget", "-1"], "--round-budget: must be >= 0"),
    (["--trials", "3", "--schedule-robust-settled", "1"], "--schedule-robust-settled: must be in [0, 1)"),
])
def test_bad_study_arguments_are_one_line_errors(tmp_path, capsys, args, words):
    """The CLI's own main, in this process (the executable runs exactly it: the next test)."""
    from segame_planner.cli import main

    code = main(["montecarlo", "run", "--out", str(tmp_path / "x.csv"), "--quiet", *args])
    err = capsys.readouterr().err
    assert code == 2
    assert words in err and "Traceback" not in err
    assert err.strip().count("\n") == 0
    assert not (tmp_path / "x.csv").exists()


def test_an_unreachable_scheduler_is_a_one_line_error_of_the_executable(tmp_path):
    proc = subprocess.run([str(executable("segame_planner", "segame")), "montecarlo", "run", "--out",
                           str(tmp_path / "x.csv"), "--quiet", "--trials", "3", "--scheduler", "tcp://127.0.0.1:9",
                           "--scheduler-timeout", "1"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "cannot reach the Dask scheduler" in proc.stderr and "Traceback" not in proc.stderr
    assert proc.stderr.strip().count("\n") == 0


def test_a_file_with_another_record_schema_is_refused(tmp_path, monkeypatch):
    """A study written before a column was added must not get rows of the new shape appended."""
    from segame_planner.montecarlo import runner

    out = tmp_path / "study.csv"
    assert run_study(out, 1, FAST) == 1
    before = out.read_bytes()
    monkeypatch.setattr(runner, "COLUMNS", (*runner.COLUMNS, "new_column"))
    with pytest.raises(runner.StudyFileError, match="different configuration"):
        run_study(out, 2, FAST)
    assert out.read_bytes() == before
    # the study's own schema still resumes it: only the missing trial runs
    monkeypatch.undo()
    assert run_study(out, 2, FAST) == 1
    assert [r["seed"] for r in read_records(out)] == [0, 1]
