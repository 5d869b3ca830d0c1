"""`segame --help`, every subcommand's help and every refused input answer without the solver's stack.

The verdict is which modules the process loaded (sys.modules), never how long it took: numba, CasADi and SciPy
take most of a second to import, and a user who mistyped a path should not wait for them.
"""

import json
import subprocess
import sys

# loaded by the solve itself, never by a help text or an input the CLI refuses
SOLVER_STACK = ("numba", "llvmlite", "casadi", "scipy", "matplotlib")

PROBE = """
import json, sys
from segame_planner.cli import main
heavy = {heavy!r}
report = []
for argv in {cases!r}:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    report.append([argv, code, sorted({{m.split(".")[0] for m in sys.modules}} & set(heavy))])
print(json.dumps(report))
"""


def run_cases(cases: list[list[str]]) -> list:
    """Each argv run by main() in turn in one fresh interpreter, with the heavy modules loaded after it."""
    probe = PROBE.format(heavy=SOLVER_STACK, cases=cases)
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_help_and_refused_inputs_load_no_solver_module(tmp_path):
    missing = str(tmp_path / "missing.json")
    cases = [
        ["--help"],
        ["solve", "--help"],
        ["evaluate", "--help"],
        ["export", "--help"],
        ["solve"],  # argparse: the site is required
        ["solve", str(tmp_path / "missing.yaml")],
        ["solve", "case_study", "--option", "no_such_option=1"],
        ["solve", "case_study", "--out", str(tmp_path / "no_dir" / "x.json")],
        ["solve", "case_study", "--plot", str(tmp_path / "figure.bmp")],
        ["evaluate", "case_study", missing],
    ]
    report = run_cases(cases)
    assert [argv for argv, _, _ in report] == cases
    for argv, code, loaded in report:
        assert code in (0, 2), f"segame {' '.join(argv)} exited {code}"
        assert not loaded, f"segame {' '.join(argv)} loaded {loaded}"
    # the refusals were refusals (exit 2), the helps were helps (exit 0)
    assert [code for _, code, _ in report] == [0, 0, 0, 0, 2, 2, 2, 2, 2, 2]
