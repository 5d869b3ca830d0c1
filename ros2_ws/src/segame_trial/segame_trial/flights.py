"""What one flight of the trial flies, without ROS: the scenario's pair, the flown window, the plan file the
`trial_plan` node publishes, the predicted P_d of that very flight, and the facility description.

A scenario pairs a path with a placement (trial.SCENARIOS): a0 is segame_planner's straight path, a* the
solution's path; d0 the solution's first placement (`initial.positions`), d* its placement. The solution is
computed once per site (`segame solve`, kept in the trial's folder).

The flown window: the steps of the path from the first to the last that a directional camera can see at some
point of its sweep, within its range plus `margin` and its swept arc widened by half its view plus ANGLE_MARGIN
(only directional cameras are simulated; the sim serves no omni sensor), so a flight does not spend minutes where
no camera can see it; when no camera can, the steps within some camera's range plus `margin`. The flight's
predicted P_d is the model's for the same window, the same cameras and the flight's own sweep phase: the schedule
epoch is the planned one moved back by `sweep_phase` times the longest sweep period of the plan (one epoch for
every camera: the plan's invariant), so each flight flies the phase it draws and the scenario's predicted column
is the mean over its flights.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

WINDOW_MARGIN = 5.0  # [m] beyond a camera's range, where a flight's window begins and ends
ANGLE_MARGIN = math.radians(10.0)  # [rad] beyond the arc a camera's view sweeps, where a window begins and ends
MAX_PLAN_BYTES = 1024 * 1024


@dataclass(frozen=True)
class Pair:
    """One scenario's path (N+1, 2) [m] at the site's step times and placement (M, 2) [m]."""

    path: np.ndarray
    positions: np.ndarray


def scenario_pairs(site, solution_file: str | Path) -> dict[str, Pair]:
    """The four scenarios' pairs from a `segame solve --out` file of `site`."""
    from segame_planner.bilevel import straight_path
    from segame_planner.solution_io import read_solution, solution_arrays

    from .trial import SCENARIOS, scenario_name

    doc = read_solution(solution_file)
    lne_path, lne_positions = solution_arrays(doc, site)
    initial = np.asarray(doc.initial["positions"], dtype=float)
    if initial.shape != lne_positions.shape:
        raise ValueError(f"{solution_file}: initial.positions has shape {initial.shape}, the placement "
                         f"{lne_positions.shape}")
    paths = {"a0": straight_path(site), "a*": lne_path}
    placements = {"d0": initial, "d*": lne_positions}
    return {scenario_name(a, d): Pair(paths[a], placements[d]) for a, d in SCENARIOS}


def camera_indices(site) -> list[int]:
    return [j for j, s in enumerate(site.sensors) if s.directional]


def flight_mounts(site, plan: FlightPlan) -> dict[str, tuple[float, float, float]]:
    """Each directional camera's mount in the flight (its plan's placement, the site's mount height) [m]."""
    return {site.sensors[j].id: (*plan.positions[j], site.sensors[j].mount_height) for j in camera_indices(site)}


def _near(site, pair: Pair, j: int, margin: float) -> np.ndarray:
    """Which waypoints of the pair's path are within camera j's range plus `margin` of its mount."""
    return np.hypot(*(pair.path - pair.positions[j, :2]).T) <= site.sensors[j].range + margin


def _seen(site, pair: Pair, margin: float) -> np.ndarray:
    """Which waypoints of the pair's path some directional camera can see at some point of its sweep: within its
    range plus `margin` of its mount and within its swept arc (the placement's schedule, psi0 +- half_sweep)
    widened by half its view plus ANGLE_MARGIN."""
    from segame_planner.model import SCHEDULE_COLUMNS, placement_constants, sensor_constants

    consts = placement_constants(sensor_constants(site), pair.positions)
    psi0, half = (np.asarray(getattr(consts, name), dtype=float) for name in SCHEDULE_COLUMNS[:2])
    seen = np.zeros(len(pair.path), dtype=bool)
    for j in camera_indices(site):
        dx, dy = (pair.path - pair.positions[j, :2]).T
        off = np.abs((np.arctan2(dy, dx) - psi0[j] + math.pi) % (2.0 * math.pi) - math.pi)
        seen |= _near(site, pair, j, margin) & (off <= abs(half[j]) + site.sensors[j].fov / 2.0 + ANGLE_MARGIN)
    return seen


def flight_window(site, pair: Pair, margin: float = WINDOW_MARGIN) -> tuple[int, int]:
    """(first, last) waypoint index of the flown window, one waypoint either side of the steps a camera can see
    (_seen); of those within a camera's range plus `margin` when none can; the whole path when no camera comes
    near it."""
    near = _seen(site, pair, margin)
    for j in camera_indices(site) if not near.any() else ():
        near |= _near(site, pair, j, margin)
    if not near.any():
        return 0, len(pair.path) - 1
    idx = np.flatnonzero(near)
    return int(max(idx[0] - 1, 0)), int(min(idx[-1] + 1, len(pair.path) - 1))


def simulated_cameras(site, pairs, margin: float = WINDOW_MARGIN) -> list[str]:
    """The directional cameras the trial's sim serves for flights of `pairs` (an iterable of Pair): those some
    pair's flown window comes within range plus `margin` of, the same reach that bounds the window; every
    directional camera when none does. A camera the path never comes that near would see the drone only beyond
    its range, where the model gives it next to no hazard and (at the trial's 640x360 and the bundled sites' 30
    deg view, 4 px within 27.5 m) under the floor's 4 px; it would cost a render, an encoder, a driver and a
    detector of the machine the other cameras share."""
    keep = set()
    for pair in pairs:
        first, last = flight_window(site, pair, margin)
        flown = Pair(pair.path[first:last + 1], pair.positions)
        keep |= {j for j in camera_indices(site) if _near(site, flown, j, margin).any()}
    return [site.sensors[j].id for j in camera_indices(site) if j in keep or not keep]


def sweep_period(site) -> float:
    """The longest sweep period of the site's directional cameras [s]: what a flight's phase is a fraction of."""
    return max(site.sensors[j].period for j in camera_indices(site))


PAN_END_STOP = 355.0  # [deg] the sim's RLC-823A pans 0..355 clockwise from its home (segame_sim's PanModelConfig)
HOME_MARGIN = 10.0  # [deg] the sim's own choice: pan 0 this far counter-clockwise of a camera's first sweep


def camera_homes(site, placements: list[np.ndarray]) -> dict[str, float]:
    """Per directional camera, a home heading [rad, map] from which the sweep of every placement lies within the
    pan's end stops, so one sim serves every scenario by moving its cameras (`sim`'s `camera_homes`): the sim's own
    home for the first placement when it serves all, else the heading on a 0.5 deg grid with the most room to
    the stops. A camera no home serves for all placements is left out (the sim homes it on its first plan)."""
    from segame_planner.model import SCHEDULE_COLUMNS, placement_constants, sensor_constants

    base = sensor_constants(site)
    consts = [placement_constants(base, np.asarray(positions, dtype=float)) for positions in placements]
    sweeps = {site.sensors[j].id: [(math.degrees(float(getattr(c, SCHEDULE_COLUMNS[0])[j])),
                                    abs(math.degrees(float(getattr(c, SCHEDULE_COLUMNS[1])[j])))) for c in consts]
              for j in camera_indices(site)}

    def room(home: float, arcs) -> float:  # [deg] the least distance of a sweep end to an end stop
        return min(min((home - psi) % 360.0 - half, PAN_END_STOP - (home - psi) % 360.0 - half) for psi, half in arcs)

    homes = {}
    for sid, arcs in sweeps.items():
        first = arcs[0][0] + arcs[0][1] + HOME_MARGIN
        if room(first, arcs) >= 0.0:
            homes[sid] = math.radians(first)
            continue
        best = max(np.arange(0.0, 360.0, 0.5), key=lambda h: room(float(h), arcs))
        if room(float(best), arcs) >= 0.0:
            homes[sid] = math.radians(float(best))
    return homes


def flight_prediction(site, pair: Pair, window: tuple[int, int], sweep_phase: float,
                      model: dict | None = None) -> float:
    """The model's P_d of the flight: directional cameras only, steps of the window, the flight's sweep phase,
    with the site's constants or a calibrated `model:` section over them."""
    from segame_planner.model import detection_probability, hazard_per_sensor
    from segame_planner.site import parse_model

    if model:
        site = site.with_model(**{k: getattr(parse_model(model, base=site.model), k) for k in model})
    offset = site.mission.launch_offset + sweep_phase * sweep_period(site)
    shifted = replace(site, mission=replace(site.mission, launch_offset=offset))
    terms = hazard_per_sensor(pair.path, pair.positions, shifted)  # (M, N): step k covers [t_k, t_k+1)
    first, last = window
    return detection_probability(float(np.sum(terms[camera_indices(site), first:last])))


class FlightPlan(BaseModel):
    """The plan file of one flight (JSON), what the `trial_plan` node publishes as the latched plan."""

    model_config = ConfigDict(extra="forbid")
    plan_id: str = Field(min_length=1, max_length=128)
    epoch: float = Field(gt=0.0, allow_inf_nan=False, description="[s, UTC] the pan schedules' epoch")
    launch_time: float = Field(gt=0.0, allow_inf_nan=False, description="[s, UTC] the drone leaves waypoints[0]")
    positions: list[tuple[float, float]] = Field(min_length=1, max_length=1000, description="[m] per site sensor")
    waypoints: list[tuple[float, float]] = Field(min_length=2, max_length=100_000, description="[m]")
    times: list[float] = Field(min_length=2, max_length=100_000, description="[s] after launch_time, increasing")
    altitude: float = Field(3.0, gt=0.0, le=500.0, description="[m] of every waypoint")


def read_flight_plan(path: str | Path) -> FlightPlan:
    """The plan file at `path`, checked; ValueError (one line naming the field) otherwise."""
    from segame_common.bounded_load import load_json, read_bounded
    from segame_common.validation import validate

    name = str(path)
    plan = validate(FlightPlan, load_json(read_bounded(path, name, MAX_PLAN_BYTES), name, MAX_PLAN_BYTES), prefix=name)
    if len(plan.times) != len(plan.waypoints):
        raise ValueError(f"{name}.times: {len(plan.times)} times for {len(plan.waypoints)} waypoints")
    if any(b <= a for a, b in zip(plan.times, plan.times[1:], strict=False)):
        raise ValueError(f"{name}.times: must increase")
    return plan


def flight_plan(site, pair: Pair, window: tuple[int, int], plan_id: str, launch: float, sweep_phase: float,
                altitude: float) -> FlightPlan:
    """The flown window of `pair` launched at `launch` [s, UTC]; the epoch is the one the window's first step
    has in the plan, moved back by the flight's sweep phase."""
    first, last = window
    m = site.mission
    epoch = launch - m.launch_offset - first * m.dt - sweep_phase * sweep_period(site)
    times = m.dt * np.arange(last - first + 1)
    return FlightPlan(plan_id=plan_id, epoch=epoch, launch_time=launch,
                      positions=[tuple(map(float, p)) for p in pair.positions],
                      waypoints=[tuple(map(float, p)) for p in pair.path[first:last + 1]],
                      times=[float(t) for t in times], altitude=altitude)


def flight_seconds(site, window: tuple[int, int]) -> float:
    return (window[1] - window[0]) * site.mission.dt


def write_json(path: Path, model: BaseModel) -> Path:
    path.write_text(model.model_dump_json(indent=1) + "\n")
    return path


def unique_plan_id(site_hash: str, scenario: str, flight: int, launch: float) -> str:
    tag = scenario.strip("()").replace(",", "-").replace("*", "s")
    return f"{site_hash[:12]}-trial-{tag}-{flight}-{int(math.floor(launch))}"
