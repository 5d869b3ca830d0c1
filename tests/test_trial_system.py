"""The short trial: `segame trial` flies one flight per scenario on a one-camera site, every node a process
started by segame_bringup's supervisor (the flight's plan, sim, ptz_driver, detector), and the scorer finds the
drone's sightings where truth has it in view, at bearings that match truth.

It fails when detections stop arriving (no flight with 5 sightings inside the 3 deg / 0.5 s gate of truth, or
a flight the sim shows the drone in view >= 2 s at >= 4 px with no matched sighting) or when bearings stop
matching truth (beyond the gate nothing matches; inside it, a pooled RMS over 1 deg fails). Small frames
(160x90 at 15 fps) and an 8 s crossing keep it short. Each flight is recorded (segame_viewer's recorder) and
`segame trial-rescore` must give the live figures from the bags.
"""

import json
import math
import os
import subprocess
import sys

import yaml
from segame_testing.sites import short_trial_site_dict

BEARING_RMS_LIMIT = math.radians(1.0)  # [rad] the floor is 0.5 deg; the test leaves room for a noisy flight


def test_short_trial_detects_in_view_flights_at_true_bearings(tmp_path):
    site = tmp_path / "short_trial.yaml"
    site.write_text(yaml.safe_dump(short_trial_site_dict()))
    out = tmp_path / "trial"
    argv = [sys.executable, "-m", "segame_planner.cli", "trial", str(site), "--flights", "1", "--out", str(out),
            "--width", "160", "--height", "90", "--fps", "15", "--startup", "30", "--no-fit", "--record", "--quiet"]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=400,
                          env={**os.environ, "PYTHONUNBUFFERED": "1"})
    assert proc.returncode == 0, f"exit {proc.returncode}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    records = [json.loads(line) for line in (out / "records.jsonl").read_text().splitlines()]
    assert sorted(r["scenario"] for r in records) == ["(a*,d*)", "(a*,d0)", "(a0,d*)", "(a0,d0)"]
    # detections arrive and match truth: the straight crossing 4 m in front of the camera is seen
    assert any(r["detected"] and r["matched"] >= 5 for r in records), records
    missed = [r for r in records if r["seconds_in_view"] >= 2.0 and not r["detected"]]
    assert not missed, f"in view >= 2 s at >= 4 px but never detected: {missed}"
    matched = sum(r["matched"] for r in records)
    rms = math.sqrt(sum((r["bearing_rms"] or 0.0) ** 2 * r["matched"] for r in records) / matched)
    assert rms <= BEARING_RMS_LIMIT, f"{matched} matched sightings, bearing RMS {math.degrees(rms):.2f} deg: {records}"
    table = (out / "table.md").read_text()
    assert all(name in table for name in ("(a0,d0)", "(a0,d*)", "(a*,d0)", "(a*,d*)")), table
    assert (out / "predicted_vs_empirical.png").stat().st_size > 1000
    # every flight's nodes were the supervisor's processes, each with its own log
    logs = sorted(p.name for p in (out / "flights").glob("a0-d0-0/logs/*.log"))
    assert logs == ["detector_cam1.log", "plan.log", "ptz_cam1.log", "recorder.log", "sim.log"], logs
    rescore = subprocess.run([sys.executable, "-m", "segame_planner.cli", "trial-rescore", str(site), str(out)],
                             capture_output=True, text=True, timeout=120)
    assert rescore.returncode == 0 and "4 bags re-scored, 0 differ" in rescore.stdout, rescore.stdout + rescore.stderr
