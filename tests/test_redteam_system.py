"""The red team in processes: `redteam` flies `fake_vehicle` (MAVLink 2 over UDP on 127.0.0.1) and the test
reads the vehicle's own truth log, the node's log, /diagnostics and /segame/redteam/truth."""

from __future__ import annotations

import csv
import math
import os
import time

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from segame_common.qos import STATE_QOS
from segame_msgs.srv import RedteamAbort

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

AIRFIELD = "ros2_ws/src/segame_planner/sites/airfield.yaml"
ORIGIN = (52.1, 4.3, 0.0)  # the site's geodetic origin in these tests
HOME_MAP = (10.0, 10.0, 0.0)  # where the vehicle stands (its local NED origin), map frame


def _north_east(lat, lon):
    """Metres north and east of the site's origin: small offsets on the sphere of the local radii (independent
    of the node's ECEF conversion; within 1 mm at 100 m)."""
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    phi = math.radians(ORIGIN[0])
    w = math.sqrt(1 - e2 * math.sin(phi) ** 2)
    meridian, prime = a * (1 - e2) / w**3, a / w
    return math.radians(lat - ORIGIN[0]) * meridian, math.radians(lon - ORIGIN[1]) * prime * math.cos(phi)


def _home_geodetic():
    """The vehicle's home (HOME_MAP) in WGS84, for the fake."""
    n_per_deg = _north_east(ORIGIN[0] + 1e-3, ORIGIN[1])[0] / 1e-3
    e_per_deg = _north_east(ORIGIN[0], ORIGIN[1] + 1e-3)[1] / 1e-3
    return ORIGIN[0] + HOME_MAP[1] / n_per_deg, ORIGIN[1] + HOME_MAP[0] / e_per_deg


@pytest.fixture
def site(repo, tmp_path):
    text = (repo / AIRFIELD).read_text()
    text = text.replace("map: {", f"geodetic_origin: {{latitude_deg: {ORIGIN[0]}, longitude_deg: {ORIGIN[1]}, "
                                  "height_m: 0.0}\nmap: {", 1)
    path = tmp_path / "site.yaml"
    path.write_text(text)
    return path


def start_vehicle(processes, tmp_path, flavour, *faults):
    lat, lon = _home_geodetic()
    log = tmp_path / f"vehicle-{flavour}.csv"
    proc = processes.start("segame_sim", "fake_vehicle", "--flavour", flavour, "--home", f"{lat},{lon},0",
                           "--truth-log", str(log), "--seed", "3", *faults)
    port = int(proc.wait_for_output(r"listening on udp://127\.0\.0\.1:(\d+)", timeout=20).group(1))
    return proc, port, log


def start_redteam(processes, tmp_path, site, port, flavour, **overrides):
    params = {"site_file": str(site), "url": f"udpout:127.0.0.1:{port}", "flavour": flavour,
              "path_source": "csv", "path_csv": str(write_path(tmp_path)), "launch_delay": 9.0,
              "vehicle_origin": list(HOME_MAP), "allow_arm": True, "truth_log": str(tmp_path / "redteam.csv"),
              "link_timeout": 1.5, "link_land_after": 4.0}
    params.update(overrides)
    file = tmp_path / "redteam.yaml"
    file.write_text(yaml.safe_dump({"redteam": {"ros__parameters": params}}))
    return processes.start("segame_redteam", "redteam", params_file=file)


def write_path(tmp_path):
    """10 m east in 10 s, then 5 m north in 5 s, at 3 m."""
    path = tmp_path / "path.csv"
    path.write_text("t_s,x_m,y_m,z_m\n0,10,10,3\n10,20,10,3\n15,20,15,3\n")
    return path


def vehicle_log(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_mission_read_back_item_by_item_and_no_arming_without_the_parameter(processes, tmp_path, site, ros):
    vehicle, port, log = start_vehicle(processes, tmp_path, "ardupilot", "--rerequest-every", "2", "--loss", "0.05")
    diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 10)
    node = start_redteam(processes, tmp_path, site, port, "ardupilot", path_source="straight", allow_arm=False)
    node.wait_for_output(r"mission: 4 items uploaded \(\d+ re-requested\), read back: identical", timeout=40)
    vehicle.wait_for_output(r"re-requesting mission item 1", timeout=5)
    assert ros.spin_until(lambda: any("allow_arm" in s.message for d in diagnostics for s in d.status), 10)
    time.sleep(2.0)
    node.stop()
    assert "armed" not in vehicle.output.replace("disarmed", "")
    assert all(row["armed"] == "0" for row in vehicle_log(log))
    # read the mission back ourselves: a0 from the site's start to its goal, in WGS84
    link = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=250, dialect="common")
    link.mav.mission_request_list_send(1, 1, 0)
    count = link.recv_match(type="MISSION_COUNT", blocking=True, timeout=3)
    assert count is not None and count.count == 4
    items = []
    for seq in range(count.count):
        for _ in range(5):
            link.mav.mission_request_int_send(1, 1, seq, 0)
            item = link.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=1)
            if item is not None and item.seq == seq:
                items.append(item)
                break
    link.close()
    assert [i.command for i in items[1:]] == [22, 16, 16]  # take-off, then the waypoints (item 0 is home)
    site_data = yaml.safe_load(site.read_text())["attacker"]
    for item, (x, y) in zip(items[2:], (site_data["start"], site_data["goal"]), strict=True):
        north, east = _north_east(item.x * 1e-7, item.y * 1e-7)
        assert (east, north) == pytest.approx((x, y), abs=0.02)
        assert item.z == pytest.approx(3.0) and item.frame == 6  # MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def _interpolate(rows, t, keys):
    times = np.array([float(r["time_s"]) for r in rows])
    return np.array([np.interp(t, times, [float(r[k]) for r in rows]) for k in keys])


def test_truth_matches_the_vehicle_log_then_abort_holds_and_lands(processes, tmp_path, site, ros):
    vehicle, port, log = start_vehicle(processes, tmp_path, "ardupilot", "--loss", "0.05")
    truth = ros.collect(Odometry, "/segame/redteam/truth", STATE_QOS)
    node = start_redteam(processes, tmp_path, site, port, "ardupilot", upload_mission=False)
    node.wait_for_output(r"state following", timeout=30)
    time.sleep(4.0)
    client = ros.node.create_client(RedteamAbort, "/segame/redteam/abort")
    refused = ros.call(client, RedteamAbort.Request(action="sideways"), timeout=10)
    assert not refused.accepted and "action" in refused.message
    answer = ros.call(client, RedteamAbort.Request(action="hold"), timeout=10)
    assert answer.accepted and "hold" in answer.message
    vehicle.wait_for_output(r"mode GUIDED -> BRAKE", timeout=5)
    ros.spin_until(lambda: False, 2.0)
    assert ros.call(client, RedteamAbort.Request(action="land"), timeout=10).accepted
    vehicle.wait_for_output(r"mode BRAKE -> LAND", timeout=5)
    vehicle.wait_for_output(r"landed", timeout=15)
    node.stop()
    vehicle.stop()
    rows = vehicle_log(log)
    airborne = [m for m in truth if m.pose.pose.position.z > 1.0]
    assert len(airborne) > 100
    errors = []
    for msg in airborne:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        north, east, down = _interpolate(rows, t, ("north_m", "east_m", "down_m"))
        p = msg.pose.pose.position
        errors.append(math.dist((p.x, p.y, p.z), (HOME_MAP[0] + east, HOME_MAP[1] + north, HOME_MAP[2] - down)))
    # the fake reports its position with 2 cm of noise; a wrong axis, origin or stamp is metres off
    assert np.sqrt(np.mean(np.square(errors))) < 0.08 and max(errors) < 0.25
    hold_rows = [r for r in rows if r["mode"] == "BRAKE"]
    assert hold_rows and float(hold_rows[-1]["time_s"]) - float(hold_rows[0]["time_s"]) > 1.5


def test_link_loss_holds_then_lands(processes, tmp_path, site, ros):
    # the link drops for 8 s, about 3 s into the path; the vehicle's own failsafes and the node's agree
    vehicle, port, log = start_vehicle(processes, tmp_path, "px4", "--link-drop", "12:8")
    diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 10)
    node = start_redteam(processes, tmp_path, site, port, "px4", upload_mission=False)
    node.wait_for_output(r"state link_lost_hold", timeout=40)
    node.wait_for_output(r"state link_lost_land", timeout=10)
    vehicle.wait_for_output(r"landed", timeout=30)
    node.stop()
    modes = [r["mode"] for r in vehicle_log(log) if r["armed"] == "1"]
    assert "OFFBOARD" in modes and "AUTO.LOITER" in modes and "AUTO.LAND" in modes
    landing = modes.index("AUTO.LAND")
    assert modes.index("AUTO.LOITER") < landing and "AUTO.LOITER" not in modes[landing:]
    ros.spin_until(lambda: False, 0.5)
    histories = [v.value for d in diagnostics for s in d.status if s.name == "segame redteam" for v in s.values
                 if v.key == "history"]
    assert any("following > link_lost_hold > link_lost_land" in h for h in histories)


def test_geofence_breach_holds(processes, tmp_path, site):
    # a 12 m/s westerly gust beyond the vehicle's authority pushes it out of the fence (site box + 5 m)
    vehicle, port, log = start_vehicle(processes, tmp_path, "px4", "--gust", "10:5:0:-12")
    node = start_redteam(processes, tmp_path, site, port, "px4", upload_mission=False, launch_delay=30.0)
    node.wait_for_output(r"state hold: geofence breach at \[(-[5-9]|-1\d)", timeout=40)
    vehicle.wait_for_output(r"mode OFFBOARD -> AUTO.LOITER", timeout=5)
    node.stop()
    rows = vehicle_log(log)
    assert min(HOME_MAP[0] + float(r["east_m"]) for r in rows) < -5.0
