import argparse
import csv
import math
from importlib.metadata import entry_points

import numpy as np
import yaml
from segame_planner.cli import resolve_site
from segame_planner.site import load_site, parse_model
from segame_trial.calibrate_cli import add_calibrate_parser

TRUE = {"peak_detection": 0.3, "decay_at_range": 0.2, "fov_sharpness": 5.0}


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="segame")
    add_calibrate_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def write_records(path, n: int, seed: int) -> None:
    site = load_site(resolve_site("case_study"))
    sensor = next(s for s in site.sensors if s.directional)
    rng = np.random.default_rng(seed)
    d = rng.uniform(1.0, 2.5 * sensor.range, n)
    gamma = rng.uniform(0.0, 0.7 * sensor.fov, n)
    alpha = (1 / TRUE["decay_at_range"] - 1) / sensor.range**2
    c = TRUE["fov_sharpness"] / (1 - math.cos(sensor.fov / 2))
    sigma = site.model.sigma
    k = TRUE["peak_detection"] * (1 / (alpha * d**2 + 1) + sigma) / (1 + sigma) / (
        1 + np.exp(-c * (np.cos(gamma) - math.cos(sensor.fov / 2))))
    hit = rng.random(n) < k
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["camera_id", "time_s", "range_m", "off_axis_rad", "hit"])
        for i in range(n):  # one frame per step: the fold keeps every row
            w.writerow([sensor.id, i * site.mission.dt, d[i], gamma[i], int(hit[i])])


def test_the_written_section_is_a_site_model_and_holds_the_drawn_constants(tmp_path):
    records, out = tmp_path / "records.csv", tmp_path / "model.yaml"
    write_records(records, 15_000, seed=2)
    assert run(["calibrate-model", "case_study", str(records), "--out", str(out)]) == 0
    doc = yaml.safe_load(out.read_text())
    model = parse_model(doc["model"])
    se = doc["fit"]["standard_errors"]
    for name, value in TRUE.items():
        assert abs(getattr(model, name) - value) < 3 * se[name], name
    assert len(doc["fit"]["calibration_tables"]["predicted"]) == 10


def test_a_bad_row_is_one_line_naming_the_row_and_field(tmp_path, capsys):
    records = tmp_path / "records.csv"
    records.write_text("camera_id,time_s,range_m,off_axis_rad,hit\ncam_1,0.0,12.0,0.1,1\ncam_1,0.5,-3,0.1,0\n")
    assert run(["calibrate-model", "case_study", str(records), "--out", str(tmp_path / "m.yaml")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "records.csv:3.range_m" in err
    records.write_text("camera_id,time_s,range_m,off_axis_rad,hit\nnot_a_sensor,0.0,12.0,0.1,1\n")
    assert run(["calibrate-model", "case_study", str(records), "--out", str(tmp_path / "m.yaml")]) == 2
    assert "not_a_sensor" in capsys.readouterr().err


def test_registered_as_a_segame_subcommand():
    names = {e.name: e.value for e in entry_points(group="segame.commands")}
    assert names.get("calibrate-model") == "segame_trial.calibrate_cli:add_calibrate_parser"
