"""The trial's flights: for each pending (scenario, flight), the flight's plan flown by one facility (the plan's
`trial_plan` node, the sim, a `ptz_driver` and a `detector` per camera) started by segame_bringup's supervisor for
the first flight and kept running for the next ones, scored while it runs.

Each flight has its folder `<out>/flights/<scenario>-<flight>/`: the plan file, the params the nodes start
with (or are set to), the facility description and the sim's per-camera truth CSVs; the nodes' logs are in the
folder of the facility's first flight (`logs.txt` names it). The per-camera nodes are `per_camera` templates of
the sim's cameras file (segame_bringup expands them once the sim has written it). The next flight goes to the
running nodes through their ROS parameters: the sim's `seed`, `wind_x`, `wind_y` and `truth_log_dir` in one set
(a new flight: no drone until the next path, every camera's clutter of the seed, docs/sim.md), then
`trial_plan`'s `plan_file` (the sim moves its cameras to the plan's mounts, home headings kept; the drivers phase
to the new epoch; the detectors name the plan); a recorder per flight (unless `--no-record`). A placement the sim's
cameras cannot reach from their home headings gets a facility of its own.
The launch time is fixed in the plan before the flight is sent (the sim flies on a grid anchored at it): a
facility not ready, or whose detectors' backgrounds have not learnt `WARM_SECONDS` of stream time each (their
/diagnostics), `READY_MARGIN` before its launch is stopped and the flight flown again in a fresh one with twice
the start-up budget (a flight that fails `ATTEMPTS` times is not recorded: a rerun flies it). Each facility's
budget is adapted from the last ones'.
"""

from __future__ import annotations

import csv
import math
import os
import random
import secrets
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .flights import (
    Pair,
    camera_homes,
    camera_indices,
    flight_mounts,
    flight_plan,
    flight_seconds,
    flight_window,
    simulated_cameras,
    unique_plan_id,
    write_json,
)
from .trial import FlightDraw, FlightRecord, RecordFile, flight_record

READY_MARGIN = 2.0  # [s] the facility must be ready, its detectors warm, this long before the launch
ATTEMPTS = 3  # a flight's tries before it is left for a rerun
# [s] of stream time each detector's background has learnt before the launch (15 frames at the trial's 10 fps; a
# loaded machine that judges fewer frames learns the same scene in the same stream time, segame_detector's
# stream_time.py)
WARM_SECONDS = 1.5
TAIL = 1.5  # [s] listened to after the flight's end (the detector's last frames)
# [s] from sending the next flight to a running facility to its launch, at least: the drivers phase to the new
# epoch, the detectors report on /diagnostics (1 Hz) that they are still warm; the window's first step is out of
# every camera's reach, so the drone waits there while the pans settle. Then adapted as the start-up budget is,
# and doubled after a next flight that was late (the facility kept)
NEXT_LEAD = 6.0
# [s] more when the cameras move to the other placement: each detector's background, warped with the pan, meets a
# scene it has not seen and learns it again (not measured: about the first flight's warm-up at this trial's rates)
MOVE_LEAD = 6.0
PARAMETER_TIMEOUT = 10.0  # [s] a node's parameter service answers a set within this
# added niceness of the per-camera nodes: the sim stands for five cameras' own hardware, and as one process among
# eleven it had one eleventh of the CPU (a process's fair share: 11-15 %, 0.1-0.3 frames/s per camera, each stream
# stalling past the detector's 3 s read deadline); below it the consumers take what the cameras leave
CONSUMER_NICE = 5
BAG = "flight.mcap"
FRAME_COLUMNS = ("camera_id", "time_s", "range_m", "off_axis_rad", "hit")


@dataclass
class FlightSettings:
    width: int = 640
    height: int = 360
    fps: float = 10.0
    hfov: float = 1.5184364492350666  # [rad] the sim's default camera
    altitude: float = 3.0  # [m]
    startup: float = 45.0  # [s] from writing the plan to the launch, the first flight's; then adapted
    min_startup: float = 6.0  # [s]
    max_wind: float = 2.0  # [m/s]
    record: bool = False  # each flight's bag (segame_viewer's recorder) at <flight>/flight.mcap
    tracker: bool = False  # segame_tracker's tracker in each flight, its tracks scored against truth
    extra_nodes: list[dict] = field(default_factory=list)  # more description entries


class LateStart(RuntimeError):
    """The facility was not ready before the flight's launch."""


def write_credentials(folder: Path) -> Path:
    path = folder / "camera.yaml"
    if not path.exists():
        path.write_text(f"username: admin\npassword: '{secrets.token_hex(8)}'\n")
    path.chmod(0o600)
    return path


def _params(path: Path, values: dict, node: str = "/**") -> Path:
    path.write_text(yaml.safe_dump({node: {"ros__parameters": values}}, sort_keys=False))
    return path


def sim_camera_calibration() -> Path:
    """The sim's fake RLC-823A axis as ptz_calibrate measured it (segame_bringup's config): its seven speed levels
    reach 10.9 deg/s, where the RLC-823A defaults stop at 7.8 (the plans' sweeps reach 10 deg/s)."""
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("segame_bringup")) / "config" / "sim_camera_calibration.json"


def camera_templates(folder: Path, credentials: Path, settings: FlightSettings) -> tuple[Path, Path]:
    """The per-camera params templates (segame_bringup/cameras.py fields) and the detector's intrinsics; the
    drivers as the shipped facility's (segame_bringup's facility_ptz_driver.yaml): the sim camera's calibration,
    pan clockwise."""
    intrinsics = folder / "intrinsics.yaml"
    intrinsics.write_text(yaml.safe_dump({"width": settings.width, "height": settings.height,
                                          "hfov_by_zoom": [settings.hfov]}))
    ptz = _params(folder / "ptz.template.yaml", {
        "camera_id": "${camera}", "backend": "reolink", "address": "${address}", "credentials_file": str(credentials),
        "calibration_file": str(sim_camera_calibration()), "home_heading": "${home_heading}", "pan_clockwise": True,
        "schedule_source": "plan"})
    detector = _params(folder / "detector.template.yaml", {
        "camera_id": "${camera}", "video_url": "${flv_url}", "credentials_file": str(credentials),
        "intrinsics_file": str(intrinsics)})
    return ptz, detector


def flight_description(folder: Path, plan_params: Path, sim_params: Path, ptz: Path, detector: Path,
                       extra: list[dict]) -> Path:
    nodes = [
        {"name": "plan", "package": "segame_trial", "executable": "trial_plan", "params_file": str(plan_params),
         "ready": {"after_s": 0.5}},
        {"name": "sim", "package": "segame_sim", "executable": "sim", "params_file": str(sim_params),
         "after": ["plan"], "cameras_parameter": "cameras_file", "ready": {"timeout_s": 120.0}},
        {"name": "ptz_${camera}", "package": "segame_ptz", "executable": "ptz_driver", "params_file": str(ptz),
         "per_camera": {"of": "sim"}, "ros_args": ["-r", "__node:=ptz_${camera}"], "ready": {"after_s": 0.5},
         "nice": CONSUMER_NICE},
        {"name": "detector_${camera}", "package": "segame_detector", "executable": "detector",
         "params_file": str(detector), "per_camera": {"of": "sim"}, "ros_args": ["-r", "__node:=detector_${camera}"],
         "ready": {"after_s": 0.5}, "nice": CONSUMER_NICE},  # beside its driver: a start-up one node start shorter
        *extra,
    ]
    path = folder / "facility.yaml"
    path.write_text(yaml.safe_dump({"workdir": ".", "stop": {"sigint_s": 4.0, "sigterm_s": 2.0, "sigkill_s": 2.0},
                                    "nodes": nodes}, sort_keys=False))
    return path


def flight_folder(out: Path, scenario: str, flight: int) -> Path:
    return out / "flights" / f"{scenario.strip('()').replace(',', '-').replace('*', 's')}-{flight}"


@dataclass
class FlightResult:
    record: FlightRecord
    frames: list  # calibration.FrameRecord of every camera
    seconds_in_view: float  # [s] the longest any camera had the drone in view at >= 4 px (its pieces summed)
    wall: float  # [s] from writing the plan to the facility's stop
    stretch_in_view: float = 0.0  # [s] the longest stretch any camera had it so (frames.longest_in_view)


class TrialRunner:
    """Flies flights of one site's four scenarios; one DDS listener for all of them."""

    def __init__(self, site, site_file: Path, pairs: dict[str, Pair], out: Path, settings: FlightSettings,
                 ros_domain_id: int | None = None, log=print) -> None:
        from .collector import Collector

        self.site, self.pairs, self.out, self.settings = site, pairs, out, settings
        self.site_file = Path(site_file).resolve()  # each flight's nodes start in the flight's own folder
        self.cameras = simulated_cameras(site, pairs.values())  # narrowed to the flown scenarios' by `simulate`
        self.log = log
        self.out.mkdir(parents=True, exist_ok=True)
        if ros_domain_id is None:  # the caller's domain, else one apart from the tests' 1-100
            ros_domain_id = int(os.environ.get("ROS_DOMAIN_ID") or random.randint(101, 200))
        self.ros_domain_id = ros_domain_id
        os.environ["ROS_DOMAIN_ID"] = str(self.ros_domain_id)
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self.credentials = write_credentials(self.out)
        self.ptz_template, self.detector_template = camera_templates(self.out, self.credentials, settings)
        # every placement's sweeps within each camera's pan range: one facility moves its cameras between them
        self.homes = camera_homes(site, [pair.positions for pair in pairs.values()])
        self.collector = Collector()
        self.ready_seconds: list[float] = []  # each facility's start-up [s]
        self.facility = None  # the running facility (segame_bringup's Facility), kept from flight to flight
        self._recorder, self._recorders = "", 0  # unless --no-record: the flight's recorder node, recorders started
        self._placement = ""  # of the running facility's last flight ('d0' | 'd*')
        self.next_lead = NEXT_LEAD  # [s] from sending the next flight to its launch; adapted, doubled when late

    def simulate(self, scenarios) -> None:
        """Serve only the cameras the named scenarios' flights come near (flights.simulated_cameras), from the
        next facility on."""
        self.cameras = simulated_cameras(self.site, [self.pairs[name] for name in scenarios])

    def close(self) -> None:
        self.stop_facility()
        self.collector.close()

    # ---- one flight ----
    def _prepare(self, draw: FlightDraw, launch: float) -> tuple[Path, object, tuple[int, int]]:
        pair = self.pairs[draw.scenario]
        window = flight_window(self.site, pair)
        folder = flight_folder(self.out, draw.scenario, draw.flight)
        folder.mkdir(parents=True, exist_ok=True)
        plan_id = unique_plan_id(self.site.site_hash, draw.scenario, draw.flight, launch)
        plan = flight_plan(self.site, pair, window, plan_id, launch, draw.sweep_phase, self.settings.altitude)
        plan_file = write_json(folder / "plan.json", plan)
        plan_params = _params(folder / "plan.yaml", {"site_file": str(self.site_file), "plan_file": str(plan_file)})
        s = self.settings
        sim_params = _params(folder / "sim.yaml", {
            "site_file": str(self.site_file), "credentials_file": str(self.credentials), "path_source": "plan",
            "seed": int(draw.clutter_seed), "wind_x": float(draw.wind[0]), "wind_y": float(draw.wind[1]),
            "video_width": s.width, "video_height": s.height, "video_fps": float(s.fps), "video_hfov": float(s.hfov),
            "altitude": float(s.altitude), "truth_log_dir": str(folder / "truth"), "drone_from_launch": True,
            "cameras_file": str(folder / "cameras.yaml"), "cameras": list(self.cameras),
            "camera_homes": [f"{sid}={home!r}" for sid, home in self.homes.items()] or [""]})
        extra = list(s.extra_nodes)
        if s.record:
            recorder = _params(folder / "recorder.yaml", {"output": str(folder / BAG), "discovery_period": 0.2})
            extra.insert(0, {"name": "recorder", "package": "segame_viewer", "executable": "recorder",
                             "params_file": str(recorder), "ready": {"after_s": 0.5}})
        if s.tracker:
            extra.append({"name": "tracker", "package": "segame_tracker", "executable": "tracker",
                          "after": ["plan"], "ready": {"after_s": 0.5}})
        description = flight_description(folder, plan_params, sim_params, self.ptz_template, self.detector_template,
                                         extra)
        return description, plan, window

    def fly(self, draw: FlightDraw) -> FlightResult:
        """One flight: in the running facility when there is one (the next flight sent through the nodes'
        parameters, `_fly_next`), else in one started for it (`_fly_first`), which is kept running for the next.
        A next flight late for its launch keeps the facility (the next try with twice the lead) unless one of its
        nodes has exited; any other failure stops it, and the next try starts a fresh one."""
        t0 = time.monotonic()
        if self.facility is not None:
            try:
                result = self._fly_next(draw, t0)
            except LateStart:  # the running nodes were slow to take it: the next try gives them twice as long
                self.next_lead *= 2.0
                self._stop_recorder()
                if self.facility.dead():
                    self.stop_facility()
                raise
            except BaseException:
                self.stop_facility()
                raise
            if result is not None:
                return result
            self.stop_facility()  # its cameras cannot serve this placement: a facility of its own
        try:
            return self._fly_first(draw, t0)
        except BaseException:
            self.stop_facility()
            raise

    def stop_facility(self) -> None:
        """Stop the running facility (reverse order, SIGINT first), if any."""
        facility, self.facility = self.facility, None
        if facility is not None:
            facility.stop()
            for line in facility.events():
                self.log(f"  {line}")

    def _fly_first(self, draw: FlightDraw, t0: float) -> FlightResult:
        from segame_bringup.supervisor import Facility

        launch = float(math.ceil(time.time() + self.settings.startup))
        description, plan, window = self._prepare(draw, launch)
        folder = description.parent
        (folder / "logs.txt").unlink(missing_ok=True)  # a try in the last facility named its logs
        duration = flight_seconds(self.site, window)
        self.collector.begin(plan.plan_id)
        facility = Facility.from_file(description, log_dir=folder / "logs", ros_domain_id=self.ros_domain_id)
        self.facility = facility.__enter__()
        self._recorder = "recorder" if self.settings.record else ""
        facility.wait_ready(max(1.0, launch - READY_MARGIN - time.time()))
        self._wait_warm(launch, facility.poll)
        self._adapt_startup(time.monotonic() - t0)
        return self._fly_window(draw, plan, launch, duration, folder, t0)

    def _fly_next(self, draw: FlightDraw, t0: float) -> FlightResult | None:
        """The next flight in the running facility: the sim told its seed, wind and truth folder (a new flight,
        docs/sim.md), then `trial_plan` its plan file (the sim moves its cameras to the plan's mounts, the drivers
        phase to its epoch, the detectors name it). None when the sim's cameras did not take the plan's mounts."""
        moved = self._placement != placement(draw.scenario)
        launch = float(math.ceil(time.time() + self.next_lead + (MOVE_LEAD if moved else 0.0)))
        description, plan, window = self._prepare(draw, launch)
        folder = description.parent
        (folder / "logs.txt").write_text(f"{self.facility.log_dir}\n")  # the facility's logs, of its first flight
        duration = flight_seconds(self.site, window)
        sim = yaml.safe_load((folder / "sim.yaml").read_text())["/**"]["ros__parameters"]
        self.collector.begin(plan.plan_id)
        poll = self.facility.poll
        if self.settings.record:
            self._start_recorder(folder, launch - READY_MARGIN)
        self.collector.set_parameters("sim", {k: sim[k] for k in ("seed", "wind_x", "wind_y", "truth_log_dir")},
                                      PARAMETER_TIMEOUT, poll)
        self.collector.set_parameters("trial_plan", {"plan_file": str(folder / "plan.json")}, PARAMETER_TIMEOUT, poll)
        if not self._cameras_placed(plan, launch - READY_MARGIN, poll):
            self._stop_recorder()
            return None
        self._wait_warm(launch, poll)
        # the next flight's lead from this one's: what sending it took, a quarter more and the margin
        self.next_lead = max(NEXT_LEAD, 1.25 * (time.monotonic() - t0) + READY_MARGIN + 1.0)
        return self._fly_window(draw, plan, launch, duration, folder, t0)

    def _stop_recorder(self) -> None:
        if self._recorder and self.facility is not None:
            self.facility.stop_node(self._recorder)
        self._recorder = ""

    def _start_recorder(self, folder: Path, deadline: float) -> None:
        """This flight's recorder (its own bag, `folder`/BAG) started in the running facility and ready before
        `deadline` [s, UTC]; LateStart otherwise."""
        from segame_bringup.description import NodeSpec

        self._recorders += 1
        name = f"recorder_{self._recorders}"
        self.facility.run(NodeSpec.model_validate({"name": name, "package": "segame_viewer", "executable": "recorder",
                                                   "params_file": str(folder / "recorder.yaml"),
                                                   "ready": {"after_s": 0.5}}))
        self._recorder = name
        while self.facility.node(name).state != "ready":
            if self.facility.node(name).state != "running" or time.time() > deadline:
                raise LateStart(f"{name}: {self.facility.node(name).state}, not ready {READY_MARGIN:g} s before "
                                "the launch")
            self.collector.spin_for(0.05, poll=self.facility.poll)

    def _cameras_placed(self, plan, deadline: float, poll) -> bool:
        """Whether the sim's cameras file names `plan` with every camera at the plan's position (before
        `deadline` [s, UTC]); LateStart when the sim has not written it for the plan by then."""
        path = self.facility.cameras_file("sim")
        want = {self.site.sensors[j].id: plan.positions[j] for j in camera_indices(self.site)
                if self.site.sensors[j].id in self.cameras}
        while True:
            try:
                doc = yaml.safe_load(path.read_text()) or {}
            except (OSError, yaml.YAMLError):
                doc = {}
            if doc.get("plan_id") == plan.plan_id:
                cameras = doc.get("cameras") or {}
                return all(sid in cameras and np.allclose(cameras[sid]["mount"][:2], xy, atol=1e-6)
                           for sid, xy in want.items())
            if time.time() > deadline:
                raise LateStart(f"the sim's cameras file does not name plan {plan.plan_id} {READY_MARGIN:g} s "
                                "before the launch")
            self.collector.spin_for(0.1, poll=poll)

    def _fly_window(self, draw: FlightDraw, plan, launch: float, duration: float, folder: Path,
                    t0: float) -> FlightResult:
        """Listen from the launch to the window's end and the tail, then score; the facility keeps running."""
        self._placement = placement(draw.scenario)
        for line in self.facility.events():
            self.log(f"  {line}")
        self.collector.spin_for(launch + duration + TAIL - time.time(), poll=self.facility.poll)
        self._stop_recorder()  # the flight's bag closed whole before it is scored and the next one begins
        dead = self.facility.dead()
        if dead:
            raise RuntimeError(f"nodes exited during the flight: {dead} (logs in {self.facility.log_dir})")
        result = self._score(draw, plan, launch, duration, folder)
        result.wall = time.monotonic() - t0
        return result

    def _wait_warm(self, launch: float, poll) -> None:
        """Until every camera's detector's background has learnt WARM_SECONDS of stream time (its /diagnostics);
        LateStart when that is not READY_MARGIN before the launch."""
        cameras = list(self.cameras)
        while min(self.collector.detector_learnt(c) for c in cameras) < WARM_SECONDS:
            if time.time() > launch - READY_MARGIN:
                raise LateStart(f"detectors not warm {READY_MARGIN:g} s before the launch: "
                                + "; ".join(self.collector.detector_summary(c) for c in cameras))
            self.collector.spin_for(0.1, poll=poll)

    def _adapt_startup(self, ready_seconds: float) -> None:
        """The next flights' budget from this one's start-up: what it took, a quarter more and the margin."""
        self.ready_seconds.append(ready_seconds)
        self.settings.startup = max(self.settings.min_startup, 1.25 * max(self.ready_seconds[-3:]) + READY_MARGIN + 1.0)

    def _score(self, draw: FlightDraw, plan, launch: float, duration: float, folder: Path) -> FlightResult:
        from .conversions import sightings_from_arrays, track_states, truth_from_odometry
        from .frames import frames_from_rows, hit_miss_records, longest_in_view, seconds_in_view
        from .scoring import score_flight, score_tracker

        mounts = flight_mounts(self.site, plan)
        truth = truth_from_odometry(self.collector.odometry, mounts, launch, launch + duration)
        sightings = [s for s in sightings_from_arrays(self.collector.sightings)
                     if launch <= s.stamp <= launch + duration]
        score = score_flight(sightings, truth)
        frames, in_view, stretch = [], 0.0, 0.0
        for camera in mounts:
            path = folder / "truth" / f"{camera}.csv"
            if not path.exists():
                continue
            with path.open(newline="") as f:
                rows = [r for r in frames_from_rows(csv.DictReader(f)) if launch <= r.time <= launch + duration]
            in_view = max(in_view, seconds_in_view(rows))
            stretch = max(stretch, longest_in_view(rows))
            frames += hit_miss_records(camera, rows, truth, sightings)
        record = flight_record(draw, score)
        if self.settings.tracker:
            t = score_tracker(track_states(self.collector.tracks, plan.plan_id), truth)
            record = record.model_copy(update={"tracker_tracks": t.tracks, "tracker_fused": t.fused,
                                               "tracker_confirmed": t.confirmed,
                                               "fused_position_rms": t.fused_position_rms})
        return FlightResult(record, frames, in_view, 0.0, stretch)


def append_frames(path: Path, frames: list) -> None:
    new = not path.exists()
    with path.open("a", newline="") as f:
        w = csv.writer(f)
        if new:
            w.writerow(FRAME_COLUMNS)
        for r in frames:
            w.writerow([r.camera_id, f"{r.time:.4f}", f"{r.distance:.4f}", f"{r.off_axis:.6f}", int(r.hit)])


def placement(scenario: str) -> str:
    """The placement a scenario flies ('d0' or 'd*' of '(a*,d0)')."""
    return scenario.strip("()").split(",")[1]


def facility_order(draws: list[FlightDraw]) -> list[FlightDraw]:
    """The draws round by round (a round: every scenario's flight k) as `trial.pending` interleaves them, each
    round's flights grouped by placement, the placement the last round ended with first: the running facility
    moves its cameras once a round, not at every flight, and a trial stopped early has still flown every
    scenario about as often."""
    rounds: dict[int, list[FlightDraw]] = {}
    for d in draws:
        rounds.setdefault(d.flight, []).append(d)
    out: list[FlightDraw] = []
    for k in sorted(rounds):
        last = placement(out[-1].scenario) if out else ""
        seen = list(dict.fromkeys(placement(d.scenario) for d in rounds[k]))  # in the round's own order
        out += sorted(rounds[k], key=lambda d: (placement(d.scenario) != last, seen.index(placement(d.scenario))))
    return out


def fly_pending(runner: TrialRunner, records: RecordFile, draws: list[FlightDraw], progress=None,
                stopped: Callable[[], bool] = lambda: False) -> list[FlightResult]:
    """Fly every draw, appending each record (and its frames) as it ends; a flight that fails (a late start) is
    flown again with twice the start-up budget, at most ATTEMPTS times, then left for a rerun. Once `stopped()`
    (a SIGTERM), a flight's failure is the stop itself (rclpy hands a signal raised inside its spin back as a
    RuntimeError): KeyboardInterrupt, and nothing more is flown."""
    results = []
    for draw in facility_order(draws):
        for _ in range(ATTEMPTS):
            try:
                result = runner.fly(draw)
                break
            except Exception as exc:  # noqa: BLE001 - a flight that fails is reported and left for a rerun
                if stopped():
                    raise KeyboardInterrupt("stopped") from exc
                text = " ".join(str(exc).split())
                print(f"segame trial: {draw.scenario} flight {draw.flight}: {type(exc).__name__}: {text}",
                      file=sys.stderr)
                runner.settings.startup *= 2.0
                result = None
        if result is None:
            continue
        records.append(result.record.model_copy(update={"seconds_in_view": result.seconds_in_view,
                                                        "stretch_in_view": result.stretch_in_view,
                                                        "wall": result.wall}))
        append_frames(records.path.with_name("frames.csv"), result.frames)
        results.append(result)
        if progress is not None:
            progress(result)
    return results


def mean_or_nan(values) -> float:
    values = list(values)
    return float(np.mean(values)) if values else math.nan
