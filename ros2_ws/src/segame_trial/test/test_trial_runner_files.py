"""A flight's nodes start in the flight's own folder, so every file its parameters name must be found from there:
`segame trial path/to/site.yaml` given relative to the caller's folder once failed every flight (`plan exited
with code 2`). And what a flight's files tell its sim beyond the flight's draw."""

from pathlib import Path

import yaml
from segame_planner.site import load_site
from segame_testing.trial_dir import write_site, write_solution
from segame_trial.flights import scenario_pairs
from segame_trial.run import FlightSettings, TrialRunner
from segame_trial.trial import draw_flight


def test_a_relative_site_path_reaches_the_flights_nodes_as_one_they_can_open(tmp_path, monkeypatch):
    write_site(tmp_path)
    monkeypatch.chdir(tmp_path)
    relative = Path("short_trial.yaml")
    site = load_site(relative)
    solution = tmp_path / "solution.json"
    write_solution(site, solution)
    pairs = scenario_pairs(site, solution)
    runner = TrialRunner(site, relative, pairs, tmp_path / "out", FlightSettings(record=False))
    try:
        draw = draw_flight(0, 0, 0)
        runner._prepare(draw, launch=1.9e9)
    finally:
        runner.close()
    folder = next((tmp_path / "out").rglob("plan.yaml")).parent
    for name in ("plan.yaml", "sim.yaml"):
        params = yaml.safe_load((folder / name).read_text())
        (site_file,) = {v["site_file"] for v in params.values() for v in [v["ros__parameters"]]}
        assert Path(site_file).is_absolute(), name
        assert Path(site_file).samefile(tmp_path / "short_trial.yaml"), name


def test_a_flights_drone_is_drawn_from_its_launch(tmp_path):
    """The model counts from the launch; a drone held in view before it is learnt into the background, and the ghost
    it leaves at its start kept the detector from confirming a 2.6 s crossing (docs/trial.md)."""
    write_site(tmp_path)
    site = load_site(tmp_path / "short_trial.yaml")
    write_solution(site, tmp_path / "solution.json")
    runner = TrialRunner(site, tmp_path / "short_trial.yaml", scenario_pairs(site, tmp_path / "solution.json"),
                         tmp_path / "out", FlightSettings(record=False))
    try:
        runner._prepare(draw_flight(0, 0, 0), launch=1.9e9)
    finally:
        runner.close()
    sim = yaml.safe_load(next((tmp_path / "out").rglob("sim.yaml")).read_text())
    assert sim["/**"]["ros__parameters"]["drone_from_launch"] is True
