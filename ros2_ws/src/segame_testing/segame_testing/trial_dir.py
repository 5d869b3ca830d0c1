"""A small `segame trial` folder written without flying (the trial report's tests): the short trial's site, a
solution file made from chosen pairs, each flight's plan by segame_trial's own builder, records written by hand
with figures chosen in advance, and tiny MCAP bags by segame_viewer's BagWriter whose sightings have known
bearing errors against the bag's truth.

Flights (short trial site: one camera, cam1):
- (a0,d0) #0: 6 sightings of track 1 at +-0.5 deg from truth (matched), 2 of track 2 at +20 deg (unmatched);
- (a0,d0) #1: no sighting, and the bag's truth ends 2 s before the window does;
- (a0,d*) #0: a record and a plan, no bag;
- (a*,d*) #0: 3 sightings of track 1 at +1.0 deg (matched);
- (a*,d0): no flight.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from segame_testing.sites import short_trial_site_dict

LAUNCH = 1.9e9  # [s, UTC] the first flight's
D_STAR = (18.0, 15.0)  # [m] d*'s camera, on the hut's west wall
A_STAR_Y = 8.0  # [m] a*'s crossing, a metre south of a0's


@dataclass(frozen=True)
class PlannedFlight:
    scenario: str
    flight: int
    sweep_phase: float
    errors_deg: tuple[float, ...]  # each sighting's bearing minus truth's at its stamp [deg]
    tracks: tuple[int, ...]  # each sighting's track id
    offset: float = 2.0  # [s] after launch, the first sighting; then one every 0.5 s
    bag: bool = True
    truth_until: float = math.inf  # [s] after launch, the bag's last truth (a recorder that lost it)


FLIGHTS = (
    PlannedFlight("(a0,d0)", 0, 0.25, (0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 20.0, 20.0), (1, 1, 1, 1, 1, 1, 2, 2)),
    PlannedFlight("(a0,d0)", 1, 0.75, (), (), truth_until=6.0),
    PlannedFlight("(a0,d*)", 0, 0.5, (), (), bag=False),
    PlannedFlight("(a*,d*)", 0, 0.1, (1.0, 1.0, 1.0), (1, 1, 1), offset=3.0),
)
GATE_DEG = 3.0  # the scorer's bearing gate: what is matched below


def write_site(folder: Path) -> Path:
    path = folder / "short_trial.yaml"
    path.write_text(yaml.safe_dump(short_trial_site_dict()))
    return path


def write_solution(site, path: Path) -> None:
    """A solution file (docs/solution-format.md) whose path is a* and whose placements are d0 and d*."""
    from segame_planner.bilevel import straight_path
    from segame_planner.solution_io import FORMAT, sensor_records

    m = site.mission
    a_star = straight_path(site) + np.array([0.0, A_STAR_Y - m.start[1]])
    d0 = np.array([site.sensors[0].initial_position], dtype=float)
    doc = {"format": FORMAT, "site": {"name": site.name, "hash": site.site_hash, "frame_id": site.frame_id,
                                      "bounds": list(site.bounds)},
           "model": {"peak_detection": site.model.peak_detection}, "mission": {}, "buildings": [],
           "sensors": sensor_records(site, np.array([D_STAR])), "path": {"waypoints": a_star.tolist(),
                                                                        "times": list(m.step_times)},
           "result": {}, "initial": {"positions": d0.tolist()}, "global_path": None, "history": [], "robust": None,
           "options": {}, "timings": {}}
    path.write_text(json.dumps(doc))


def definition(type_name: str) -> str:
    from ament_index_python.packages import get_package_share_directory
    from segame_viewer.message_definitions import ros2msg_definition

    return ros2msg_definition(type_name, lambda p: Path(get_package_share_directory(p)))


def write_bag(path: Path, plan, mounts: dict, planned: PlannedFlight) -> None:
    """Truth along the plan's waypoints at 10 Hz from 1 s before launch to 1 s after the end, cam1's sweep at
    10 Hz, and the planned sightings at their chosen errors from truth's bearing."""
    from geometry_msgs.msg import Point
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from segame_common.time_conversions import time_from_seconds
    from segame_msgs.msg import PtzState, SensorMount, SensorMountArray, Sighting, SightingArray
    from segame_viewer.recording import BagWriter
    from std_msgs.msg import Header

    bag = BagWriter(path, definition, max_bytes=10 ** 7)
    for topic, type_name in (("/segame/plan/mounts", "segame_msgs/msg/SensorMountArray"),
                             ("/segame/sim/truth", "nav_msgs/msg/Odometry"),
                             ("/segame/sightings", "segame_msgs/msg/SightingArray"),
                             ("/segame/ptz/cam1/state", "segame_msgs/msg/PtzState")):
        bag.add_topic(topic, type_name)
    (cx, cy, cz), = mounts.values()
    t0 = plan.launch_time - 1.0
    bag.write("/segame/plan/mounts", serialize_message(SensorMountArray(plan_id=plan.plan_id, mounts=[
        SensorMount(sensor_id="cam1", position=Point(x=cx, y=cy, z=cz))])), int(t0 * 1e9))
    times, xy = np.asarray(plan.times) + plan.launch_time, np.asarray(plan.waypoints)
    sightings = {round(planned.offset + 0.5 * i, 1): (e, k)
                 for i, (e, k) in enumerate(zip(planned.errors_deg, planned.tracks, strict=True))}
    for step in range(int(round((times[-1] + 1.0 - t0) * 10)) + 1):
        t = t0 + 0.1 * step
        header = Header(stamp=time_from_seconds(t), frame_id="map")
        x, y = np.interp(t, times, xy[:, 0]), np.interp(t, times, xy[:, 1])
        truth = Odometry(header=header)
        truth.pose.pose.position = Point(x=float(x), y=float(y), z=plan.altitude)
        if t <= plan.launch_time + planned.truth_until + 1e-6:
            bag.write("/segame/sim/truth", serialize_message(truth), int(t * 1e9))
        pan = math.radians(270.0) + math.radians(10.0) * math.sin(0.5 * (t - t0))
        bag.write("/segame/ptz/cam1/state", serialize_message(PtzState(
            header=header, camera_id="cam1", plan_id=plan.plan_id, commanded_pan=pan, measured_pan=pan + 0.01,
            measured_valid=True)), int(t * 1e9))
        if (key := round(t - plan.launch_time, 1)) in sightings:
            error, track = sightings[key]
            bearing = math.atan2(y - cy, x - cx) + math.radians(error)
            s = Sighting(header=header, camera_id="cam1", plan_id=plan.plan_id, track_id=track, bearing=bearing,
                         ray_origin=Point(x=cx, y=cy, z=cz))
            bag.write("/segame/sightings", serialize_message(SightingArray(header=header, sightings=[s])),
                      int(t * 1e9))
    bag.close()


def record_of(planned: PlannedFlight, duration: float) -> dict:
    """The record the scorer gives such a flight, written from the plan's figures (not by scoring)."""
    matched = [e for e in planned.errors_deg if abs(e) <= GATE_DEG]
    first = [planned.offset + 0.5 * i for i, e in enumerate(planned.errors_deg) if abs(e) <= GATE_DEG]
    tracks = set(planned.tracks)
    false = {k for k in tracks if all(abs(e) > GATE_DEG for e, j in zip(planned.errors_deg, planned.tracks,
                                                                          strict=True) if j == k)}
    return {"scenario": planned.scenario, "flight": planned.flight, "sweep_phase": planned.sweep_phase,
            "wind": [0.0, 0.0], "clutter_seed": 7, "detected": bool(matched),
            "time_to_detection": first[0] if first else None, "sightings": len(planned.errors_deg),
            "matched": len(matched),
            "bearing_rms": math.radians(math.sqrt(np.mean(np.square(matched)))) if matched else None,
            "tracks": len(tracks), "false_tracks": len(false), "duration": duration, "seconds_in_view": 4.5,
            "wall": 40.0}


def write_trial_dir(folder: Path, calibrated_peak: float | None = 0.3) -> tuple[Path, Path]:
    """(site file, trial folder) of FLIGHTS; `calibrated.yaml` with that peak_detection when given."""
    from segame_planner.site import load_site
    from segame_trial.flights import flight_mounts, flight_plan, flight_window, scenario_pairs, write_json
    from segame_trial.run import BAG, flight_folder

    site_file, out = write_site(folder), folder / "trial"
    out.mkdir()
    site = load_site(site_file)
    write_solution(site, out / "solution.json")
    pairs = scenario_pairs(site, out / "solution.json")
    lines = []
    for k, planned in enumerate(FLIGHTS):
        window = flight_window(site, pairs[planned.scenario])
        launch = LAUNCH + 100.0 * k
        plan = flight_plan(site, pairs[planned.scenario], window, f"plan-{k}", launch, planned.sweep_phase, 4.0)
        flight = flight_folder(out, planned.scenario, planned.flight)
        flight.mkdir(parents=True)
        write_json(flight / "plan.json", plan)
        if planned.bag:
            write_bag(flight / BAG, plan, flight_mounts(site, plan), planned)
        lines.append(json.dumps(record_of(planned, plan.times[-1])))
    (out / "records.jsonl").write_text("\n".join(lines) + "\n")
    if calibrated_peak is not None:
        (out / "calibrated.yaml").write_text(yaml.safe_dump({"model": {"peak_detection": calibrated_peak}}))
    return site_file, out
