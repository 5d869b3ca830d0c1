"""`segame detect` on a recording and its pan log, as a field crew re-scores a day: the installed CLI
reads an MPEG-4 file written by OpenCV and a pan log CSV, and its sightings CSV points at the drone. The inputs
it refuses are given to the same entry point (segame_planner.cli.main) in this process."""

import csv
import math
import re
import subprocess

import cv2
import numpy as np
from harness import executable
from segame_detector.synthetic import PanoramaClip
from segame_detector.synthetic import frames as synthetic_frames
from segame_planner.cli import main as cli_main
from segame_sim.render.clips import ClipSpec, render_clip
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
    with pan_log.open("w", newline="") as f, (tmp_path / "truth.csv").open("w", newline="") as g:
        log, truth_log = csv.writer(f), csv.writer(g)
        log.writerow(["time_s", "pan_rad"])
        truth_log.writerow(["time_s", "bearing_rad", "elevation_rad", "u_px", "v_px", "span_px", "in_view"])
        for frame in render_clip(spec, BUILDINGS, AREA):
            writer.write(frame.image)
            log.writerow([f"{100.0 + frame.time:.6f}", f"{frame.yaw:.9f}"])
            d = frame.drone - np.asarray(spec.mount)
            truth.append(math.atan2(d[1], d[0]))
            seen = frame.truth is not None and frame.truth.status == "in_view"
            truth_log.writerow([f"{100.0 + frame.time:.6f}", f"{truth[-1]:.9f}",
                                f"{math.atan2(d[2], math.hypot(d[0], d[1])):.9f}",
                                f"{frame.truth.u:.3f}" if seen else 0, f"{frame.truth.v:.3f}" if seen else 0,
                                f"{frame.truth.size:.3f}" if seen else 0, int(seen)])
    writer.release()
    (tmp_path / "cam.yaml").write_text(INTRINSICS.format(hfov=spec.hfov, tilt=spec.tilt))
    return video, pan_log, truth


def segame(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(executable("segame_planner", "segame")), "detect", *args], capture_output=True,
                          text=True, timeout=300)


def segame_here(capfd, *args: str) -> subprocess.CompletedProcess:
    """`segame detect` called in this process, as the installed `segame` calls it (segame_planner.cli.main),
    everything written to the file descriptors 1 and 2 captured (OpenCV's own warnings too): what the
    subprocess would print, without a second interpreter's start per refused input."""
    capfd.readouterr()
    try:
        code = cli_main(["detect", *args])
    except SystemExit as exc:  # argparse's refusals
        code = exc.code
    out, err = capfd.readouterr()
    return subprocess.CompletedProcess(["segame", "detect", *args], code, out, err)


def test_detect_scores_a_recording_against_its_pan_log(tmp_path):
    video, pan_log, truth = record(tmp_path, ClipSpec(**{**PASS.__dict__, "codec": False}))
    out = tmp_path / "sightings.csv"
    proc = segame(str(video), "--pan-log", str(pan_log), "--intrinsics", str(tmp_path / "cam.yaml"), "--out", str(out),
                  "--video-start", "100.0", "--annotated", str(tmp_path / "annotated.mp4"),
                  "--truth", str(tmp_path / "truth.csv"))
    assert proc.returncode == 0, proc.stderr
    scored = re.search(r"first sighted within 3 s: (\d+)/(\d+); frame recall where >= 4 px: (\d+)/(\d+) = [\d.]+; "
                       r"false tracks: (\d+) of \d+ in [\d.]+ min; bearing error RMS ([\d.]+) deg", proc.stdout)
    assert scored, proc.stdout
    first, encounters, recalled, eligible, false_tracks, rms = (float(x) for x in scored.groups())
    assert encounters >= 1 and first == encounters and recalled >= 0.7 * eligible > 30, proc.stdout
    assert false_tracks == 0 and rms < 0.5, proc.stdout
    rows = list(csv.DictReader(out.open()))
    assert len(rows) > 60, proc.stdout
    errors = [math.degrees((float(r["bearing_rad"]) - truth[int(r["frame"])] + math.pi) % (2 * math.pi) - math.pi)
              for r in rows]
    assert np.sqrt(np.mean(np.square(errors))) < 0.5, errors[:10]
    assert cv2.VideoCapture(str(tmp_path / "annotated.mp4")).isOpened()


def test_detect_refuses_bad_inputs_in_one_line(tmp_path, capfd):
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
        proc = segame_here(capfd, *args, "--out", str(tmp_path / "o.csv"))
        assert proc.returncode == 2, (args, proc.stderr)
        assert field in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_detect_refuses_what_would_hang_or_crash_it_in_one_line(tmp_path, capfd):
    video, pan_log, _ = record(tmp_path, ClipSpec(**{**PASS.__dict__, "codec": False, "duration": 1.0}))
    huge = tmp_path / "huge.csv"
    with huge.open("wb") as f:
        f.truncate(300 * 1024 * 1024)  # sparse: 300 MB that cost no disk
    far_centre = tmp_path / "far.yaml"
    far_centre.write_text("width: 640\nheight: 360\nhfov_by_zoom: [1.5]\nprincipal_point: [1e300, 180]\n")
    cam, out = str(tmp_path / "cam.yaml"), str(tmp_path / "o.csv")
    for args, field in ((["--pan-log", "/dev/zero", "--intrinsics", cam, "--out", out], "/dev/zero"),
                        (["--pan-log", str(huge), "--intrinsics", cam, "--out", out], "huge.csv"),
                        (["--pan-log", str(pan_log), "--intrinsics", cam, "--out", str(tmp_path / "no" / "o.csv")],
                         "--out"),
                        (["--pan-log", str(pan_log), "--intrinsics", cam, "--out", out, "--video-start", "nan"],
                         "--video-start"),
                        (["--pan-log", str(pan_log), "--intrinsics", str(far_centre), "--out", out],
                         "principal_point")):
        proc = segame_here(capfd, str(video), *args)
        assert proc.returncode == 2, (args, proc.stderr)
        assert field in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def record_panorama(tmp_path, clip: PanoramaClip):
    """A synthetic panning clip (MPEG-4) with the pan log its clip gives (of the wrong sign, if it says so)."""
    video, pan_log = tmp_path / "pano.mp4", tmp_path / "pano_pan.csv"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), clip.fps, (clip.width, clip.height))
    for f in synthetic_frames(clip):
        writer.write(f.image)
    writer.release()
    with pan_log.open("w") as f:
        f.write("time_s,pan_rad\n" + "".join(f"{k / 30:.4f},{clip.logged_yaw(k / 30):.7f}\n"
                                              for k in range(int(30 * clip.duration) + 30)))
    (tmp_path / "pano.yaml").write_text(INTRINSICS.format(hfov=clip.hfov, tilt=0.0))
    return video, pan_log, tmp_path / "pano.yaml"


def test_detect_names_a_pan_log_that_turns_against_the_video(tmp_path, capfd):
    clip = PanoramaClip(duration=2.5, dots=3000, vibration=0.0, log_sign=-1.0)
    video, pan_log, cam = record_panorama(tmp_path, clip)
    proc = segame_here(capfd, str(video), "--pan-log", str(pan_log), "--intrinsics", str(cam), "--out",
                       str(tmp_path / "o.csv"))
    assert proc.returncode == 2, proc.stderr
    assert "pan_rad" in proc.stderr and "opposite" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_detect_tells_a_clock_offset_and_its_progress(tmp_path, capfd):
    # the pan turns back at 2 s and the log runs 0.5 s behind the frames' times
    clip = PanoramaClip(duration=3.0, dots=3000, vibration=0.0, pan_period=4.0, log_offset=0.5)
    video, pan_log, cam = record_panorama(tmp_path, clip)
    proc = segame_here(capfd, str(video), "--pan-log", str(pan_log), "--intrinsics", str(cam), "--out",
                       str(tmp_path / "o.csv"), "--progress", "0.001")
    assert proc.returncode == 0, proc.stderr
    assert "--video-start" in proc.stderr and "+0.50 s" in proc.stderr, proc.stderr
    progress = [line for line in proc.stderr.splitlines() if line.startswith("detect: ")]
    assert progress and "fps" in progress[-1] and "sightings so far" in progress[-1], proc.stderr
