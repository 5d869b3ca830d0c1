"""The facility in processes: `sim` serves a plan's camera, a `ptz_driver` pans it over the camera's HTTP
API, a `detector` reads its HTTP-FLV stream and PtzState, and the sightings point at the drone the sim
flies (its truth on /segame/sim/truth). The plan is published by the test, as the planner would."""

import bisect
import csv
import hashlib
import math
import re
import time

import httpx
import numpy as np
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from segame_common.credentials import load_credentials
from segame_common.qos import EVENT_QOS, IMAGE_QOS, PLAN_QOS, STATE_QOS
from segame_msgs.msg import (
    AttackerPath,
    CameraTruth,
    PanSchedule,
    PtzState,
    SensorMount,
    SensorMountArray,
    SensorSpec,
    SightingArray,
)
from segame_ptz.calibration import onvif_default
from segame_ptz.onvif import OnvifClient
from sensor_msgs.msg import Image
from test_ptz_driver_node import driver_params

CAMERA = "ptzcam01"
MOUNT = (47.5, 52.0)  # on hangar_east's south wall
WIDTH, HEIGHT, HFOV = 640, 360, math.radians(87.0)
DRONE_FRAMES = 400  # frames the detector takes to report the drone 20 times: 40 s of the camera's 10 fps


def stamp(t: float) -> Time:
    return Time(sec=int(t), nanosec=int((t % 1.0) * 1e9))


def publish_plan(ros, site_hash: str, epoch: float):
    mounts = ros.node.create_publisher(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
    path = ros.node.create_publisher(AttackerPath, "/segame/plan/attacker_path", PLAN_QOS)
    schedule = PanSchedule(psi0=math.radians(-90.0), half_sweep=math.radians(25.0), period=25.0, epoch=stamp(epoch))
    mount = SensorMount(sensor_id=CAMERA, building_id="hangar_east", position=Point(x=MOUNT[0], y=MOUNT[1]),
                        spec=SensorSpec(kind=SensorSpec.KIND_DIRECTIONAL, fov=0.5, range=35.0), schedule=schedule)
    omni = SensorMount(sensor_id="radar01", building_id="maintenance", position=Point(x=30.0, y=24.0),
                       spec=SensorSpec(kind=SensorSpec.KIND_OMNI, range=25.0))
    mounts.publish(SensorMountArray(plan_id="test-plan", site_hash=site_hash, mounts=[mount, omni]))
    # a slow pass 5 m in front of the camera, 1 m below it: the drone spans ~6 px at 640x360
    waypoints = [Point(x=44.0, y=47.0, z=3.0), Point(x=51.0, y=47.0, z=3.0)]
    path.publish(AttackerPath(plan_id="test-plan", site_hash=site_hash, launch_time=stamp(epoch + 4.0),
                              waypoints=waypoints, times=[0.0, 20.0], max_speed=1.0))
    return mounts, path


def bearing_of_truth(odometry: list, t: float) -> float:
    times = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in odometry]
    i = min(max(bisect.bisect_left(times, t), 1), len(times) - 1)
    a, b = odometry[i - 1].pose.pose.position, odometry[i].pose.pose.position
    s = (t - times[i - 1]) / max(times[i] - times[i - 1], 1e-9)
    x, y = a.x + s * (b.x - a.x), a.y + s * (b.y - a.y)
    return math.atan2(y - MOUNT[1], x - MOUNT[0])


def drone_errors(sightings: list, odometry: list) -> tuple[list, dict]:
    """The bearing errors [deg] of the drone's tracks, and every track's errors by track id. A track is the
    drone's when its median error is under 2 deg: pan readback, frame latency and centroid together are
    within a degree; the others are clutter (bench_detector counts those)."""
    errors = {}
    for array in sightings:
        for s in array.sightings:
            t = s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec
            error = math.degrees((s.bearing - bearing_of_truth(odometry, t) + math.pi) % (2 * math.pi) - math.pi)
            errors.setdefault(s.track_id, []).append(error)
            assert s.camera_id == CAMERA and s.plan_id == "test-plan"
            assert abs(s.ray_origin.x - MOUNT[0]) < 1e-9
    drone = [e for track in errors.values() if np.median(np.abs(track)) < 2.0 for e in track]
    return drone, errors


def test_sim_driver_and_detector_see_the_drone(processes, ros, tmp_path, creds, repo):
    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / "airfield.yaml"
    epoch = float(int(time.time()))
    keep = publish_plan(ros, hashlib.sha256(site.read_bytes()).hexdigest(), epoch)  # noqa: F841 - latched
    sim_params = tmp_path / "sim.yaml"
    sim_params.write_text(yaml.safe_dump({"sim": {"ros__parameters": {
        "site_file": str(site), "credentials_file": str(creds), "path_source": "plan", "video_width": WIDTH,
        "video_height": HEIGHT, "video_fps": 10.0, "video_hfov": HFOV, "truth_log_dir": str(tmp_path / "truth")}}}))
    sim = processes.start("segame_sim", "sim", params_file=sim_params)
    found = sim.wait_for_output(rf"camera {CAMERA} on (http://127\.0\.0\.1:\d+) rtsp rtsp://(127\.0\.0\.1:\d+)\S* "
                                r"onvif (http://\S+) home_heading=(\S+)", timeout=30)
    url, onvif_url, home = found.group(1), found.group(3), float(found.group(4))
    processes.start("segame_ptz", "ptz_driver", params_file=driver_params(
        tmp_path, url, creds, camera=CAMERA, home_heading=home, schedule_source="plan"))
    intrinsics = tmp_path / "cam.yaml"
    intrinsics.write_text(yaml.safe_dump({"width": WIDTH, "height": HEIGHT, "hfov_by_zoom": [HFOV]}))
    detector_params = tmp_path / "detector.yaml"
    detector_params.write_text(yaml.safe_dump({"detector": {"ros__parameters": {
        "camera_id": CAMERA, "credentials_file": str(creds), "intrinsics_file": str(intrinsics),
        "video_url": url + "/flv?port=1935&app=bcs&stream=channel0_main.bcs&user={user}&password={password}"}}}))
    detector = processes.start("segame_detector", "detector", params_file=detector_params)
    odometry = ros.collect(Odometry, "/segame/sim/truth", STATE_QOS)
    truths = ros.collect(CameraTruth, f"/segame/sim/{CAMERA}/truth", EVENT_QOS)
    states = ros.collect(PtzState, f"/segame/ptz/{CAMERA}/state", STATE_QOS)
    sightings = ros.collect(SightingArray, "/segame/sightings", EVENT_QOS)
    diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 10)
    assert ros.spin_until(lambda: any(s.link_status == PtzState.LINK_UP for s in states), timeout=30)
    ros.spin_until(lambda: False, timeout=3.0)
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in odometry])
    # truth keeps coming at the source (a busy test process may miss messages, which says nothing about the sim);
    # its 50 Hz rate against load is bench_sim_truth's figure: a bound 5x the period fails only a wrong rate
    assert np.median(np.diff(stamps)) <= 5.0 / 50.0, f"truth every {np.median(np.diff(stamps)):.4f} s"
    # wait for the drone's sightings, not any 20: a clutter track may take some of the first ones; the wait is
    # counted in the frames the detector took (a loaded machine renders fewer a second), capped in wall time
    def frames_taken() -> int:
        return max((int(kv.value) for d in diagnostics for st in d.status if st.name == f"segame detector {CAMERA}"
                    for kv in st.values if kv.key == "frames"), default=0)

    ros.spin_until(lambda: len(drone_errors(sightings, odometry)[0]) >= 20 or frames_taken() >= DRONE_FRAMES,
                   timeout=240)
    assert len(drone_errors(sightings, odometry)[0]) >= 20, f"{frames_taken()} frames taken\n{detector.output}"
    drone, errors = drone_errors(sightings, odometry)
    assert len(drone) >= 20, errors
    assert np.sqrt(np.mean(np.square(drone))) < 1.0, errors
    assert any(t.status == CameraTruth.STATUS_IN_VIEW for t in truths)
    rows = list(csv.DictReader((tmp_path / "truth" / f"{CAMERA}.csv").open()))
    assert rows and {"in_view"} <= {r["status"] for r in rows}
    names = {s.name for d in diagnostics for s in d.status}
    assert f"segame detector {CAMERA}" in names and "segame sim" in names
    assert not re.search(r"pw-Zq8", sim.output + detector.output)  # no password in any log
    # the same camera over ONVIF: one axis, whichever protocol reads it
    # (the camera pans meanwhile: the ONVIF reading must lie between HTTP readings taken before and after it)
    # (a sweep turning between the two HTTP reads leaves the ONVIF reading outside them: try again; a wrong
    # conversion misses every time)
    onvif = OnvifClient(onvif_url, *load_credentials(str(creds)))
    onvif.connect()
    readings = []
    for _ in range(5):
        before = httpx.get(f"{url}/__stats").json()["pan_deg"]
        over_onvif = onvif_default(CAMERA).degrees(onvif.position())
        after = httpx.get(f"{url}/__stats").json()["pan_deg"]
        readings.append((before, over_onvif, after))
        if min(before, after) - 0.1 < over_onvif < max(before, after) + 0.1:
            break
    onvif.close()
    assert min(before, after) - 0.1 < over_onvif < max(before, after) + 0.1, readings


def test_sim_publishes_frames_as_images_stamped_like_their_truth(processes, ros, tmp_path, creds, repo):
    """publish_images: each camera's frames on /segame/sim/<camera>/image (bgr8, the frame id from its
    parameter), each stamped with the instant its truth message names, and every frame drawn arrives (raw
    640x360 frames of 0.7 MB, which best effort loses by the half in Fast DDS's fragments)."""
    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / "airfield.yaml"
    keep = publish_plan(ros, hashlib.sha256(site.read_bytes()).hexdigest(), float(int(time.time())))  # noqa: F841
    sim_params = tmp_path / "sim.yaml"
    sim_params.write_text(yaml.safe_dump({"sim": {"ros__parameters": {
        "site_file": str(site), "credentials_file": str(creds), "path_source": "none", "video_width": 640,
        "video_height": 360, "video_fps": 15.0, "publish_images": True}}}))
    # every truth message kept: this process takes 0.7 MB frames between them (the sim keeps the newest 50)
    truths = ros.collect(CameraTruth, f"/segame/sim/{CAMERA}/truth", QoSProfile(depth=1000))
    images = ros.collect(Image, f"/segame/sim/{CAMERA}/image", IMAGE_QOS)
    processes.start("segame_sim", "sim", params_file=sim_params)
    assert ros.spin_until(lambda: len(images) >= 45, timeout=40)
    received = list(images)
    image_stamps = [m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec for m in received]  # [ns]

    def truth_stamps() -> set:
        return {t.header.stamp.sec * 10 ** 9 + t.header.stamp.nanosec for t in truths}

    # a truth message whose datagram was lost (0.7 MB frames fill the socket's buffer on a loaded machine) is
    # sent again after the writer's next heartbeat, seconds later
    ros.spin_until(lambda: set(image_stamps) <= truth_stamps(), timeout=10.0)
    image = received[-1]
    assert (image.encoding, image.width, image.height, image.step) == ("bgr8", 640, 360, 1920)
    assert image.header.frame_id == f"{CAMERA}_optical_frame" and len(image.data) == 640 * 360 * 3
    assert set(image_stamps) <= truth_stamps()
    drawn = [t for t in truth_stamps() if image_stamps[0] <= t <= image_stamps[-1]]
    assert len(image_stamps) >= 0.9 * len(drawn), f"{len(image_stamps)} of {len(drawn)} frames drawn arrived"
    pixels = np.frombuffer(bytes(image.data), np.uint8).reshape(360, 640, 3)
    assert pixels.std() > 5.0  # a rendered scene, not a blank frame


def test_sim_writes_each_cameras_address_and_home_heading_to_its_cameras_file(processes, ros, tmp_path, creds,
                                                                              repo):
    """cameras_file: what a supervisor reads to start each camera's driver and detector (the same as the
    sim's log line says, no credentials), and the address answers as the camera."""
    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / "airfield.yaml"
    keep = publish_plan(ros, hashlib.sha256(site.read_bytes()).hexdigest(), float(int(time.time())))  # noqa: F841
    registry = tmp_path / "run" / "cameras.yaml"
    sim_params = tmp_path / "sim.yaml"
    sim_params.write_text(yaml.safe_dump({"sim": {"ros__parameters": {
        "site_file": str(site), "credentials_file": str(creds), "path_source": "none", "video_fps": 5.0,
        "cameras_file": str(registry)}}}))
    sim = processes.start("segame_sim", "sim", params_file=sim_params)
    found = sim.wait_for_output(rf"camera {CAMERA} on (http://127\.0\.0\.1:\d+) rtsp (\S+) onvif (\S+) "
                                r"home_heading=(\S+)", timeout=30)
    deadline = time.monotonic() + 10.0  # written once every camera of the plan serves, after their log lines
    while not registry.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    written = yaml.safe_load(registry.read_text())
    camera = written["cameras"][CAMERA]
    assert written["plan_id"] == "test-plan" and written["site_hash"] == hashlib.sha256(site.read_bytes()).hexdigest()
    assert (camera["address"], camera["rtsp_url"], camera["onvif_address"]) == found.group(1, 2, 3)
    assert abs(camera["home_heading"] - float(found.group(4))) < 1e-8
    assert camera["mount"][:2] == list(MOUNT)
    assert "pw-Zq8" not in registry.read_text()
    assert httpx.get(camera["address"] + "/__stats").status_code == 200
