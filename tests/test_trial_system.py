"""The short trial: `segame trial` flies one flight per scenario on a one-camera site, every node a process
started by segame_bringup's supervisor (the flight's plan, sim, ptz_driver, detector), and the scorer finds the
drone's sightings where truth has it in view, at bearings that match truth.

It fails when detections stop arriving (a flight whose drone the sim's truth shows in view at >= 4 px for
IN_VIEW_S in one stretch with no sighting inside the 3 deg / 0.5 s gate of truth, or no flight with 3 such
sightings) or when bearings stop matching truth (beyond the gate nothing matches; inside it, a pooled RMS over
1 deg fails). The stretch is longer than the floor's 2 s (bench_trial.py measures the floor): a drone that
weaves along a view's edge is in view in pieces, each shorter than the tracker's confirmation and hold.
Small frames (160x90 at 15 fps) and an 8 s crossing keep it short; the detector confirms in stream time, so a
loaded machine that judges fewer frames still detects. The site is solved, and the trial flown, once per session
(conftest.short_trial: bench_trial.py's smoke run resumes the same trial).

Each flight's bag, scored again offline (`segame trial-rescore`), gives the live figures.

A trial stopped by SIGTERM stops its flight's nodes as Ctrl-C does (the facility's ordered stop), and leaves no
node running.
"""

import json
import math
import os
import signal
import subprocess
import time
from pathlib import Path

from harness import SEGAME, TRIAL_SMALL, trial_folder

BEARING_RMS_LIMIT = math.radians(1.0)  # [rad] the floor is 0.5 deg; the test leaves room for a noisy flight
IN_VIEW_S = 3.0  # [s] in view in one stretch: such a flight must be detected


def test_short_trial_detects_in_view_flights_at_true_bearings(short_trial):
    proc, out = short_trial.proc, short_trial.out
    assert proc.returncode == 0, f"exit {proc.returncode}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    records = [json.loads(line) for line in (out / "records.jsonl").read_text().splitlines()]
    assert sorted(r["scenario"] for r in records) == ["(a*,d*)", "(a*,d0)", "(a0,d*)", "(a0,d0)"]
    brief = [{k: r[k] for k in ("scenario", "detected", "matched", "sightings", "stretch_in_view", "wall")}
             for r in records]
    # detections arrive and match truth: the straight crossing 4 m in front of the camera is seen
    assert any(r["detected"] and r["matched"] >= 3 for r in records), brief
    missed = [r for r in brief if r["stretch_in_view"] >= IN_VIEW_S and not r["detected"]]
    assert not missed, f"in view >= {IN_VIEW_S:g} s at >= 4 px in one stretch but never detected: {missed}"
    matched = sum(r["matched"] for r in records)
    rms = math.sqrt(sum((r["bearing_rms"] or 0.0) ** 2 * r["matched"] for r in records) / matched)
    assert rms <= BEARING_RMS_LIMIT, f"{matched} matched sightings, bearing RMS {math.degrees(rms):.2f} deg: {brief}"
    table = (out / "table.md").read_text()
    assert all(name in table for name in ("(a0,d0)", "(a0,d*)", "(a*,d0)", "(a*,d*)")), table
    # the trial's page (segame trial-report, at the end): each flight's bag associated by the scorer as live
    page = (out / "report.html").read_text()
    for r in records:
        row = page.split(f'<tr data-flight="{r["scenario"]}-{r["flight"]}">')[1].split("</tr>")[0]
        assert row.endswith(f"<td>{r['matched']} / {r['sightings']}</td>"), (r["scenario"], row)
    # every flight's nodes were the supervisor's processes, each with its own log; the first flight's facility
    # flew the next ones (their folders name its logs), each with a recorder of its own
    logs = sorted(p.name for p in (out / "flights").glob("a0-d0-0/logs/*.log"))
    base = ["detector_cam1.log", "plan.log", "ptz_cam1.log", "recorder.log", "sim.log"]
    assert [name for name in logs if not name.startswith("recorder_")] == base, logs
    reused = [f for f in (out / "flights").iterdir() if (f / "logs.txt").exists()]
    assert reused and all(not (f / "logs").exists() for f in reused), sorted(p.name for p in reused)
    facilities = {Path((f / "logs.txt").read_text().strip()) for f in reused}
    assert all(d.is_dir() and (d / "sim.log").exists() for d in facilities), facilities


def test_the_short_trials_bags_rescore_to_its_live_figures(short_trial, short_trial_solved):
    """Each flight's MCAP bag (the default: segame_viewer's recorder, one more node of the flight's facility) scored
    again offline by `segame trial-rescore` gives its live record's figures, sightings and all (equal figures on
    no sighting would show nothing)."""
    records = [json.loads(line) for line in (short_trial.out / "records.jsonl").read_text().splitlines()]
    assert sum(r["sightings"] for r in records) > 0, records
    proc = subprocess.run([*SEGAME, "trial-rescore", str(short_trial_solved[0]), str(short_trial.out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"exit {proc.returncode}:\n{proc.stdout}\n{proc.stderr[-2000:]}"
    assert f"{len(records)} bags re-scored, 0 differ from the live records" in proc.stdout, proc.stdout
    rows = [line.split("|")[3].split("/") for line in proc.stdout.splitlines() if line.startswith("| (a")]
    assert sorted(int(bag) for _, bag in rows) == sorted(r["sightings"] for r in records), proc.stdout


def test_a_recorded_flight_replays_through_the_detector(short_trial):
    """scripts/bench/replay_trial_flight.py draws the flight with the most live sightings again from its bag and
    truth CSV and judges it offline: the frames are there and the detector finds the drone in them too."""
    records = [json.loads(line) for line in (short_trial.out / "records.jsonl").read_text().splitlines()]
    best = max(records, key=lambda r: r["sightings"])
    assert best["sightings"] >= 3, records
    from segame_trial.run import flight_folder

    flight = flight_folder(short_trial.out, best["scenario"], best["flight"]).name
    proc = subprocess.run(["python", str(Path(__file__).parents[1] / "scripts/bench/replay_trial_flight.py"),
                           str(short_trial.out), flight, "--quiet"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    summary = [line for line in proc.stdout.splitlines() if line.startswith("frames ")]
    frames, sightings = (int(w.strip(",")) for w in summary[-1].split()[1::2])
    assert frames > 20 and sightings >= 1, proc.stdout[-2000:]


def processes_naming(text: str, but: int) -> set[int]:
    """Pids of the processes whose command line names `text` (the trial's folder: each node's params file is in
    it), other than `but`."""
    pids = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) != but:
            try:
                if text in (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace"):
                    pids.add(int(entry.name))
            except OSError:
                pass
    return pids


def test_a_trial_stopped_by_sigterm_stops_its_flights_nodes(tmp_path, short_trial_solved):
    site, solution = short_trial_solved
    out = trial_folder(tmp_path, solution)
    argv = [*SEGAME, "trial", str(site), "--flights", "1", "--scenario", "(a0,d0)", "--out", str(out),
            "--startup", "60", *TRIAL_SMALL]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    logs = out / "flights" / "a0-d0-0" / "logs"
    nodes: set[int] = set()
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and not (logs / "detector_cam1.log").exists():
            time.sleep(0.2)
        nodes = processes_naming(str(out), proc.pid)
        assert (logs / "detector_cam1.log").exists() and len(nodes) >= 4, (nodes, proc.poll())
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=60)
        left = {pid for pid in nodes if Path(f"/proc/{pid}").exists()
                and "Z" not in Path(f"/proc/{pid}/stat").read_text().split()[2]}
        assert not left, f"nodes left running after SIGTERM: {left}\n{stderr[-2000:]}"
        assert proc.returncode != 0, stdout + stderr
        assert "interrupted" in stderr, stderr[-2000:]
    finally:
        if proc.poll() is None:
            proc.kill()
        for pid in nodes:  # what the trial left (without the ordered stop): this test started them
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
