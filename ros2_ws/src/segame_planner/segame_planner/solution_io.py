"""Solution JSON (docs/solution-format.md): everything needed to recompute P_d without this library."""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import ConfigDict, Field
from segame_common.bounded_load import LoadError, load_json, read_bounded
from segame_common.site_schema import (
    MAX_MISSIONS,
    MAX_SENSORS,
    MAX_STEPS,
    MAX_VERTICES,
    Coordinate,
    Identifier,
    Number,
    Point,
    Positive,
    Strict,
    Text,
)
from segame_common.validation import validate

from .model import alpha_from_range, mounts_of, placement_constants, sensor_constants, sigmoid_sharpness
from .records import GameSolution
from .site import Mission, Site, SiteError, parse_model, refuse_unless_regular

FORMAT = "segame-solution/1"


def _clean(value: Any) -> Any:
    """JSON-safe copy: arrays to lists, non-finite floats refused (no NaN is ever written)."""
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        return _clean(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError("refusing to write a non-finite number to a solution file")
    return value


def sensor_records(site: Site, positions: np.ndarray) -> list[dict]:
    """Each sensor's mount and schedule: the placement's own schedules when it carries them (schedules.py)."""
    m = site.model
    consts = placement_constants(sensor_constants(site), positions)
    return [{
        "id": s.id, "kind": s.kind, "building": s.building, "position": mounts_of(positions)[j].tolist(),
        "range": s.range, "fov": s.fov, "alpha": alpha_from_range(s.range, m.decay_at_range),
        "sharpness": sigmoid_sharpness(s.fov, m.fov_sharpness) if s.directional else 0.0,
        "psi0": float(consts.psi0[j]), "half_sweep": float(consts.half_sweep[j]), "period": float(consts.period[j]),
        "phase": float(consts.phase[j]),
    } for j, s in enumerate(site.sensors)]


def check_inside_map(site: Site, path: np.ndarray | None, what: str) -> None:
    """Refuse to write a path with a waypoint outside the map: a reader may check the bounds exactly."""
    if path is None:
        return
    x0, x1, y0, y1 = site.bounds
    p = np.asarray(path, dtype=float)
    outside = ~((p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1))
    if outside.any():
        k = int(np.flatnonzero(outside)[0])
        raise ValueError(f"refusing to write {what}: waypoint {k} {p[k].tolist()} is outside the map "
                         f"{list(site.bounds)}")


def solution_to_dict(sol: GameSolution) -> dict:
    site = sol.site
    for what, path in (("path", sol.path), ("initial.path", sol.initial_path), ("global_path", sol.global_path),
                       ("robust.path", None if sol.robust is None else sol.robust.path)):
        check_inside_map(site, path, what)
    mi = site.missions[sol.path_mission]  # the mission `path` flies
    doc = {
        "format": FORMAT,
        "site": {"name": site.name, "hash": site.site_hash, "frame_id": site.frame_id, "bounds": list(site.bounds)},
        "model": asdict(site.model),
        "mission": {**mission_ends(mi), "max_speed": mi.max_speed, "horizon": mi.horizon,
                    "steps": mi.steps, "dt": mi.dt, "launch_offset": mi.launch_offset, "clearance": mi.clearance},
        "buildings": [{"id": b.id, "vertices": b.vertices} for b in site.buildings],
        "sensors": sensor_records(site, sol.positions),
        "path": {"waypoints": sol.path, "times": mi.step_times},
        "result": {
            "status": sol.status, "status_text": sol.status_text, "hazard": sol.hazard,
            "detection_probability": sol.detection_probability, "attacker_residual": sol.attacker_residual,
            "defender_residual": sol.defender_residual, "rounds": sol.rounds,
            "reinitializations": sol.reinitializations, "solve_seconds": sol.solve_seconds,
            "build_seconds": sol.build_seconds,
            "global_detection_probability": sol.global_detection_probability,
            "exploitability": sol.exploitability,
        },
        "initial": {"path": sol.initial_path, "positions": sol.initial_positions},
        "global_path": sol.global_path,
        "history": [asdict(r) for r in sol.history],
        "robust": None if sol.robust is None else {
            "positions": sol.robust.positions, "path": sol.robust.path, "hazard": sol.robust.hazard,
            "detection_probability": sol.robust.detection_probability,
            "lne_placement_detection_probability": sol.robust.start_detection_probability,
            "rounds": sol.robust.rounds, "paths": sol.robust.paths},
        "options": asdict(sol.options),
        "timings": sol.timings,
    }
    if len(site.missions) > 1:
        add_missions(doc, sol)
    return _clean(doc)


def mission_ends(mission: Mission) -> dict:
    """Where a mission starts and ends: its start and goal (the nominal ones with an entry or a goal region), and
    its entry segment and goal region's vertices when it has them."""
    ends = {"start": mission.start, "goal": mission.goal}
    if mission.entry is not None:
        ends["entry"] = mission.entry
    if mission.goal_region is not None:
        ends["goal_region"] = mission.goal_region.vertices
    return ends


def add_missions(doc: dict, sol: GameSolution) -> None:
    """A site of several missions: every start and goal, and which of them each path flies (entries.py)."""
    doc["missions"] = [mission_ends(m) for m in sol.site.missions]
    doc["result"].update({"path_mission": sol.path_mission, "attacker_mission": sol.attacker_mission,
                          "mission_detection_probabilities": list(sol.mission_detection_probabilities)})
    if doc["robust"] is not None:
        doc["robust"].update({"mission": sol.robust.mission, "mission_detection_probabilities":
                              list(sol.robust.mission_detection_probabilities)})


def write_solution(sol: GameSolution, path: str | Path) -> None:
    text = json.dumps(solution_to_dict(sol), indent=1, allow_nan=False)
    Path(path).write_text(text + "\n")


MAX_SOLUTION_BYTES = 64 * 1024 * 1024  # a 2000-step, 200-sensor solution with its history is a few MB


class SolutionSensor(Strict):
    model_config = ConfigDict(extra="forbid", frozen=True)
    id: Identifier
    kind: Literal["directional", "omni"]
    building: Identifier
    position: Point
    range: Positive
    fov: Number
    alpha: Number
    sharpness: Number
    psi0: Number
    half_sweep: Number
    period: Positive
    phase: Number = 0.0  # [rad]; files written before schedules were defender variables have none


class SolutionPath(Strict):
    waypoints: Annotated[list[Point], Field(min_length=3, max_length=MAX_STEPS + 1)]
    times: Annotated[list[Number], Field(min_length=3, max_length=MAX_STEPS + 1)]


class SolutionMission(Strict):
    start: Point  # the nominal one with an entry
    goal: Point  # the nominal one with a goal region
    entry: tuple[Point, Point] | None = None
    goal_region: Annotated[list[Point], Field(min_length=3, max_length=MAX_VERTICES)] | None = None


class SolutionSite(Strict):
    name: Text
    hash: Annotated[str, Field(strict=True, max_length=64)]
    frame_id: Identifier
    bounds: tuple[Coordinate, Coordinate, Coordinate, Coordinate]


class SolutionFile(Strict):
    """docs/solution-format.md. The parts `evaluate` reads are typed exactly; the record of how the
    solve went (history, timings, options, result) is kept as written."""

    format: Literal["segame-solution/1"]
    site: SolutionSite
    model: dict
    mission: dict
    buildings: list
    sensors: Annotated[list[SolutionSensor], Field(min_length=1, max_length=MAX_SENSORS)]
    path: SolutionPath
    result: dict
    initial: dict
    global_path: list | None
    history: list
    robust: dict | None
    options: dict
    timings: dict
    # several missions only: each one's start and goal; result.path_mission, result.attacker_mission index them
    missions: Annotated[list[SolutionMission], Field(min_length=2, max_length=MAX_MISSIONS)] | None = None


def read_solution(path: str | Path) -> SolutionFile:
    """Load a solution file and check it against its schema; SiteError names what is wrong."""
    refuse_unless_regular(path, "solution")
    try:
        doc = load_json(read_bounded(path, "solution", MAX_SOLUTION_BYTES), "solution", MAX_SOLUTION_BYTES)
    except LoadError as exc:
        raise SiteError(exc.field, exc.problem) from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise SiteError("solution.format", f"expected {FORMAT!r}; was the file written by `segame solve`?")
    solution: SolutionFile = validate(SolutionFile, doc, prefix="solution", error=SiteError)
    parse_model(solution.model, where="solution.model")
    return solution


def solution_arrays(doc: SolutionFile, site: Site) -> tuple[np.ndarray, np.ndarray]:
    """(path (N+1, 2), positions (M, 2)) of a solution, checked against the site's sensors and steps; when the
    site lets the defender choose the schedules, the placement carries the file's schedules: (M, 6)."""
    path = np.asarray(doc.path.waypoints, dtype=float)
    ids = [s.id for s in doc.sensors]
    if ids != [s.id for s in site.sensors]:
        raise SiteError("solution.sensors", f"sensor ids {ids} do not match the site's "
                        f"{[s.id for s in site.sensors]}; evaluate against the site it was solved for")
    if path.shape != (site.mission.steps + 1, 2):
        raise SiteError("solution.path.waypoints", f"has shape {path.shape}, the site needs "
                        f"({site.mission.steps + 1}, 2)")
    positions = np.asarray([s.position for s in doc.sensors], dtype=float)
    for j, (p, s) in enumerate(zip(positions, site.sensors, strict=True)):
        gap = abs(float(site.building(s.building).signed_distance(p)))
        if gap > 1.0:
            raise SiteError(f"solution.sensors[{j}].position", f"{p.tolist()} is {gap:.2f} m off building "
                            f"{s.building!r}; a sensor must be mounted on its building's boundary")
    if site.schedules.optimise:
        positions = np.hstack([positions, [[s.psi0, s.half_sweep, s.period, s.phase] for s in doc.sensors]])
    return path, positions
