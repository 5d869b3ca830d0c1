"""The `segame` CLI as a user runs it: a process, its exit code, its one-line errors, its files."""

import json
import subprocess

import pytest
import yaml
from harness import executable
from segame_planner.site import bundled_site
from segame_testing.sites import case_study_dict, modified


def test_cli_solve_then_evaluate_agree(solved):
    segame = str(executable("segame_planner", "segame"))
    run = solved("case_study")  # `segame solve case_study --seed 0 --out ... --plot ...`
    proc, out = run.proc, run.solution
    assert proc.returncode == 0, proc.stderr
    assert "round" in proc.stdout and "P_d(a*, d*)" in proc.stdout
    assert run.plot.stat().st_size > 10_000
    doc = json.loads(out.read_text())
    ev = subprocess.run([segame, "evaluate", str(bundled_site("case_study")), str(out)],
                        capture_output=True, text=True, timeout=300)
    assert ev.returncode == 0, ev.stderr
    values = dict(line.rsplit(None, 1) if "residual" not in line else (line.split("  ")[0], line.split()[-2])
                  for line in ev.stdout.strip().splitlines())
    assert float(values["P_d(a, d)"]) == pytest.approx(doc["result"]["detection_probability"], abs=1e-6)


@pytest.mark.parametrize("path,value,field", [
    ("attacker.start", [25.0, 20.0], "attacker.start"),
    ("sensors[2].building", "b99", "sensors[2].building"),
    ("attacker.max_speed", 1.28, "attacker.horizon"),  # the straight line fits, the way around b1 and b4 does not
])
def test_cli_bad_site_exits_2_with_one_line(tmp_path, path, value, field):
    site = tmp_path / "bad.yaml"
    site.write_text(yaml.safe_dump(modified(case_study_dict(), path, value)))
    proc = subprocess.run([str(executable("segame_planner", "segame")), "solve", str(site)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().count("\n") == 0 and field in proc.stderr
