"""Small sites for solver tests (kept apart so tests build them without the bundled files)."""

from __future__ import annotations

import copy

import yaml
from segame_planner.site import bundled_site

CASE_STUDY = bundled_site("case_study")


def case_study_dict() -> dict:
    return yaml.safe_load(CASE_STUDY.read_text())


def tiny_site_dict(steps: int = 5) -> dict:
    """One building, one sensor of each kind, few steps: small enough for brute force."""
    return {
        "name": "tiny",
        "map": {"x_min": 0.0, "x_max": 10.0, "y_min": 0.0, "y_max": 10.0},
        "attacker": {"start": [1.0, 1.0], "goal": [9.0, 9.0], "max_speed": 2.0, "horizon": float(steps),
                     "steps": steps, "clearance": 0.5},
        "model": {"peak_detection": 0.2},
        "sensor_types": {"directional": {"range": 6.0, "fov_deg": 40.0}, "omni": {"range": 4.0}},
        "buildings": [{"id": "b", "vertices": [[4, 4], [6, 4], [6, 6], [4, 6]]}],
        "sensors": [{"id": "d", "kind": "directional", "building": "b", "psi0_deg": 90, "pan_rate_deg_s": 20},
                    {"id": "o", "kind": "omni", "building": "b"}],
    }


DELETE = object()  # `modified(..., DELETE)` removes the key; None sets a YAML null


def modified(base: dict, path: str, value) -> dict:
    """Deep copy of `base` with the dotted/indexed `path` set to `value` (DELETE removes the key)."""
    doc = copy.deepcopy(base)
    keys = [int(k) if k.isdigit() else k for k in path.replace("[", ".").replace("]", "").split(".")]
    target = doc
    for k in keys[:-1]:
        target = target[k]
    if value is DELETE:
        del target[keys[-1]]
    else:
        target[keys[-1]] = value
    return doc


def short_trial_site_dict() -> dict:
    """The short trial's site (tests/test_trial_system.py, bench_trial.py's tiny run): one camera on a hut,
    sweeping south, and an 8 s crossing 4 m in front of it at 0.375 m/s, in view most of it at 6-7 px in
    160x90 (cheap frames: the sim and the detector keep a few frames a second on a loaded machine; slow, so
    that the drone stays several seconds in the camera's 30 deg whatever the sweep's phase); the model's FOV
    is the sim camera's (`segame trial` sets the sim's view to it)."""
    return {
        "name": "short_trial",
        "map": {"x_min": 0.0, "x_max": 40.0, "y_min": 0.0, "y_max": 25.0},
        "attacker": {"start": [18.5, 9.0], "goal": [21.5, 9.0], "max_speed": 1.0, "horizon": 8.0, "steps": 8,
                     "clearance": 1.0},
        "model": {"peak_detection": 0.5, "decay_at_range": 0.2, "sigma": 0.01, "fov_sharpness": 4.0},
        "sensor_types": {"directional": {"range": 10.0, "fov_deg": 30.0, "half_sweep_deg": 10.0}},
        "buildings": [{"id": "hut", "vertices": [[18, 13], [22, 13], [22, 17], [18, 17]]}],
        "sensors": [{"id": "cam1", "kind": "directional", "building": "hut", "psi0_deg": 270, "pan_rate_deg_s": 2,
                     "position": [20.0, 13.0]}],
    }


def missions_site_dict() -> dict:
    """Two missions across a 40 x 30 m yard with one hut in its middle, watched by two sensors on the hut: mission 0
    flies past the hut, mission 1 along the yard's south edge, 12 m from its wall (the intruder's best entry is
    not the first listed)."""
    return {
        "name": "two_missions",
        "map": {"x_min": 0.0, "x_max": 40.0, "y_min": 0.0, "y_max": 30.0},
        "attacker": {"missions": [{"start": [2.0, 15.0], "goal": [38.0, 15.0]},
                                  {"start": [2.0, 1.5], "goal": [38.0, 1.5]}],
                     "max_speed": 2.5, "horizon": 20.0, "steps": 20, "clearance": 0.5},
        "model": {"peak_detection": 0.2},
        "sensor_types": {"directional": {"range": 10.0, "fov_deg": 40.0}, "omni": {"range": 8.0}},
        "buildings": [{"id": "hut", "vertices": [[18, 13], [22, 13], [22, 17], [18, 17]]}],
        "sensors": [{"id": "d", "kind": "directional", "building": "hut", "psi0_deg": 90, "pan_rate_deg_s": 20},
                    {"id": "o", "kind": "omni", "building": "hut"}],
    }
