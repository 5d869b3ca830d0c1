#!/usr/bin/env python3
"""Prints the table of bad `segame` inputs (docs/benchmarks.md): each run as a user would, with its exit code
and the one line it prints. Node-side classes (services, camera replies) are exercised by tests/.

  python scripts/bench/bad_input_table.py [--quick]

--quick runs the first input of each group only.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
import time
from pathlib import Path

import yaml
from segame_testing.sites import case_study_dict, modified

REPO = Path(__file__).resolve().parents[2]

SEGAME = REPO / "ros2_ws" / "install" / "segame_planner" / "lib" / "segame_planner" / "segame"


def site_cases() -> dict[str, str]:
    dump = yaml.safe_dump
    return {
        "list where an id belongs": dump(modified(case_study_dict(), "buildings[0].id", ["b1"])),
        "null id": dump(modified(case_study_dict(), "sensors[0].id", None)),
        "letters in a vertex": dump(modified(case_study_dict(), "buildings[1].vertices",
                                             [[55, 10], ["7x", 12], [72, 28]])),
        "number as a string": dump(modified(case_study_dict(), "attacker.max_speed", "2.0")),
        "400-digit number": dump(case_study_dict()).replace("x_max: 100.0", "x_max: " + "9" * 400),
        "coordinate 1e200": dump(modified(case_study_dict(), "attacker.start", [1e200, 5.0])),
        "typo'd key (`max_sped`)": dump(modified(case_study_dict(), "attacker.max_sped", 2.0)),
        "typo'd top-level key (`sensor`)": dump(modified(case_study_dict(), "sensor", [])),
        "duplicated key": dump(case_study_dict()) + "map: {x_min: 0, x_max: 5, y_min: 0, y_max: 5}\n",
        "`occlusion: \"no\"`": dump(modified(case_study_dict(), "model.occlusion", "no")),
        "sensor 18 m from its building": dump(modified(case_study_dict(), "sensors[0].position", [35.0, 48.0])),
        "100k nested brackets": "a: " + "[" * 100_000 + "]" * 100_000,
        "billion laughs": "a: &a [x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n",
        "5 MB file": "name: x\n" + "# padding\n" * 500_000,
        "binary file": "\udcff\udcfe\x00\x01",
        "walled-in goal": dump(modified(case_study_dict(), "buildings", case_study_dict()["buildings"] + [
            {"id": "w1", "vertices": [[88, 88], [100, 88], [100, 90], [88, 90]]},
            {"id": "w2", "vertices": [[88, 91], [90, 91], [90, 100], [88, 100]]}])),
    }


def run(args: list[str]) -> tuple[int, str, float]:
    t0 = time.perf_counter()
    proc = subprocess.run([str(SEGAME), *args], capture_output=True, text=True, timeout=600)
    err = proc.stderr.strip().splitlines()
    return proc.returncode, (err[-1] if err else ""), time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the first input of each group only")
    args = ap.parse_args()
    keep = 1 if args.quick else None
    tmp = Path(tempfile.mkdtemp())
    rows = []
    for label, text in list(site_cases().items())[:keep]:
        path = tmp / "site.yaml"
        path.write_bytes(text.encode("utf-8", "surrogateescape"))
        rows.append((f"site: {label}", *run(["solve", str(path)])))
    case = str(REPO / "ros2_ws" / "src" / "segame_planner" / "sites" / "case_study.yaml")
    for label, args in (("`--out` into a missing directory", ["solve", case, "--out", "/nonexistent/x.json"]),
                        ("unknown plot extension", ["solve", case, "--plot", str(tmp / "fig.bmp")]),
                        ("broken `--option` YAML", ["solve", case, "--option", "max_rounds=[3"]),
                        ("`--option` typo", ["solve", case, "--option", "tolerence=1e-3"]))[:keep]:
        rows.append((label, *run(args)))
    for label, args in (("`--map-size -150`", ["--map-size", "-150"]), ("`--steps 0`", ["--steps", "0"]),
                        ("`--peak-detection 2`", ["--peak-detection", "2"]), ("`--horizon inf`", ["--horizon", "inf"]),
                        ("`--trials 1000000000`", ["--trials", "1000000000"]))[:keep]:
        rows.append((f"montecarlo {label}", *run(["montecarlo", "run", "--out", str(tmp / "mc.csv"), "--quiet",
                                                  "--trials", "3", *args])))
    print("| input | exit | what the user reads | seconds |")
    print("|---|---|---|---|")
    for label, code, line, seconds in rows:
        print(f"| {label} | {code} | `{line[:110]}` | {seconds:.1f} |")


if __name__ == "__main__":
    main()
