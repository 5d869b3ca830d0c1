"""The HTML reports rendered by headless Chromium (Debian's `chromium`). A run's (segame_viewer.report): the
page's text names the plan and every camera, and the screenshot shows the figures' colours where they belong:
the predicted path's red and the buildings' blue-grey on the map, each camera's sighting markers' green in the
timelines. A trial's (`segame trial-report` of segame_testing.trial_dir's folder): in the screenshot, down the
page, the P_d figure's site-model and calibrated points, the two maps side by side with matched rays on both and
unmatched ones on (a0,d0)'s only, the bearing errors' points, the camera timelines."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from PIL import Image
from rclpy.serialization import serialize_message
from segame_common.time_conversions import time_from_seconds
from segame_msgs.msg import AttackerPath, PtzState, SensorMount, SensorMountArray, Sighting, SightingArray
from segame_planner.cli import main as segame_main
from segame_testing.trial_dir import definition, write_trial_dir
from segame_viewer.recording import BagWriter
from segame_viewer.report import main as report_main
from segame_viewer.trial_report import SCENARIO_COLOURS, UNMATCHED
from std_msgs.msg import Header

SITE = Path(__file__).resolve().parents[1] / "ros2_ws/src/segame_planner/sites/case_study.yaml"
CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars"]
CAMERAS = {"d1": (35.0, 22.0, 4.0), "d4": (75.0, 50.0, 4.0)}
WIDTH, HEIGHT = 1000, 2000


def write_trial(path: Path) -> None:
    bag = BagWriter(path, definition, max_bytes=10 ** 8)
    topics = {"/segame/plan/mounts": "segame_msgs/msg/SensorMountArray",
              "/segame/plan/attacker_path": "segame_msgs/msg/AttackerPath",
              "/segame/sim/truth": "nav_msgs/msg/Odometry", "/segame/sightings": "segame_msgs/msg/SightingArray",
              **{f"/segame/ptz/{c}/state": "segame_msgs/msg/PtzState" for c in CAMERAS}}
    for topic, type_name in topics.items():
        bag.add_topic(topic, type_name)
    t0 = 1.8e9
    mounts = [SensorMount(sensor_id=c, position=Point(x=p[0], y=p[1], z=p[2])) for c, p in CAMERAS.items()]
    bag.write("/segame/plan/mounts", serialize_message(SensorMountArray(plan_id="plan-report-1", mounts=mounts)),
              int(t0 * 1e9))
    path_msg = AttackerPath(plan_id="plan-report-1", waypoints=[Point(x=5.0, y=5.0), Point(x=50.0, y=35.0),
                                                                 Point(x=95.0, y=95.0)])
    bag.write("/segame/plan/attacker_path", serialize_message(path_msg), int(t0 * 1e9))
    for k in range(200):
        t = t0 + 0.1 * k
        header = Header(stamp=time_from_seconds(t), frame_id="map")
        for i, camera in enumerate(CAMERAS):
            pan = math.radians(45 + 100 * i) + 0.8 * math.sin(0.3 * k * 0.1)
            bag.write(f"/segame/ptz/{camera}/state", serialize_message(PtzState(
                header=header, camera_id=camera, commanded_pan=pan, measured_pan=pan + 0.02, measured_valid=True)),
                int(t * 1e9))
        truth = Odometry(header=header)
        truth.pose.pose.position = Point(x=5.0 + 0.4 * k, y=5.0 + 0.3 * k, z=8.0)
        bag.write("/segame/sim/truth", serialize_message(truth), int(t * 1e9))
        if k % 10 == 0:
            sightings = [Sighting(header=header, camera_id=c, ray_origin=Point(x=p[0], y=p[1], z=p[2]),
                                  bearing=math.atan2(5.0 + 0.3 * k - p[1], 5.0 + 0.4 * k - p[0]))
                         for c, p in CAMERAS.items()]
            bag.write("/segame/sightings", serialize_message(SightingArray(header=header, sightings=sightings)),
                      int(t * 1e9))
    bag.close()


def share_of(pixels: np.ndarray, rgb: tuple[int, int, int], tolerance: int = 12) -> float:
    return float(np.mean(np.all(np.abs(pixels[..., :3].astype(int) - rgb) <= tolerance, axis=-1)))


def test_report_renders_the_plan_the_map_and_every_camera(tmp_path):
    bag, page, shot = tmp_path / "trial.mcap", tmp_path / "report.html", tmp_path / "report.png"
    write_trial(bag)
    assert report_main([str(bag), "--site", str(SITE), "--out", str(page), "--title", "trial 1"]) == 0
    profile = tmp_path / "chromium-profile"
    common = [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", f"--window-size={WIDTH},{HEIGHT}"]
    dom = subprocess.run([*common, "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=60,
                         check=True).stdout
    assert "plan plan-report-1: 2 mounts, 40 sightings, 200 truth samples" in " ".join(dom.split())
    assert 'data-camera="d1"' in dom and 'data-camera="d4"' in dom
    subprocess.run([*common, f"--screenshot={shot}", page.as_uri()], capture_output=True, timeout=60, check=True)
    pixels = np.asarray(Image.open(shot).convert("RGB"))
    assert pixels.shape[:2] == (HEIGHT, WIDTH)
    map_band, camera_band = pixels[100:900], pixels[900:]
    # well above the legend's short line alone; the drawn path covers 1.7e-3 of the band
    assert share_of(map_band, (0xe6, 0x33, 0x33)) > 5e-4, "the predicted path (red) is not on the map"
    assert share_of(map_band, (0x8c, 0x99, 0xb3)) > 1e-2, "no buildings on the map"
    assert share_of(camera_band, (0x2c, 0xa0, 0x2c)) > 1e-5, "no sighting markers in the camera timelines"
    assert share_of(camera_band, (0x1f, 0x77, 0xb4)) > 1e-4, "no commanded pan in the camera timelines"



def first_row(pixels: np.ndarray, colour: str, last: bool = False) -> int:
    """The first (or last) screenshot row holding the colour (within 20 per channel)."""
    rows = np.flatnonzero(np.any(np.all(np.abs(pixels.astype(int) - rgb_of(colour)) <= 20, axis=-1), axis=1))
    assert rows.size, f"{colour} is nowhere on the page"
    return int(rows[-1] if last else rows[0])


def rgb_of(colour: str) -> tuple[int, int, int]:
    return tuple(int(colour[i:i + 2], 16) for i in (1, 3, 5))


def test_trial_report_shows_every_figure_in_its_place(tmp_path):
    site, out = write_trial_dir(tmp_path)
    assert segame_main(["trial-report", str(site), str(out)]) == 0
    page, shot, width, height = out / "report.html", tmp_path / "trial.png", 1000, 4000
    common = [CHROMIUM, *FLAGS, f"--user-data-dir={tmp_path / 'chromium-profile'}", f"--window-size={width},{height}"]
    # one launch, the screenshot (the page's text and numbers: ros2_ws/src/segame_viewer/test/test_trial_report.py)
    subprocess.run([*common, f"--screenshot={shot}", page.as_uri()], capture_output=True, timeout=60, check=True)
    pixels = np.asarray(Image.open(shot).convert("RGB"))
    assert pixels.shape[:2] == (height, width)
    # down the page: the P_d figure's site-model points, the maps' rays, the bearing errors' (a*,d*) points,
    # the camera timelines' commanded pan
    pd, maps = first_row(pixels, "#1f77b4"), first_row(pixels, UNMATCHED)
    errors, timelines = first_row(pixels, SCENARIO_COLOURS[3]), first_row(pixels, "#1f77b4", last=True)
    assert pd < maps < errors < timelines, (pd, maps, errors, timelines)
    assert share_of(pixels[pd:maps], rgb_of("#ff7f0e"), 20) > 1e-5, "no calibrated points in the P_d figure"
    band = pixels[maps - 300:errors].astype(int)  # the maps side by side, (a0,d0) left and (a*,d*) right
    r, g, b = band[..., 0], band[..., 1], band[..., 2]
    # by hue: the maps are drawn smaller than their PNG, so a thin ray's pixels are blends of its colour
    magenta, green = (r - g > 60) & (b - g > 60), (g - r > 60) & (g - b > 40)
    half = width // 2
    left, right = (magenta[:, :half].sum(), green[:, :half].sum()), (magenta[:, half:].sum(), green[:, half:].sum())
    assert left[1] > 3 * right[0] and right[1] > 3 * right[0], f"matched rays (green) {left[1]}, {right[1]} px"
    assert left[0] > 3 * right[0], f"unmatched rays (magenta): {left[0]} px left, {right[0]} right (its legend)"
