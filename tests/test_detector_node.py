"""The detector node against a camera's stream that it cannot place in time, and a camera that goes away:
no PtzState, no sightings (and diagnostics say why); the stream lost, diagnostics say so and the node
reconnects with backoff when the camera returns."""

import socket

import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from harness import start_fake_camera
from segame_common.qos import EVENT_QOS
from segame_msgs.msg import SightingArray

CAMERA = "cam7"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def statuses(diagnostics: list) -> list:
    return [s for d in diagnostics for s in d.status if s.name == f"segame detector {CAMERA}"]


def value(status, key: str) -> str:
    return next(kv.value for kv in status.values if kv.key == key)


def test_detector_without_a_pan_reports_nothing_and_rides_out_a_lost_stream(processes, ros, tmp_path, creds, repo):
    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / "airfield.yaml"
    port = free_port()
    camera_args = ("--port", str(port), "--video-site", str(site), "--video-mount", "47.5,52,4", "--video-drone",
                   "47.5,47,3", "--video-home-heading", "1.527", "--video-fps", "10")
    start_fake_camera(processes, "fake_reolink", creds, *camera_args)
    intrinsics = tmp_path / "cam.yaml"
    intrinsics.write_text(yaml.safe_dump({"width": 640, "height": 360, "hfov_by_zoom": [1.5184]}))
    params = tmp_path / "detector.yaml"
    params.write_text(yaml.safe_dump({"detector": {"ros__parameters": {
        "camera_id": CAMERA, "credentials_file": str(creds), "intrinsics_file": str(intrinsics),
        "mount_source": "parameters", "mount.x": 47.5, "mount.y": 52.0, "mount.z": 4.0,
        "video_url": f"http://127.0.0.1:{port}/flv?port=1935&app=bcs&stream=channel0_main.bcs"
                     "&user={user}&password={password}"}}}))
    detector = processes.start("segame_detector", "detector", params_file=params)
    sightings = ros.collect(SightingArray, "/segame/sightings", EVENT_QOS)
    diagnostics = ros.collect(DiagnosticArray, "/diagnostics", 10)
    assert ros.spin_until(lambda: any("no PtzState" in s.message and int(value(s, "skipped_no_pan")) > 20
                                      for s in statuses(diagnostics)), timeout=30), detector.output
    assert not sightings  # a hovering drone in full view, and no pan to place it with
    processes.started[0].stop()  # the camera goes away
    assert ros.spin_until(lambda: any(s.level == DiagnosticStatus.ERROR and "reconnecting" in s.message
                                      for s in statuses(diagnostics)), timeout=20), detector.output
    start_fake_camera(processes, "fake_reolink", creds, *camera_args)
    n = len(diagnostics)
    assert ros.spin_until(lambda: any(int(value(s, "reconnects")) >= 1 and int(value(s, "fps")) > 0
                                      for s in statuses(diagnostics[n:])), timeout=60), detector.output
    assert detector.running() and "Traceback" not in detector.output
    assert "pw-Zq8" not in detector.output
