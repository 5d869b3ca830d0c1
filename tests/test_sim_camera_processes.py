"""`sim` with each camera in a process of its own: a camera's frames come from its process, not the node's; a
camera process killed costs one line and the other cameras stream on; and no camera process outlives the sim,
however it ends (the supervisor's stop, or killed outright)."""

import hashlib
import math
import os
import re
import signal
import threading
from pathlib import Path

import pytest
from geometry_msgs.msg import Point
from segame_common.qos import PLAN_QOS
from segame_msgs.msg import PanSchedule, SensorMount, SensorMountArray, SensorSpec
from segame_sim.camera_process import CAMERA_NICE
from segame_testing.processes import process_gone, wait_until
from test_sim_bad_input import FLV, SECRET, sim_params
from test_sim_video import open_stream

CAMERAS = {"ptzcam01": (47.5, 52.0), "ptzcam02": (30.0, 47.0)}
SERVING = r"camera {} on (http://127\.0\.0\.1:\d+) .* pid=(\d+)"


def publish_two_cameras(ros, site_hash: str):
    pub = ros.node.create_publisher(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
    mounts = [SensorMount(sensor_id=sid, building_id="", position=Point(x=x, y=y),
                          spec=SensorSpec(kind=SensorSpec.KIND_DIRECTIONAL, fov=0.5, range=35.0),
                          schedule=PanSchedule(psi0=math.radians(-90.0), half_sweep=math.radians(25.0), period=25.0))
              for sid, (x, y) in CAMERAS.items()]
    pub.publish(SensorMountArray(plan_id="two-cameras", site_hash=site_hash, mounts=mounts))
    return pub


def under(pid: int) -> list[int]:
    """Every process under `pid` (not itself)."""
    found = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        for child in (task / "children").read_text().split():
            found += [int(child), *under(int(child))]
    return found




@pytest.fixture
def sim(processes, ros, tmp_path, creds, repo):
    """The sim serving two cameras: (its process, {camera: (url, pid)})."""
    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / "airfield.yaml"
    node = processes.start("segame_sim", "sim", params_file=sim_params(tmp_path, site, creds, path_source="none"))
    keep = publish_two_cameras(ros, hashlib.sha256(site.read_bytes()).hexdigest())  # noqa: F841 - latched
    serving = {}
    for sid in CAMERAS:
        found = node.wait_for_output(SERVING.format(sid), timeout=60)
        serving[sid] = (found.group(1), int(found.group(2)))
    return node, serving


def test_each_camera_draws_in_its_own_process_and_one_killed_leaves_the_other_streaming(sim):
    node, serving = sim
    pids = [pid for _, pid in serving.values()]
    assert len(set(pids)) == len(pids) and node.popen.pid not in pids
    assert set(pids) <= set(under(node.popen.pid))  # the sim's, forked under it
    (_, doomed), (survivor_url, _) = serving["ptzcam01"], serving["ptzcam02"]
    frames, stop = [0], threading.Event()

    def watch() -> None:
        capture = open_stream(f"{survivor_url}{FLV}{SECRET}")
        while not stop.is_set() and capture.read()[0]:
            frames[0] += 1
        capture.release()

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        assert wait_until(lambda: frames[0] >= 3, timeout=60.0), "the survivor's stream never started"
        os.kill(doomed, signal.SIGKILL)
        node.wait_for_output(rf"camera ptzcam01: its process \(pid {doomed}\) ended; the sim's other cameras go on",
                             timeout=60)
        assert len(re.findall(r"camera ptzcam01: its process", node.output)) == 1
        after = frames[0]
        assert wait_until(lambda: frames[0] >= after + 5, timeout=60.0), "the other camera stopped streaming"
        assert node.running()
    finally:
        stop.set()
        watcher.join(30.0)


@pytest.mark.parametrize("ending", ["stop", "kill"])
def test_no_camera_process_outlives_the_sim(sim, ending):
    node, serving = sim
    left = under(node.popen.pid)  # its truth process, its camera spawner and the cameras
    assert {pid for _, pid in serving.values()} <= set(left) and len(left) >= 4
    if ending == "stop":
        assert node.stop() == 0  # the supervisor's stop (SIGINT first)
    else:
        os.kill(node.popen.pid, signal.SIGKILL)  # nothing told: the pipes close with the process
        node.wait(30.0)
    assert wait_until(lambda: all(process_gone(pid) for pid in left), timeout=60.0), \
        [pid for pid in left if not process_gone(pid)]


def niceness(pid: int) -> int:
    """The nice field of /proc/<pid>/stat (the 19th; the 17th after the command's closing parenthesis)."""
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[16])


def test_the_cameras_render_below_the_node_and_its_truth(sim):
    """Rendering is the sim's work that gives way: each camera process runs CAMERA_NICE below the node, and every
    other process of the sim (the Odometry truth, the spawner) at the node's own niceness."""
    node, serving = sim
    cameras = {pid for _, pid in serving.values()}
    others = set(under(node.popen.pid)) - cameras
    assert len(others) >= 2  # the truth process and the camera spawner
    own = niceness(node.popen.pid)
    assert {pid: niceness(pid) for pid in cameras} == {pid: min(19, own + CAMERA_NICE) for pid in cameras}
    assert {pid: niceness(pid) for pid in others} == dict.fromkeys(others, own)
