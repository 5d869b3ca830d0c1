"""`sim` against bad input: a plan for another site, a camera name not in the plan, an unreadable path file,
stream clients that stall, hang up mid-frame or come ten at once. One log line each, an ERROR on
/diagnostics, and the sim keeps serving."""

import hashlib
import socket
import struct
import time
from concurrent.futures import ThreadPoolExecutor
from urllib.parse import quote

import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from harness import CAMERA_PASSWORD
from test_sim_system import CAMERA, publish_plan
from test_sim_video import open_stream

FLV = "/flv?port=1935&app=bcs&stream=channel0_main.bcs&user=admin&password="
SECRET = quote(CAMERA_PASSWORD, safe="")


def sim_params(tmp_path, site, creds, **extra):
    path = tmp_path / "sim.yaml"
    path.write_text(yaml.safe_dump({"sim": {"ros__parameters": {
        "site_file": str(site), "credentials_file": str(creds), "video_fps": 10.0, **extra}}}))
    return path


def stalled_client(port: int) -> socket.socket:
    """Asks for the stream and never reads: the server's writes fill the socket buffer and block."""
    s = socket.create_connection(("127.0.0.1", port))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.sendall(f"GET {FLV}{SECRET} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
    return s


def test_sim_refuses_a_plan_for_another_site_and_a_missing_path_file(processes, ros, tmp_path, creds, repo):
    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / "airfield.yaml"
    diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 10)
    sim = processes.start("segame_sim", "sim", params_file=sim_params(
        tmp_path, site, creds, path_source="csv", path_csv=str(tmp_path / "missing.csv"), cameras=[CAMERA, "cam9"]))
    sim.wait_for_output(r"path_csv: .*missing\.csv: No such file or directory; the drone stays on the ground")
    keep = publish_plan(ros, "0" * 64, time.time())  # noqa: F841 - latched
    sim.wait_for_output(r"plan test-plan: site_hash 000000000000 is not this site's \w{12}; cameras unchanged")
    assert ros.spin_until(lambda: any(s.level == DiagnosticStatus.ERROR and "site_hash" in s.message
                                      for d in diagnostics for s in d.status if s.name == "segame sim"), timeout=5)
    keep = publish_plan(ros, hashlib.sha256(site.read_bytes()).hexdigest(), time.time())  # noqa: F841
    sim.wait_for_output(r"cameras: 'cam9' is not a directional mount of plan test-plan")
    sim.wait_for_output(rf"camera {CAMERA} on http://127\.0\.0\.1:\d+")
    assert sim.running()


def test_sim_serves_on_through_stalled_broken_and_many_clients(processes, ros, tmp_path, creds, repo):
    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / "airfield.yaml"
    sim = processes.start("segame_sim", "sim", params_file=sim_params(tmp_path, site, creds, path_source="none"))
    keep = publish_plan(ros, hashlib.sha256(site.read_bytes()).hexdigest(), time.time())  # noqa: F841
    url = sim.wait_for_output(rf"camera {CAMERA} on (http://127\.0\.0\.1:\d+)").group(1)
    port = int(url.rsplit(":", 1)[1])
    stalled = [stalled_client(port) for _ in range(2)]
    for _ in range(3):  # hang up in the middle of the stream
        s = socket.create_connection(("127.0.0.1", port))
        s.sendall(f"GET {FLV}{SECRET} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        s.recv(3000)
        s.close()
    for _ in range(2):  # reset (RST) in the middle of the request
        s = socket.create_connection(("127.0.0.1", port))
        s.sendall(b"GET /cgi-bin/api.cgi?cmd=")
        s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        s.close()
    with ThreadPoolExecutor(10) as pool:  # ten clients at once
        crowd = list(pool.map(lambda _: open_stream(f"{url}{FLV}{SECRET}"), range(10)))
    try:
        read = [cap.read()[0] for cap in crowd]
        assert sum(read) == 10, read
        for cap in crowd[1:]:
            cap.release()
        frames = sum(crowd[0].read()[0] for _ in range(20))
        assert frames == 20
    finally:
        for cap in crowd:
            cap.release()
        for s in stalled:
            s.close()
    assert sim.running()
    assert "Traceback" not in sim.output
    resets = [line for line in sim.output.splitlines() if "ConnectionResetError" in line]
    assert 1 <= len(resets) <= 2 and all(line.startswith(f"camera {port}: client 127.0.0.1:") for line in resets)


def fast_path(ros, site_hash: str, launch: float):
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Point
    from segame_common.qos import PLAN_QOS
    from segame_msgs.msg import AttackerPath

    pub = ros.node.create_publisher(AttackerPath, "/segame/plan/attacker_path", PLAN_QOS)
    # 50 m in 20 s: 2.5 m/s, the airfield's own attacker.max_speed
    pub.publish(AttackerPath(plan_id="fast-plan", site_hash=site_hash, launch_time=Time(sec=int(launch)),
                             waypoints=[Point(x=10.0, y=5.0, z=3.0), Point(x=60.0, y=5.0, z=3.0)], times=[0.0, 20.0],
                             max_speed=2.5))
    return pub


def test_sim_flies_a_plan_at_the_sites_own_speed_and_refuses_one_it_cannot_fly(processes, ros, tmp_path, creds, repo):
    from nav_msgs.msg import Odometry
    from segame_common.qos import STATE_QOS

    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / "airfield.yaml"
    site_hash = hashlib.sha256(site.read_bytes()).hexdigest()
    keep = fast_path(ros, site_hash, time.time() + 2.0)  # noqa: F841 - latched
    slow = processes.start("segame_sim", "sim", params_file=sim_params(tmp_path, site, creds, max_speed=1.0))
    slow.wait_for_output(r"attacker_path of plan fast-plan: needs 2\.50 m/s, the drone's max_speed is 1\.00 m/s; "
                         r"ignored")
    assert slow.running()
    slow.stop()
    ros.node.destroy_publisher(keep)  # that launch may be long past: the next sim gets a path launched after it starts
    odometry = ros.collect(Odometry, "/segame/sim/truth", STATE_QOS)
    sim = processes.start("segame_sim", "sim", params_file=sim_params(tmp_path, site, creds))  # max_speed: the site's
    sim.wait_for_output(r"waiting for a plan")
    keep = fast_path(ros, site_hash, time.time() + 1.0)  # noqa: F841 - latched
    sim.wait_for_output(r"drone: flying plan fast-plan's path, launch at \S+, top speed 2\.50 of 2\.50 m/s")
    assert ros.spin_until(lambda: any(m.twist.twist.linear.x > 2.3 for m in odometry), timeout=30)


def test_sim_refuses_a_non_convex_building_at_start(processes, tmp_path, creds, repo):
    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / "airfield.yaml"
    spec = yaml.safe_load(site.read_text())
    spec["buildings"][1]["vertices"] = [[15, 50], [35, 50], [25, 55], [35, 65], [15, 65]]  # a notch: not convex
    bad = tmp_path / "notched.yaml"
    bad.write_text(yaml.safe_dump(spec))
    sim = processes.start("segame_sim", "sim", params_file=sim_params(tmp_path, bad, creds))
    assert sim.popen.wait(30) == 2
    lines = [line for line in sim.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("sim: cannot start: buildings[1].vertices: building "), sim.output
    assert "is not convex" in lines[0]


def test_sim_names_a_ragged_path_row(processes, tmp_path, creds, repo):
    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / "airfield.yaml"
    path = tmp_path / "path.csv"
    path.write_text("t_s,x_m,y_m\n0,10,10\n5,20\n10,30,30\n")  # row 3 lacks y_m
    sim = processes.start("segame_sim", "sim", params_file=sim_params(tmp_path, site, creds, path_source="csv",
                                                                      path_csv=str(path)))
    sim.wait_for_output(r"path_csv: \S*path\.csv:3: has 2 fields, the header names 3; the drone stays on the ground")
    assert sim.running() and "Traceback" not in sim.output and "TypeError" not in sim.output


def test_sim_refuses_an_absurd_pose_keeps_the_last_good_one_and_clears_its_error(processes, ros, tmp_path, creds,
                                                                                  repo):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from segame_common.qos import STATE_QOS

    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / "airfield.yaml"
    diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 10)
    odometry = ros.collect(Odometry, "/segame/sim/truth", STATE_QOS)
    pose = ros.node.create_publisher(PoseStamped, "/segame/redteam/pose", STATE_QOS)
    sim = processes.start("segame_sim", "sim", params_file=sim_params(tmp_path, site, creds, path_source="pose"))

    def send(x: float, y: float, z: float) -> None:
        msg = PoseStamped()
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
        pose.publish(msg)

    def sim_status():
        statuses = [s for d in diagnostics for s in d.status if s.name == "segame sim"]
        return statuses[-1] if statuses else None

    def near(x: float, y: float) -> bool:
        return bool(odometry) and abs(odometry[-1].pose.pose.position.x - x) < 0.2 and \
            abs(odometry[-1].pose.pose.position.y - y) < 0.2

    assert ros.spin_until(lambda: (send(20.0, 30.0, 3.0), near(20.0, 30.0))[1], timeout=40)
    send(1e308, 30.0, 3.0)
    sim.wait_for_output(r"pose: \(1e\+308, 30, 3\) m is outside the site's map by more than 1000 m or above 1000 m; "
                        r"ignored, the drone keeps its last setpoint")
    assert ros.spin_until(lambda: sim_status() is not None and sim_status().level == DiagnosticStatus.ERROR, 10)
    ros.spin_until(lambda: False, timeout=2.0)
    assert near(20.0, 30.0)  # held where the last good setpoint put it
    assert ros.spin_until(lambda: (send(22.0, 30.0, 3.0), near(22.0, 30.0))[1], timeout=30)
    assert ros.spin_until(lambda: sim_status().level != DiagnosticStatus.ERROR, timeout=10), sim_status().message
    assert sim.running() and "Traceback" not in sim.output
