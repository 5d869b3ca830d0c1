"""A fake camera that renders video at its own pan, driven by a real ptz_driver: the frames read back from
its HTTP-FLV and RTSP streams (OpenCV's FFmpeg, as a detector reads a Reolink) move by the pan the camera
made. RTSP's own behaviour: Digest authentication, the sub stream, hostile clients."""

import csv
import math
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

import cv2
import numpy as np
import pytest
from harness import CAMERA_PASSWORD, NodeProcess, NodeProcesses
from scipy.optimize import minimize_scalar
from segame_common.qos import STATE_QOS
from segame_msgs.msg import PtzState
from test_ptz_driver_node import driver_params

HOME = math.radians(270.0)
MOUNT = (60.0, 40.0, 4.0)
FPS, WIDTH, HEIGHT, HFOV = 10.0, 640, 360, math.radians(87.0)
MAX_TURN = 0.15  # [rad] the largest turn between two frames pan_between finds
SEARCH = 0.012  # [rad] its fine search, either side of the grid's best


def open_stream(url: str) -> cv2.VideoCapture:
    """The stream opened by OpenCV's FFmpeg with the detector's short probe (0.5 s, 32 KiB: FFmpeg's default
    reads some 10 s of an FLV or RTSP stream before its first frame). The frames probed are kept (no
    `nobuffer`), so frame k read is the k-th frame the camera sent; the transport is FFmpeg's default (RTSP:
    UDP first, refused with 461, then TCP)."""
    os.environ["OPENCV_FFMPEG_CAPTURE_OPTIONS"] = "analyzeduration;500000|probesize;32768"
    return cv2.VideoCapture(url, cv2.CAP_FFMPEG)


def read_frames(url: str, count: int) -> list[np.ndarray]:
    cap = open_stream(url)
    assert cap.isOpened(), url
    frames = []
    while len(frames) < count:
        ok, frame = cap.read()
        assert ok, f"stream ended after {len(frames)} frames"
        frames.append(frame)
    cap.release()
    return frames


def pan_between(a: np.ndarray, b: np.ndarray) -> float:
    """How far the camera turned CCW from frame a to frame b [rad]: the yaw whose rotation homography
    K R K^-1 (pinhole, principal point at the pixel grid's middle) best maps a onto b in least squares, the
    border and what a does not show left out. Exact for a pure pan at any field position, where one
    image-wide shift is not. A grid over +-MAX_TURN at quarter size brackets the search (a loaded camera's
    frames come up to a second apart), then a bounded search at full size."""
    grey = [cv2.cvtColor(x, cv2.COLOR_BGR2GRAY).astype(np.float32) for x in (a, b)]

    def misfit_at(scale: float, around: float | None = None):
        """Misfit of a yaw at `scale`; with `around`, over the pixels a shows at every yaw within
        SEARCH of it (one mask), else over what a shows at that yaw."""
        ga, gb = (cv2.resize(g, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA) for g in grey)
        h, w = ga.shape
        focal = 0.5 * w / math.tan(0.5 * HFOV)
        k = np.array([[focal, 0.0, 0.5 * (w - 1)], [0.0, focal, 0.5 * (h - 1)], [0.0, 0.0, 1.0]])
        k_inv = np.linalg.inv(k)
        border = round(20 * scale)
        inner = (slice(border, h - border), slice(border, w - border))

        def homography(yaw: float) -> np.ndarray:
            c, s = math.cos(yaw), math.sin(yaw)
            return k @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]) @ k_inv  # camera: x right, y down

        def seen(yaw: float) -> np.ndarray:
            return cv2.warpPerspective(np.ones_like(ga), homography(yaw), (w, h), flags=cv2.INTER_NEAREST)[inner] > 0

        fixed = None if around is None else seen(around - SEARCH) & seen(around + SEARCH)

        def misfit(yaw: float) -> float:
            mask = seen(yaw) if fixed is None else fixed
            warped = cv2.warpPerspective(ga, homography(yaw), (w, h), flags=cv2.INTER_LINEAR)
            return float(np.mean((warped[inner][mask] - gb[inner][mask]) ** 2))

        return misfit

    coarse, grid = misfit_at(0.25), np.arange(-MAX_TURN, MAX_TURN + 1e-9, 0.01)
    best = float(grid[int(np.argmin([coarse(yaw) for yaw in grid]))])
    return float(minimize_scalar(misfit_at(1.0, best), bounds=(best - SEARCH, best + SEARCH), method="bounded",
                                 options={"xatol": 1e-7}).x)


def start_video_camera(processes, creds, repo, log=None):
    """A fake RLC-823A with video (HTTP-FLV and RTSP); its HTTP base URL and RTSP port."""
    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / "airfield.yaml"
    extra = ("--video-truth-log", str(log)) if log else ()
    proc = processes.start("segame_sim", "fake_reolink", "--credentials-file", str(creds), "--video-site", str(site),
                           "--video-mount", ",".join(map(str, MOUNT)), "--video-home-heading", str(HOME),
                           "--video-fps", str(FPS), "--video-size", f"{WIDTH}x{HEIGHT}", "--rtsp-port", "0", *extra)
    rtsp_port = int(proc.wait_for_output(r"rtsp on rtsp://127.0.0.1:(\d+)", timeout=20).group(1))
    url = proc.wait_for_output(r"listening on (\S+)", timeout=20).group(1)
    return url, rtsp_port


@dataclass(frozen=True)
class SweptCamera:
    url: str
    rtsp_port: int
    log: Path  # the camera's truth log: a row per frame sent, by stream (one per client) and index
    driver: NodeProcess
    on_sweep_at: float  # [s, monotonic] the driver has turned the camera onto its sweep by then


@pytest.fixture(scope="module")
def swept_camera(tmp_path_factory, repo):
    """One fake camera with video, swept by a real ptz_driver (80 +- 30 deg every 24 s), shared by this module's
    tests: each reads its own stream, told apart in the truth log by its stream id."""
    folder = tmp_path_factory.mktemp("swept_camera")
    creds = folder / "camera.yaml"
    creds.write_text(f"username: admin\npassword: '{CAMERA_PASSWORD}'\n")
    creds.chmod(0o600)
    processes = NodeProcesses(folder)
    try:
        log = folder / "truth.csv"
        url, rtsp_port = start_video_camera(processes, creds, repo, log)
        driver = processes.start("segame_ptz", "ptz_driver", params_file=driver_params(
            folder, url, creds, home_heading=HOME, schedule_source="parameters",
            **{"schedule.psi0": math.radians(80.0), "schedule.half_sweep": math.radians(30.0),
               "schedule.period": 24.0, "schedule.epoch": float(int(time.time()))}))
        driver.wait_for_output(r"link up", timeout=30)
        yield SweptCamera(url, rtsp_port, log, driver, time.monotonic() + 4.0)
    finally:
        processes.stop_all()


def truth_rows(log: Path) -> list[dict]:
    return list(csv.DictReader(log.open()))


def rtsp_url(port: int, password: str = CAMERA_PASSWORD, path: str = "/h264Preview_01_main") -> str:
    return f"rtsp://admin:{quote(password, safe='')}@127.0.0.1:{port}{path}"


@pytest.mark.parametrize("transport", ["flv", "rtsp"])
def test_streamed_frames_move_by_the_cameras_pan(swept_camera, ros, transport):
    cam = swept_camera
    states = ros.collect(PtzState, "/segame/ptz/cam1/state", STATE_QOS)
    assert ros.spin_until(lambda: bool(states) and states[-1].link_status == PtzState.LINK_UP, timeout=30)
    ros.spin_until(lambda: False, timeout=max(0.0, cam.on_sweep_at - time.monotonic()))
    stream = (f"{cam.url}/flv?port=1935&app=bcs&stream=channel0_main.bcs&user=admin&"
              f"password={quote(CAMERA_PASSWORD)}" if transport == "flv" else rtsp_url(cam.rtsp_port))
    before = {r["stream"] for r in truth_rows(cam.log)}
    frames = read_frames(stream, 40)
    ours = {r["stream"] for r in truth_rows(cam.log)} - before
    assert len(ours) == 1, ours  # the one client of this test
    rows = [r for r in truth_rows(cam.log) if r["stream"] in ours]
    assert len(rows) >= len(frames)
    focal = 0.5 * WIDTH / math.tan(0.5 * HFOV)  # [px]: an error in yaw [rad] times this is one at the centre
    errors, moved = [], 0.0
    for k in range(1, len(frames)):
        # the camera's own axis (degrees clockwise from home) to the map frame, here and not by the fake
        yaw_before, yaw_after = (HOME - math.radians(float(rows[i]["pan_deg"])) for i in (k - 1, k))
        moved += focal * abs(yaw_after - yaw_before)
        errors.append(focal * (pan_between(frames[k - 1], frames[k]) - (yaw_after - yaw_before)))
    errors = np.abs(errors)
    assert moved > 40.0, f"the camera hardly panned ({moved:.1f} px over the window)"
    assert np.max(errors) < 0.5, f"frame-to-frame pan off by up to {np.max(errors):.2f} px"
    assert cam.driver.running()


def test_rtsp_authenticates_serves_the_sub_stream_and_outlives_hostile_clients(swept_camera):
    port = swept_camera.rtsp_port
    assert not open_stream(rtsp_url(port, "wrong")).isOpened()  # Digest: 401
    assert not open_stream(rtsp_url(port, path="/h264Preview_09_main")).isOpened()  # 404
    hostile = []
    for payload in (b"GARBAGE\r\n\r\n", b"OPTIONS rtsp://x RTSP/1.0\r\nCSeq: 1\r\n" + b"X: " + b"y" * 9000, b""):
        conn = socket.create_connection(("127.0.0.1", port), timeout=5)
        conn.sendall(payload)  # garbage, a request head past the cap, and one that connects and stalls
        hostile.append(conn)
    sub = read_frames(rtsp_url(port, path="/h264Preview_01_sub"), 5)
    assert sub[0].shape == (HEIGHT // 2, WIDTH // 2, 3)
    assert len(read_frames(rtsp_url(port), 5)) == 5  # served beside them
    for conn in hostile:
        conn.close()


@pytest.mark.parametrize("transport", ["flv", "rtsp"])
def test_each_frame_is_stamped_with_its_capture_instant_from_the_stream(swept_camera, transport):
    """The detector's video source stamps each frame with the instant the camera drew it, read from the
    stream (RTP timestamps with RTCP sender reports; FLV timestamps after the start the stream states), not
    from when it arrived: every frame's stamp is one of the instants the camera's truth log gives, to the
    streams' resolution (FLV: 1 ms; RTP: 90 kHz), however late the frame arrives."""
    from segame_detector.video_source import VideoSource

    cam = swept_camera
    stream = (f"{cam.url}/flv?port=1935&app=bcs&stream=channel0_main.bcs&user=admin&"
              f"password={quote(CAMERA_PASSWORD)}" if transport == "flv" else rtsp_url(cam.rtsp_port))
    before = {r["stream"] for r in truth_rows(cam.log)}
    source = VideoSource(stream, time.time)
    source.start()
    frames, deadline = [], time.monotonic() + 30.0
    while len(frames) < 30 and time.monotonic() < deadline:
        frame = source.take()
        if frame is not None:
            frames.append(frame)
        time.sleep(0.01)
    source.stop()
    assert len(frames) >= 30, f"{len(frames)} frames in 30 s ({source.state}: {source.detail})"
    drawn = np.array([float(r["time_s"]) for r in truth_rows(cam.log) if r["stream"] not in before])  # ours
    tolerance = 0.0006 if transport == "flv" else 0.00002  # [s] half the FLV's ms; the RTP clock and rounding
    for frame in frames:
        assert frame.captured is not None
        assert np.min(np.abs(drawn - frame.captured)) < tolerance, (frame.captured, frame.received)
    delays = [f.received - f.captured for f in frames]
    assert min(delays) > 0.0  # drawn before it arrived: the stamps are the camera's, on its clock
