"""The red team against a vehicle written apart from the project (tests/independent_vehicle.py, from the MAVLink
specification and the PX4 user guide): `redteam` as a process, the plan published by the test, the verdict from
the vehicle's own state log and its record of what the ground station sent; the same for the ArduCopter written
from ArduPilot's documentation (tests/independent_arducopter.py)."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point
from independent_vehicle import AUTOPILOT_COMPONENT, SYSTEM_ID, geodetic_of, north_east_of
from segame_common.qos import PLAN_QOS
from segame_msgs.msg import AttackerPath
from segame_msgs.srv import RedteamAbort

AIRFIELD = "ros2_ws/src/segame_planner/sites/airfield.yaml"
ORIGIN = (47.3977, 8.5456)  # the site's geodetic origin here
HOME_MAP = (10.0, 12.0)  # where the vehicle boots (its NED origin), map frame
# the plan at 1.2 m/s: 4.8 m east, then 60 deg to the left climbing 0.5 m; map frame [m], times after the launch [s]
WAYPOINTS = [(10.0, 12.0, 3.0), (14.8, 12.0, 3.0), (17.2, 16.157, 3.5)]
TIMES = [0.0, 4.0, 8.0]
ABORT_AT = 6.0  # [s] after the launch: hold past the turn, before the path ends
SWEEP_PERIOD = 1.5  # a vehicle late for the launch waits whole periods (docs/redteam.md)
VEHICLE = Path(__file__).resolve().parent / "independent_vehicle.py"
ARDUCOPTER = Path(__file__).resolve().parent / "independent_arducopter.py"


@pytest.fixture
def site(repo, tmp_path):
    text = (repo / AIRFIELD).read_text().replace(
        "map: {", f"geodetic_origin: {{latitude_deg: {ORIGIN[0]}, longitude_deg: {ORIGIN[1]}, height_m: 0.0}}\nmap: {{",
        1)
    path = tmp_path / "site.yaml"
    path.write_text(text)
    return path


class Vehicle:
    """An independent vehicle (`script`) as a process; its output, state log and report in tmp_path."""

    def __init__(self, tmp_path: Path, *faults: str, script: Path = VEHICLE) -> None:
        lat, lon = geodetic_of(HOME_MAP[1], HOME_MAP[0], ORIGIN)
        self.out, self.log, self.report_path = (tmp_path / "vehicle.txt", tmp_path / "vehicle.csv",
                                                tmp_path / "vehicle.json")
        self.proc = subprocess.Popen([sys.executable, str(script), "--home", f"{lat},{lon},400",
                                      "--truth-log", str(self.log), "--report", str(self.report_path), *faults],
                                     stdout=self.out.open("w"), stderr=subprocess.STDOUT)
        self.port = int(self.wait_for(r"listening on udp://127\.0\.0\.1:(\d+)", 20).group(1))

    @property
    def output(self) -> str:
        return self.out.read_text()

    def wait_for(self, pattern: str, timeout: float):
        import re

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            match = re.search(pattern, self.output)
            if match:
                return match
            assert self.proc.poll() is None, self.output
            time.sleep(0.05)
        raise AssertionError(f"vehicle did not print {pattern!r} in {timeout} s:\n{self.output}")

    def stop(self) -> dict:
        if self.proc.poll() is None:
            self.proc.send_signal(2)
            self.proc.wait(10)
        return json.loads(self.report_path.read_text())

    def rows(self) -> list[dict]:
        with self.log.open(newline="") as f:
            return list(csv.DictReader(f))


def stopped(v: Vehicle):
    try:
        yield v
    finally:
        try:
            v.stop()
        finally:
            if v.proc.poll() is None:
                v.proc.kill()
                v.proc.wait(5)


@pytest.fixture
def vehicle(tmp_path):
    # every 3rd mission item is lost once (re-requested after 250 ms), the upload's MISSION_ACK comes again during
    # the read-back, and the first arming is refused by a pre-arm check
    yield from stopped(Vehicle(tmp_path, "--drop-item-every", "3", "--stray-mission-ack", "--prearm-rejects", "1"))



def publish_plan(ros, site: Path, plan_id: str, launch: float):
    pub = ros.node.create_publisher(AttackerPath, "/segame/plan/attacker_path", PLAN_QOS)
    pub.publish(AttackerPath(plan_id=plan_id, site_hash=hashlib.sha256(site.read_bytes()).hexdigest(),
                             launch_time=Time(sec=int(launch), nanosec=int(launch % 1 * 1e9)),
                             waypoints=[Point(x=x, y=y, z=z) for x, y, z in WAYPOINTS], times=TIMES, max_speed=2.5))
    return pub


def start_redteam(processes, tmp_path, site, port, name: str, **params):
    """`redteam` as a process named `name` (two ground stations share the vehicle here)."""
    params = {"site_file": str(site), "url": f"udpout:127.0.0.1:{port}", "flavour": "px4",
              "vehicle_origin": [*HOME_MAP, 0.0], "sweep_period": SWEEP_PERIOD, "end_action": "land", **params}
    file = tmp_path / f"{name}.yaml"
    file.write_text(yaml.safe_dump({name: {"ros__parameters": params}}))
    return processes.start("segame_redteam", "redteam", "--ros-args", "-r", f"__node:={name}", "--",
                           params_file=file, log_name=name)


def planned(t: np.ndarray) -> np.ndarray:
    """z(t) of the plan: straight between its waypoints, at z_0 before and z_N after."""
    points = np.array(WAYPOINTS)
    return np.stack([np.interp(t, TIMES, points[:, k]) for k in range(3)], axis=1)


def flown(rows: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """(times, map positions) of the vehicle's own state log."""
    t = np.array([float(r["time_s"]) for r in rows])
    p = np.array([[HOME_MAP[0] + float(r["east_m"]), HOME_MAP[1] + float(r["north_m"]), -float(r["down_m"])]
                  for r in rows])
    return t, p


def rms_against(t, p, launch: float, shift: float = 0.0) -> float:
    return float(np.sqrt(np.mean(np.sum((p - planned(t - launch - shift)) ** 2, axis=1))))


def wait_spinning(ros, proc, pattern, timeout):
    deadline = time.monotonic() + timeout
    while True:
        try:
            return proc.wait_for_output(pattern, timeout=0.05)
        except AssertionError:
            if not proc.running() or time.monotonic() > deadline:
                raise
            ros.spin_until(lambda: False, 0.2)


def diagnostics_value(messages, key: str) -> str | None:
    values = [v.value for d in messages for s in d.status if s.name == "segame redteam" for v in s.values
              if v.key == key]
    return values[-1] if values else None


def launch_after_preview(ros, site, vehicle, preview, flight, diagnostics) -> tuple[float, float]:
    """With the preview node unarmed and the flight node hearing the vehicle, publish a plan launching now and
    stop the preview; (the plan's launch, the flight's launch) [s] once it follows. The vehicle, not at z_0 yet,
    takes the first sweep period it can make; the flight's launch only times what the test does next: the
    verdict is the vehicle's log."""
    wait_spinning(ros, preview, r"state ready: arming not allowed \(allow_arm is false\)", 10)
    wait_spinning(ros, flight, r"state ready: vehicle heard", 30)
    assert "command 400" not in vehicle.output and "armed in" not in vehicle.output
    plan_launch = time.time()
    keep = publish_plan(ros, site, "flight", plan_launch)  # noqa: F841 - latched until the flight follows
    preview.stop()
    wait_spinning(ros, flight, r"state following", 120)
    assert ros.spin_until(lambda: diagnostics_value(diagnostics, "launch") not in (None, "", "none"), 10)
    return plan_launch, float(diagnostics_value(diagnostics, "launch"))


def launch_of(rows_t, rows_p, plan_launch: float, until: float) -> tuple[int, float, float]:
    """(k, rms, timing): the sweep period k after the plan's launch that the vehicle's own log fits best, the
    position RMS [m] against z(t - launch - k T) from that launch to `until`, and the shift of that clock
    [s, + = late] (5 ms grid, +-1 s) that fits best."""
    fits = []
    for k in range(200):
        launch = plan_launch + k * SWEEP_PERIOD
        inside = (rows_t >= launch) & (rows_t <= until)
        if np.count_nonzero(inside) > 40:  # a second of log
            fits.append((rms_against(rows_t[inside], rows_p[inside], launch), k))
    assert fits, "the vehicle's log does not cover the flight"
    rms, k = min(fits)
    launch = plan_launch + k * SWEEP_PERIOD
    inside = (rows_t >= launch) & (rows_t <= until)
    shifts = np.arange(-1.0, 1.0 + 1e-9, 0.005)
    errors = [rms_against(rows_t[inside], rows_p[inside], launch, s) for s in shifts]
    return k, rms, float(shifts[int(np.argmin(errors))])


def wgs84_error(item: dict, point: tuple[float, float, float]) -> float:
    """Distance [m] of a MISSION_ITEM_INT (global, relative altitude) from a map point, by this test's own
    conversion (independent_vehicle.north_east_of)."""
    north, east = north_east_of(item["x"] * 1e-7, item["y"] * 1e-7, ORIGIN)
    return math.dist((east, north, item["z"]), point)


def test_redteam_flies_an_independent_px4_by_the_specification(processes, tmp_path, site, vehicle, ros):
    diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 10)
    path = tmp_path / "path.csv"
    path.write_text("t_s,x_m,y_m,z_m\n" + "".join(f"{t},{x},{y},{z}\n" for t, (x, y, z) in zip(TIMES, WAYPOINTS,
                                                                                             strict=True)))
    # two ground stations: a preview without allow_arm that uploads the path as a mission and reads it back, and
    # the flight, allowed to arm, waiting for its plan
    preview = start_redteam(processes, tmp_path, site, vehicle.port, "redteam_preview", allow_arm=False,
                            path_source="csv", path_csv=str(path), launch_delay=600.0, upload_mission=True)
    flight = start_redteam(processes, tmp_path, site, vehicle.port, "redteam_flight", allow_arm=True,
                           path_source="plan", upload_mission=False)
    wait_spinning(ros, preview, r"mission: 4 items uploaded \((\d+) re-requested\), read back: identical", 60)
    plan_launch, launch = launch_after_preview(ros, site, vehicle, preview, flight, diagnostics)
    ros.spin_until(lambda: False, max(0.0, launch + ABORT_AT - time.time()))
    client = ros.node.create_client(RedteamAbort, "/segame/redteam/abort")
    abort_sent = time.time()
    assert ros.call(client, RedteamAbort.Request(action="hold"), timeout=10).accepted
    vehicle.wait_for(r"mode OFFBOARD -> AUTO\.LOITER \(commanded\)", 10)
    ros.spin_until(lambda: False, 1.2)
    flight.stop()
    report = vehicle.stop()
    t, p = flown(vehicle.rows())

    # the path on the plan's clock, from the vehicle's own log: launch to the abort
    k, rms, timing = launch_of(t, p, plan_launch, abort_sent)
    print(f"launch k={k} ({k * SWEEP_PERIOD:.1f} s after the plan's), RMS {rms:.3f} m, timing {timing:+.3f} s")
    assert launch == pytest.approx(plan_launch + k * SWEEP_PERIOD, abs=0.01)
    assert rms <= 0.3 and abs(timing) <= 0.2
    flown_to = t[(t >= plan_launch + k * SWEEP_PERIOD) & (t <= abort_sent)]
    assert flown_to[-1] - flown_to[0] > ABORT_AT - 0.5
    # abort -> hold: AUTO.LOITER, still armed, where the vehicle was
    modes = [r["mode"] for r in vehicle.rows()]
    held = np.array([m == "AUTO.LOITER" for m in modes]) & (t > abort_sent)
    assert held.any() and not any(m == "OFFBOARD" for m, tt in zip(modes, t, strict=True) if tt > t[held][0])
    settled = held & (t > t[held][0] + 0.8)
    assert np.count_nonzero(settled) > 10
    assert np.max(np.linalg.norm(p[settled] - p[settled].mean(axis=0), axis=1)) < 0.15
    assert np.linalg.norm(p[settled][-1] - p[held][0]) < 1.0  # stopped, not flown on along the path

    # what the ground stations sent, against the specification
    assert report["gcs_heartbeats"] and all(hb[2:] == [6, 8] for hb in report["gcs_heartbeats"])  # GCS, INVALID
    assert not [key for key in report["ignored"] if key.startswith("COMMAND")], report["ignored"]
    assert {tuple(c["to"]) for c in report["commands"]} == {(SYSTEM_ID, AUTOPILOT_COMPONENT)}  # not the gimbal
    modes_asked = [c for c in report["commands"] if c["command"] == 176]
    assert modes_asked[0]["params"] == [1.0, 6.0, 0.0]  # custom mode enabled, OFFBOARD
    arming = [c for c in report["commands"] if c["command"] == 400 and c["params"][0] == 1.0]
    assert [c["result"] for c in arming[:2]] == [1, 0]  # TEMPORARILY_REJECTED, then armed on the next try
    assert report["setpoints"] and all(key.startswith("frame 1 mask") for key in report["setpoints"])
    for key in report["setpoints"]:  # position and velocity used, acceleration ignored (PX4's pos + vel)
        mask = int(key.split()[-1], 16)
        assert mask & 0x3F == 0 and mask & 0x1C0 == 0x1C0 and not mask & 0x200
    uploads = report["mission_uploads"]
    assert [u["result"] for u in uploads] == [0] and uploads[0]["rerequests"] >= 1
    assert all(d["ack"] == 0 and d["requests"][-1] == uploads[0]["count"] - 1 for d in report["mission_downloads"])
    mission = report["mission"]
    assert [i["command"] for i in mission] == [22, 16, 16, 16] and {i["frame"] for i in mission} == {6}
    assert max(wgs84_error(i, wp) for i, wp in zip(mission[1:], WAYPOINTS, strict=True)) < 0.03
    assert wgs84_error(mission[0], WAYPOINTS[0]) < 0.03




@pytest.fixture
def arducopter(tmp_path):
    # every 2nd mission item is lost once (asked for again after 1 s), the first arming fails a pre-arm check, and
    # the GCS failsafe is set to land, as a range officer sets it (docs/redteam.md)
    yield from stopped(Vehicle(tmp_path, "--drop-item-every", "2", "--prearm-rejects", "1", "--fs-gcs-enable", "5",
                               script=ARDUCOPTER))


def test_redteam_flies_an_independent_arducopter_by_its_documentation(processes, tmp_path, site, arducopter, ros):
    """`flavour: ardupilot` against tests/independent_arducopter.py: mission with home at item 0 and read back, no
    arming without allow_arm, GUIDED, arm, NAV_TAKEOFF, the path on the plan's clock, LAND at its end."""
    vehicle = arducopter
    diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 10)
    path = tmp_path / "path.csv"
    path.write_text("t_s,x_m,y_m,z_m\n" + "".join(f"{t},{x},{y},{z}\n" for t, (x, y, z) in zip(TIMES, WAYPOINTS,
                                                                                             strict=True)))
    # the preview speaks as system 254, the flight as 255 (SYSID_MYGCS: the GCS failsafe listens to it alone)
    preview = start_redteam(processes, tmp_path, site, vehicle.port, "redteam_preview", allow_arm=False,
                            flavour="ardupilot", gcs_system_id=254, path_source="csv", path_csv=str(path),
                            launch_delay=600.0, upload_mission=True)
    flight = start_redteam(processes, tmp_path, site, vehicle.port, "redteam_flight", allow_arm=True,
                           flavour="ardupilot", path_source="plan", upload_mission=False)
    uploaded = wait_spinning(ros, preview, r"mission: \d+ items uploaded \((\d+) re-requested\), read back: (.*)", 60)
    assert uploaded.group(2) == "identical", uploaded.group(0)  # item 0 (home) not compared, the rest as sent
    plan_launch, launch = launch_after_preview(ros, site, vehicle, preview, flight, diagnostics)
    ros.spin_until(lambda: False, max(0.0, launch + TIMES[-1] - time.time()))
    vehicle.wait_for(r"mode GUIDED -> LAND", 10)
    vehicle.wait_for(r"disarmed \(landed in LAND\)", 30)
    # stopped once it has heard the disarm (a node stopping with the vehicle armed sends a hold first)
    assert ros.spin_until(lambda: diagnostics_value(diagnostics, "armed") in ("false", "False", "0"), 10), \
        diagnostics_value(diagnostics, "armed")
    flight.stop()
    report = vehicle.stop()
    rows = vehicle.rows()
    t, p = flown(rows)

    # the path on the plan's clock, from the vehicle's own log: launch to the path's end
    k, rms, timing = launch_of(t, p, plan_launch, launch + TIMES[-1])
    print(f"ArduCopter: launch k={k} ({k * SWEEP_PERIOD:.1f} s after the plan's), RMS {rms:.3f} m, "
          f"timing {timing:+.3f} s")
    assert launch == pytest.approx(plan_launch + k * SWEEP_PERIOD, abs=0.01)
    assert rms <= 0.3 and abs(timing) <= 0.2
    # then LAND where the path ended, and disarmed on the ground
    assert rows[-1]["mode"] == "LAND" and rows[-1]["armed"] == "0" and rows[-1]["landed"] == "1"
    assert math.dist(p[-1][:2], WAYPOINTS[-1][:2]) < 1.0 and abs(p[-1][2]) < 0.01

    # what the ground stations sent, against ArduPilot's documentation
    assert {tuple(c["to"]) for c in report["commands"]} == {(9, 1)}  # the autopilot, not the companion computer
    asked = [c for c in report["commands"] if c["command"] == 511 and c["result"] == 0]
    assert {int(c["params"][0]) for c in asked} >= {32, 33}  # LOCAL_POSITION_NED, GLOBAL_POSITION_INT asked for
    modes_asked = [c for c in report["commands"] if c["command"] == 176]
    assert modes_asked[0]["params"][:2] == [1.0, 4.0] and modes_asked[-1]["params"][:2] == [1.0, 9.0]
    arming = [c for c in report["commands"] if c["command"] == 400 and c["params"][0] == 1.0]
    assert {tuple(c["from"]) for c in arming} == {(255, 190)}  # the flight, never the preview
    assert [c["result"] for c in arming[:2]] == [4, 0]  # MAV_RESULT_FAILED (PreArm), then armed on the next try
    takeoff = [c for c in report["commands"] if c["command"] == 22]
    assert takeoff[0]["result"] == 0 and takeoff[0]["param7"] == pytest.approx(WAYPOINTS[0][2], abs=0.05)
    flown_masks = [key for key in report["setpoints"]]
    assert flown_masks and all(key.startswith("frame 1 mask") for key in flown_masks)
    for key in flown_masks:  # position and velocity, acceleration ignored: ArduPilot's "Use Pos+Vel"
        mask = int(key.split()[-1], 16)
        assert mask & 0x3F == 0 and mask & 0x1C0 == 0x1C0
    uploads = report["mission_uploads"]
    assert [u["result"] for u in uploads] == [0] and uploads[0]["rerequests"] >= 1
    assert all(d["ack"] == 0 and d["requests"][-1] == uploads[0]["count"] - 1 for d in report["mission_downloads"])
    mission = report["mission"]
    assert mission[0]["seq"] == 0 and mission[0]["command"] == 16  # the home slot leads
    assert max(wgs84_error(i, wp) for i, wp in zip(mission[-3:], WAYPOINTS, strict=True)) < 0.03
    print(f"ArduCopter: mission {[(i['command'], i['frame']) for i in mission]}, "
          f"targets not flown {report['targets_not_flown']}, statustext {report['statustext']}")
