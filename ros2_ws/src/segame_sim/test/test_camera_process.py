"""Each sim camera in a process of its own (camera_process.py), without ROS: the frames are drawn in the camera's
process, not the caller's, with the drone the caller's copy flies; a camera process killed leaves the others
serving; and none outlives its pipe."""

import math
import multiprocessing
import os
import signal
import time
import urllib.request

import numpy as np
import pytest
from segame_sim.camera_process import CameraOrder, start_camera_spawner
from segame_sim.plan_cameras import CameraSetup
from segame_sim.world.drone_copy import DroneCopy
from segame_sim.world.flight import FlightLimits, TimedPath
from segame_sim.world.objects import Prism
from segame_sim.world.site import World
from segame_testing.processes import process_gone, wait_until

WORLD = World((Prism(np.array([[10.0, -5.0], [14.0, -5.0], [14.0, 5.0], [10.0, 5.0]]), 8.0),), (-50, 50, -50, 50),
              {}, "0" * 64)
CREDENTIALS = ("admin", "pw")
MOUNTS = ((0.0, 0.0, 4.0), (0.0, 2.0, 4.0))




def snap(camera) -> bytes:
    url = f"{camera.url}/cgi-bin/api.cgi?cmd=Snap&channel=0&user={CREDENTIALS[0]}&password={CREDENTIALS[1]}"
    with urllib.request.urlopen(url, timeout=30) as reply:
        return reply.read()


@pytest.fixture
def cameras():
    """Two cameras looking east at a drone 6 m away, started with no drone; the caller's own copy of it."""
    spawner = start_camera_spawner()
    drone = DroneCopy(FlightLimits(max_speed=5.0))
    started = []
    try:
        for k, mount in enumerate(MOUNTS):
            setup = CameraSetup(f"cam{k}", mount, psi0=0.0, half_sweep=math.radians(10.0), width=160, height=90,
                                fps=10.0, seed=k)
            started.append(spawner.start(CameraOrder(setup, WORLD, CREDENTIALS, drone, None, (0, 0, 0))))
        truths = [[] for _ in started]
        for camera, received in zip(started, truths, strict=True):
            camera.wait_ready(60.0)
            camera.listen(lambda *truth, into=received: into.append(truth), lambda *image: None)
        yield spawner, drone, started, truths
    finally:
        for camera in started:
            camera.stop()
        for camera in started:
            camera.join(5.0)
        spawner.close()


def test_frames_are_drawn_in_the_cameras_process_with_the_callers_drone(cameras):
    _, drone, started, truths = cameras
    assert all(camera.pid != os.getpid() and not process_gone(camera.pid) for camera in started)
    now = time.time()
    path = TimedPath(np.array([now - 1.0, now + 60.0]), np.array([[6.0, -1.0, 4.0], [6.0, 1.0, 4.0]]))
    at = time.time()
    drone.tell(path, at)  # the caller's copy, and each camera's told the same
    for camera in started:
        camera.tell(path, at)
    for camera, received in zip(started, truths, strict=True):
        snap(camera)
        assert wait_until(lambda received=received: any(t[4] is not None for t in received), timeout=30.0)
        stream, frame, t, yaw, truth = next(t for t in received if t[4] is not None)
        p = drone.drone_at(t).position
        mount = np.array(camera.setup.mount)
        assert truth.status == "in_view"
        assert abs(truth.range - np.linalg.norm(p - mount)) < 0.02, (truth.range, p)


def test_a_killed_camera_process_ends_alone_and_the_others_serve_on(cameras):
    _, _, (killed, survivor), _ = cameras
    os.kill(killed.pid, signal.SIGKILL)
    assert killed.ended.wait(30.0)  # its pipe closed: what the node reports
    assert snap(survivor)[:2] == b"\xff\xd8"  # a JPEG, drawn by the process still serving
    assert not survivor.ended.is_set()


def _node(pids) -> None:
    """A stand-in for the sim node: its spawner and two cameras, their pids to `pids`; then it waits to be killed."""
    spawner = start_camera_spawner()
    for k, mount in enumerate(MOUNTS):
        setup = CameraSetup(f"cam{k}", mount, psi0=0.0, half_sweep=math.radians(10.0), width=160, height=90, fps=10.0)
        camera = spawner.start(CameraOrder(setup, WORLD, CREDENTIALS, DroneCopy(FlightLimits()), None, (0, 0, 0)))
        camera.wait_ready(60.0)
        pids.put(camera.pid)
    pids.put(spawner.process.pid)
    time.sleep(600.0)


def test_no_camera_process_outlives_the_node_that_started_it():
    fork = multiprocessing.get_context("fork")
    pids = fork.Queue()
    node = fork.Process(target=_node, args=(pids,))
    node.start()
    try:
        started = [pids.get(timeout=120.0) for _ in range(len(MOUNTS) + 1)]
        assert not any(process_gone(pid) for pid in started)
    finally:
        os.kill(node.pid, signal.SIGKILL)  # its ends of the pipes closed by the kernel, nothing told
        node.join(10.0)
    assert wait_until(lambda: all(process_gone(pid) for pid in started), timeout=30.0), \
        [pid for pid in started if not process_gone(pid)]
