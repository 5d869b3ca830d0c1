"""A fake camera that renders video at its own pan, driven by a real ptz_driver: the frames read back from
its HTTP-FLV stream (OpenCV's FFmpeg, as a detector reads a Reolink) move by the pan the camera made."""

import csv
import math
import time
from urllib.parse import quote

import cv2
import numpy as np
from harness import CAMERA_PASSWORD, start_fake_camera
from segame_common.qos import STATE_QOS
from segame_msgs.msg import PtzState
from test_ptz_driver_node import driver_params

HOME = math.radians(270.0)
MOUNT = (60.0, 40.0, 4.0)
FPS, WIDTH, HEIGHT, HFOV = 10.0, 640, 360, math.radians(87.0)


def read_frames(url: str, count: int) -> list[np.ndarray]:
    cap = cv2.VideoCapture(url, cv2.CAP_FFMPEG)
    assert cap.isOpened(), url
    frames = []
    while len(frames) < count:
        ok, frame = cap.read()
        assert ok, f"stream ended after {len(frames)} frames"
        frames.append(frame)
    cap.release()
    return frames


def horizontal_shift(a: np.ndarray, b: np.ndarray) -> float:
    """How far the scene moved right from a to b [px] (phase correlation, Hann window)."""
    ga, gb = (cv2.cvtColor(x, cv2.COLOR_BGR2GRAY).astype(np.float32) for x in (a, b))
    window = cv2.createHanningWindow(ga.shape[::-1], cv2.CV_32F)
    (dx, _), _ = cv2.phaseCorrelate(ga, gb, window)
    return dx


def test_streamed_frames_move_by_the_cameras_pan(processes, ros, tmp_path, creds, repo):
    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / "airfield.yaml"
    log = tmp_path / "truth.csv"
    url = start_fake_camera(processes, "fake_reolink", creds, "--video-site", str(site), "--video-mount",
                            ",".join(map(str, MOUNT)), "--video-home-heading", str(HOME), "--video-fps", str(FPS),
                            "--video-size", f"{WIDTH}x{HEIGHT}", "--video-truth-log", str(log))
    driver = processes.start("segame_ptz", "ptz_driver", params_file=driver_params(
        tmp_path, url, creds, home_heading=HOME, schedule_source="parameters",
        **{"schedule.psi0": math.radians(80.0), "schedule.half_sweep": math.radians(30.0), "schedule.period": 24.0,
           "schedule.epoch": float(int(time.time()))}))
    states = ros.collect(PtzState, "/segame/ptz/cam1/state", STATE_QOS)
    assert ros.spin_until(lambda: bool(states) and states[-1].link_status == PtzState.LINK_UP, timeout=30)
    ros.spin_until(lambda: False, timeout=4.0)  # onto the sweep
    frames = read_frames(f"{url}/flv?port=1935&app=bcs&stream=channel0_main.bcs&user=admin&password="
                         f"{quote(CAMERA_PASSWORD)}", 40)
    rows = [r for r in csv.DictReader(log.open()) if r["stream"] == "1"]
    assert len(rows) >= len(frames)
    focal = 0.5 * WIDTH / math.tan(0.5 * HFOV)
    errors, moved = [], 0.0
    for k in range(1, len(frames)):
        # the camera's own axis (degrees clockwise from home) to the map frame, here and not by the fake:
        # a CCW pan moves the scene right
        yaw_before, yaw_after = (HOME - math.radians(float(rows[i]["pan_deg"])) for i in (k - 1, k))
        expected = focal * (yaw_after - yaw_before)
        moved += abs(expected)
        errors.append(horizontal_shift(frames[k - 1], frames[k]) - expected)
    errors = np.abs(errors)
    assert moved > 40.0, f"the camera hardly panned ({moved:.1f} px over the window)"
    assert np.max(errors) < 1.0, f"frame-to-frame shift off by up to {np.max(errors):.2f} px"
    assert driver.running()
