"""The red team in processes: `redteam` flies `fake_vehicle` (MAVLink 2 over UDP on 127.0.0.1) and the test
reads the vehicle's own truth log, the node's log, /diagnostics and /segame/redteam/truth."""

from __future__ import annotations

import csv
import itertools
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
              "path_source": "csv", "path_csv": str(write_path(tmp_path)), "launch_delay": 11.0,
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
    count = None
    for _ in range(5):  # a ground station asks again when the request or the count is lost (5 % each way)
        link.mav.mission_request_list_send(1, 1, 0)
        count = link.recv_match(type="MISSION_COUNT", blocking=True, timeout=1)
        if count is not None:
            break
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


def wait_spinning(ros, proc, pattern, timeout):
    """proc.wait_for_output, with the test's node spun meanwhile (its subscriptions keep every message)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            return proc.wait_for_output(pattern, timeout=0.05)
        except AssertionError:
            if not proc.running():
                raise
            ros.spin_until(lambda: False, 0.2)
    return proc.wait_for_output(pattern, timeout=0.1)


def _interpolate(rows, t, keys):
    times = np.array([float(r["time_s"]) for r in rows])
    return np.array([np.interp(t, times, [float(r[k]) for r in rows]) for k in keys])


def truth_errors(messages, rows, columns, signs) -> list[float]:
    """Distance [m] of each Odometry message from the vehicle's own log at its stamp: the log's (east, north, up)
    columns times `signs`, from HOME_MAP (the fake's NED has down, the Crazyflie's ENU z up)."""
    errors = []
    for msg in messages:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        logged = np.asarray(HOME_MAP) + np.asarray(signs) * _interpolate(rows, t, columns)
        p = msg.pose.pose.position
        errors.append(math.dist((p.x, p.y, p.z), logged))
    return errors


def test_truth_matches_the_vehicle_log_then_abort_holds_and_lands(processes, tmp_path, site, ros):
    vehicle, port, log = start_vehicle(processes, tmp_path, "ardupilot", "--loss", "0.05", "--reject-modes", "2")
    truth = ros.collect(Odometry, "/segame/redteam/truth", STATE_QOS)
    node = start_redteam(processes, tmp_path, site, port, "ardupilot", upload_mission=False)
    wait_spinning(ros, node, r"state following", timeout=30)
    assert vehicle.output.count("rejected (fault)") == 2  # GUIDED asked for again until it was taken
    ros.spin_until(lambda: False, 4.0)
    client = ros.node.create_client(RedteamAbort, "/segame/redteam/abort")
    refused = ros.call(client, RedteamAbort.Request(action="sideways"), timeout=10)
    assert not refused.accepted and "action" in refused.message
    answer = ros.call(client, RedteamAbort.Request(action="hold"), timeout=10)
    assert answer.accepted and "hold" in answer.message
    wait_spinning(ros, vehicle, r"mode GUIDED -> BRAKE", timeout=5)
    ros.spin_until(lambda: False, 2.0)
    assert ros.call(client, RedteamAbort.Request(action="land"), timeout=10).accepted
    wait_spinning(ros, vehicle, r"mode BRAKE -> LAND", timeout=5)
    wait_spinning(ros, vehicle, r"landed", timeout=15)
    node.stop()
    vehicle.stop()
    rows = vehicle_log(log)
    airborne = [m for m in truth if m.pose.pose.position.z > 1.0]
    assert len(airborne) > 100
    errors = truth_errors(airborne, rows, ("east_m", "north_m", "down_m"), (1.0, 1.0, -1.0))
    # the fake reports its position with 2 cm of noise; a wrong axis, origin or stamp is metres off
    assert np.sqrt(np.mean(np.square(errors))) < 0.08 and max(errors) < 0.25
    hold_rows = [r for r in rows if r["mode"] == "BRAKE"]
    assert hold_rows and float(hold_rows[-1]["time_s"]) - float(hold_rows[0]["time_s"]) > 1.5


def test_link_loss_holds_then_lands(processes, tmp_path, site, ros):
    # the link drops for 8 s, a few seconds into the path; the vehicle's own failsafes and the node's agree
    vehicle, port, log = start_vehicle(processes, tmp_path, "px4", "--link-drop", "13:8")
    diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 10)
    node = start_redteam(processes, tmp_path, site, port, "px4", upload_mission=False)
    wait_spinning(ros, node, r"state link_lost_hold", timeout=40)
    wait_spinning(ros, node, r"state link_lost_land", timeout=10)
    wait_spinning(ros, vehicle, r"landed", timeout=30)
    node.stop()
    modes = [r["mode"] for r in vehicle_log(log) if r["armed"] == "1"]
    assert "OFFBOARD" in modes and "AUTO.LOITER" in modes and "AUTO.LAND" in modes
    landing = modes.index("AUTO.LAND")
    assert modes.index("AUTO.LOITER") < landing and "AUTO.LOITER" not in modes[landing:]
    ros.spin_until(lambda: False, 0.5)
    histories = [v.value for d in diagnostics for s in d.status if s.name == "segame redteam" for v in s.values
                 if v.key == "history"]
    assert any("following > link_lost_hold > link_lost_land" in h for h in histories), histories[-1:]


def test_geofence_breach_holds(processes, tmp_path, site):
    # a 12 m/s westerly gust beyond the vehicle's authority pushes it out of the fence (site box + 5 m)
    vehicle, port, log = start_vehicle(processes, tmp_path, "px4", "--gust", "3:5:0:-12")
    node = start_redteam(processes, tmp_path, site, port, "px4", upload_mission=False, launch_delay=30.0)
    node.wait_for_output(r"state hold: geofence breach at \[(-[5-9]|-1\d)", timeout=40)
    vehicle.wait_for_output(r"mode OFFBOARD -> AUTO.LOITER", timeout=5)
    node.stop()
    vehicle.stop()  # its truth log is complete once it has exited
    rows = vehicle_log(log)
    assert min(HOME_MAP[0] + float(r["east_m"]) for r in rows) < -5.0


def test_crazyflie_flies_the_path_logs_at_50_hz_and_lands_on_abort(processes, tmp_path, site, ros):
    log = tmp_path / "crazyflie.csv"
    fake = processes.start("segame_sim", "fake_crazyflie", "--truth-log", str(log), "--loss", "0.05", "--seed", "2")
    port = int(fake.wait_for_output(r"listening on udp://127\.0\.0\.1:(\d+)", timeout=20).group(1))
    truth = ros.collect(Odometry, "/segame/redteam/truth", STATE_QOS)
    node = start_redteam(processes, tmp_path, site, port, "px4", vehicle="crazyflie", url=f"udp://127.0.0.1:{port}",
                         altitude=1.0)  # upload_mission stays true: a Crazyflie has no missions, the node skips it
    wait_spinning(ros, node, r"state following", timeout=30)
    start = len(truth)
    ros.spin_until(lambda: False, 4.0)
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in truth[start:]]
    # the state estimate's log block at 50 Hz: consecutive samples 20 ms apart by the vehicle's own clock (how
    # many a loaded host delivers is a figure, not the verdict)
    assert len(stamps) > 20 and float(np.median(np.diff(stamps))) < 0.025, np.diff(stamps)
    client = ros.node.create_client(RedteamAbort, "/segame/redteam/abort")
    assert ros.call(client, RedteamAbort.Request(action="land"), timeout=10).accepted
    wait_spinning(ros, fake, r"high-level command 8", timeout=5)
    wait_spinning(ros, fake, r"landed \(high-level\)", timeout=15)
    node.stop()
    fake.stop()
    rows = vehicle_log(log)
    flying = [m for m in truth if m.pose.pose.position.z > 0.5]
    errors = truth_errors(flying, rows, ("x_m", "y_m", "z_m"), (1.0, 1.0, 1.0))
    assert len(flying) > 150 and np.sqrt(np.mean(np.square(errors))) < 0.05
    along = [float(r["x_m"]) for r in rows if r["flying"] == "1"]
    assert max(along) > 2.0  # it flew east along the path before the abort


def test_sim_flies_its_drone_from_the_red_team_truth(processes, tmp_path, site, creds, ros):
    params = tmp_path / "sim.yaml"
    params.write_text(yaml.safe_dump({"sim": {"ros__parameters": {
        "site_file": str(site), "credentials_file": str(creds), "path_source": "none",
        "drone_source": "redteam_truth"}}}))
    sim = processes.start("segame_sim", "sim", params_file=params)
    sim.wait_for_output(r"waiting for a plan", timeout=30)
    seen = ros.collect(Odometry, "/segame/sim/truth", STATE_QOS)
    pub = ros.node.create_publisher(Odometry, "/segame/redteam/truth", STATE_QOS)
    # both readers matched: the sim node's (its cameras' drones) and its truth process's; a sample sent while only
    # the first was is never seen by the truth (volatile)
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 2, 20)
    assert ros.spin_until(lambda: False, 1.0) is False and not seen  # no drone before the vehicle's first sample
    t0 = time.time()
    for k in range(60):  # 3 s at 20 Hz: 2 m/s east from (30, 20, 4)
        t = t0 + 0.05 * k
        msg = Odometry()
        msg.header.frame_id = "map"
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int((t % 1.0) * 1e9)
        msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = 30.0 + 2.0 * (t - t0), 20.0, 4.0
        msg.twist.twist.linear.x = 2.0
        pub.publish(msg)
        ros.spin_until(lambda: False, max(0.0, t + 0.05 - time.time()))
    ros.spin_until(lambda: False, 0.5)
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in seen])
    inside = [m for m, t in zip(seen, stamps, strict=True) if t0 + 0.2 < t < t0 + 2.9]
    # the rate the sim holds is a figure (scripts/bench/bench_sim_truth.py); the verdict is where the drone is
    assert len(inside) >= 10 and stamps[stamps > t0].min() < t0 + 1.0 and stamps.max() > t0 + 2.2
    for m in inside:
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        p = m.pose.pose.position
        assert (p.x, p.y, p.z) == pytest.approx((30.0 + 2.0 * (t - t0), 20.0, 4.0), abs=0.02)
    # at the sim's own instants, between the vehicle's samples: the drone is interpolated, not echoed
    offset = np.abs((stamps[stamps > t0] - t0 + 0.025) % 0.05 - 0.025)
    assert np.mean(offset > 0.003) > 0.5, offset


def test_a_bad_path_file_stops_the_node_with_one_line(processes, tmp_path, site):
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,x_m,y_m\n0,10,10\n5,abc,10\n")
    node = start_redteam(processes, tmp_path, site, 9, "px4", path_csv=str(bad))
    assert node.popen.wait(30) == 2
    out = node.output.strip().splitlines()
    assert out[-1].startswith("redteam: cannot start:") and "bad.csv:3.x_m: must be a number" in out[-1]
    assert "Traceback" not in node.output


def test_low_battery_lands(processes, tmp_path, site):
    # 28 % at arming, 1 % a second in the air: below the node's 25 % a few seconds after take-off
    vehicle, port, log = start_vehicle(processes, tmp_path, "px4", "--battery-start", "28", "--battery-seconds", "100")
    node = start_redteam(processes, tmp_path, site, port, "px4", upload_mission=False)
    node.wait_for_output(r"state land: battery 2[0-4] % < 25 %", timeout=40)
    vehicle.wait_for_output(r"mode \S+ -> AUTO.LAND", timeout=5)
    vehicle.wait_for_output(r"landed", timeout=20)
    node.stop()
    assert min(float(r["battery_pct"]) for r in vehicle_log(log)) > 10.0  # the node landed it, not the vehicle


def test_cflib_client_sets_a_parameter_and_leaving_in_the_air_keeps_the_hold(processes, tmp_path):
    """The cflib client against fake_crazyflie with 5 % loss: a parameter written is the fake's, and the client
    closing while the vehicle holds (handed to the high-level commander) leaves it flying: cflib's own
    close_link would send the zero-thrust setpoint that stops the motors."""
    from segame_redteam.crazyflie import CrazyflieVehicle
    from segame_redteam.frames import LocalFrame
    from segame_redteam.vehicle import FOLLOW, HOLD

    log = tmp_path / "crazyflie.csv"
    fake = processes.start("segame_sim", "fake_crazyflie", "--truth-log", str(log), "--loss", "0.05", "--seed", "4")
    port = int(fake.wait_for_output(r"listening on udp://127\.0\.0\.1:(\d+)", timeout=20).group(1))
    vehicle = CrazyflieVehicle(f"udp://127.0.0.1:{port}", LocalFrame((0.0, 0.0, 0.0)))
    try:
        vehicle.set_parameter("posCtlPid.xyVelMax", 1.75)
        fake.wait_for_output(r"param posCtlPid\.xyVelMax = 1\.75", timeout=10)
        deadline = time.monotonic() + 20.0
        while vehicle.telemetry().truth is None and time.monotonic() < deadline:
            time.sleep(0.05)
        vehicle.request_mode(FOLLOW)
        deadline = time.monotonic() + 20.0
        # setpoints to 1 m up at 20 Hz until 0.9 m (the hold is judged at 0.8 m: room for the hold's own drift);
        for k in itertools.count():  # armed after the first second, asked again
            if k >= 20 and k % 20 == 0 and not vehicle.telemetry().armed:  # each second while a loss keeps it down
                vehicle.arm()
            vehicle.send_setpoint([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
            time.sleep(0.05)
            if vehicle.telemetry().truth.position[2] > 0.9 or time.monotonic() > deadline:
                break
        assert vehicle.telemetry().truth.position[2] > 0.9 and vehicle.telemetry().landed is False
        vehicle.request_mode(HOLD)
        fake.wait_for_output(r"high-level command 12", timeout=5)
    finally:
        vehicle.close()
    time.sleep(2.5)  # past the commander watchdog's 2 s: the hold is flown on board
    fake.stop()
    rows = vehicle_log(log)
    assert "motors off" not in fake.output
    assert rows[-1]["flying"] == "1" and float(rows[-1]["z_m"]) > 0.8
