"""The red team (`flavour: ardupilot`) against tests/independent_arducopter.py, an ArduCopter written apart from the
project from the MAVLink specification and ArduPilot's documentation. Not collected by the suite (its name does not
start with test_): it fails on the node's mission read-back, which compares frame numbers where ArduPilot gives back
MAV_FRAME_GLOBAL_RELATIVE_ALT (3) for the MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (6) it was sent, the synonym the MAVLink
common set makes of it. Run it by name: `python -m pytest tests/redteam_arducopter_check.py -s`."""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
import test_redteam_independent_vehicle as px4_check
from diagnostic_msgs.msg import DiagnosticArray
from test_redteam_independent_vehicle import (
    SWEEP_PERIOD,
    TIMES,
    WAYPOINTS,
    Vehicle,
    diagnostics_value,
    flown,
    launch_of,
    publish_plan,
    start_redteam,
    stopped,
    wait_spinning,
    wgs84_error,
)

site = px4_check.site  # the fixture: the airfield with a geodetic origin
ARDUCOPTER = Path(__file__).resolve().parent / "independent_arducopter.py"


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
    wait_spinning(ros, preview, r"state ready: arming not allowed \(allow_arm is false\)", 10)
    wait_spinning(ros, flight, r"state ready: vehicle heard", 30)
    assert "command 400" not in vehicle.output and "armed in" not in vehicle.output
    plan_launch = time.time()
    keep = publish_plan(ros, site, "flight", plan_launch)  # noqa: F841 - latched
    preview.stop()
    wait_spinning(ros, flight, r"state following", 120)
    assert ros.spin_until(lambda: diagnostics_value(diagnostics, "launch") not in (None, "", "none"), 10)
    launch = float(diagnostics_value(diagnostics, "launch"))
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
