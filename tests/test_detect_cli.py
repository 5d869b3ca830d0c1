"""`segame detect` on a recording and its pan log, as a field crew re-scores a day: the installed CLI
reads an MPEG-4 file written by OpenCV and a pan log CSV, and its sightings CSV points at the drone."""

import csv
import math
import subprocess

import cv2
import numpy as np
from harness import executable
from segame_sim.clips import ClipSpec, render_clip
from test_detector_core import AREA, BUILDINGS, PASS

INTRINSICS = """width: 640
height: 360
hfov_by_zoom: [{hfov}]
tilt: {tilt}
"""


def record(tmp_path, spec: ClipSpec):
    video, pan_log = tmp_path / "day.mp4", tmp_path / "pan.csv"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), spec.fps, (spec.width, spec.height))
    truth = []
    with pan_log.open("w", newline="") as f:
        log = csv.writer(f)
        log.writerow(["time_s", "pan_rad"])
        for frame in render_clip(spec, BUILDINGS, AREA):
            writer.write(frame.image)
            log.writerow([f"{100.0 + frame.time:.6f}", f"{frame.yaw:.9f}"])
            d = frame.drone - np.asarray(spec.mount)
            truth.append(math.atan2(d[1], d[0]))
    writer.release()
    (tmp_path / "cam.yaml").write_text(INTRINSICS.format(hfov=spec.hfov, tilt=spec.tilt))
    return video, pan_log, truth


def segame(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(executable("segame_planner", "segame")), "detect", *args], capture_output=True,
                          text=True, timeout=300)


def test_detect_scores_a_recording_against_its_pan_log(tmp_path):
    video, pan_log, truth = record(tmp_path, ClipSpec(**{**PASS.__dict__, "codec": False}))
    out = tmp_path / "sightings.csv"
    proc = segame(str(video), "--pan-log", str(pan_log), "--intrinsics", str(tmp_path / "cam.yaml"), "--out", str(out),
                  "--video-start", "100.0", "--annotated", str(tmp_path / "annotated.mp4"))
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(out.open()))
    assert len(rows) > 60, proc.stdout
    errors = [math.degrees((float(r["bearing_rad"]) - truth[int(r["frame"])] + math.pi) % (2 * math.pi) - math.pi)
              for r in rows]
    assert np.sqrt(np.mean(np.square(errors))) < 0.5, errors[:10]
    assert cv2.VideoCapture(str(tmp_path / "annotated.mp4")).isOpened()


def test_detect_refuses_bad_inputs_in_one_line(tmp_path):
    video, pan_log, _ = record(tmp_path, ClipSpec(**{**PASS.__dict__, "codec": False, "duration": 1.0}))
    bad_log = tmp_path / "bad.csv"
    bad_log.write_text("t,pan\n0,0\n")
    bad_row = tmp_path / "row.csv"
    bad_row.write_text("time_s,pan_rad\n0,north\n")
    bad_cam = tmp_path / "badcam.yaml"
    bad_cam.write_text("width: 640\nheight: 360\nhfov_by_zoom: [7.0]\n")
    cam = str(tmp_path / "cam.yaml")
    for args, field in (([str(video), "--pan-log", str(bad_log), "--intrinsics", cam], "time_s and pan_rad"),
                        ([str(video), "--pan-log", str(bad_row), "--intrinsics", cam], "row.csv:2"),
                        ([str(video), "--pan-log", str(pan_log), "--intrinsics", str(bad_cam)], "hfov_by_zoom"),
                        ([str(tmp_path / "none.mp4"), "--pan-log", str(pan_log), "--intrinsics", cam], "none.mp4"),
                        ([str(pan_log), "--pan-log", str(pan_log), "--intrinsics", cam], "pan.csv")):
        proc = segame(*args, "--out", str(tmp_path / "o.csv"))
        assert proc.returncode == 2, (args, proc.stderr)
        assert field in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
