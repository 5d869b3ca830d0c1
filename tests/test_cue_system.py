"""Cue-to-track as processes: a ptz_driver with cue_mode on_confirm, against a fake RLC-823A, leaves its
sweep to hold a confirmed track published on /segame/tracks, goes back to its schedule when the track
is lost or the tracker gives it to another camera, and still stops the camera when it exits."""

from __future__ import annotations

import math
import threading
import time

import httpx
import numpy as np
import yaml
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from harness import start_fake_camera
from segame_common.qos import PLAN_QOS, STATE_QOS
from segame_common.time_conversions import time_from_seconds
from segame_msgs.msg import FusedTrack, FusedTrackArray, PanSchedule, PtzState, SensorMount, SensorMountArray
from std_msgs.msg import Header

# a 5 deg/s sweep over 70-110 deg: the camera (7.8 deg/s at its top level) meets it again within half a period
# from wherever the cue leaves it, so rejoining is judged against one period without waiting for most of one
PSI0, HALF, PERIOD = math.radians(90.0), math.radians(20.0), 16.0
HOME = math.radians(270.0)  # camera pan 0 looks along -y
MOUNT = (10.0, -5.0, 4.0)
DRONE_BEARING = math.radians(125.0)  # outside the sweep: only a cue points there
HOLD_S = 3.0  # [s] the cued camera must stay on the drone this long
DRONE = (MOUNT[0] + 20.0 * math.cos(DRONE_BEARING), MOUNT[1] + 20.0 * math.sin(DRONE_BEARING), 10.0)


def true_aim(url: str) -> float:
    """Where the fake camera really points, map frame [rad] (its own axis; camera degrees clockwise)."""
    return HOME - math.radians(httpx.get(f"{url}/__stats", timeout=2.0).json()["pan_deg"])


def off_by_deg(a: float, b: float) -> float:
    return abs(math.degrees((a - b + math.pi) % (2 * math.pi) - math.pi))


def tracks(track_id: int, camera: str = "cam1") -> FusedTrackArray:
    header = Header(stamp=time_from_seconds(time.time()), frame_id="map")
    track = FusedTrack(header=header, track_id=track_id, plan_id="plan-cue", kind=FusedTrack.KIND_FUSED,
                       confirmed=True, position=Point(x=DRONE[0], y=DRONE[1], z=DRONE[2]),
                       covariance=list(np.eye(6).ravel() * 0.01), cameras=["cam1"], cue_camera=camera)
    return FusedTrackArray(header=header, plan_id="plan-cue", tracks=[track])


def holds(aims: list[tuple[float, float]], seconds: float = HOLD_S) -> bool:
    """The camera's true aim (time, angle) stayed within 2 deg of the drone over the last `seconds`, read at
    least 5 times (the window is in time, not in reads: a loaded machine reads less often)."""
    if not aims or aims[-1][0] - aims[0][0] < seconds:
        return False
    recent = [a for t, a in aims if t >= aims[-1][0] - seconds]
    return len(recent) >= 5 and all(off_by_deg(a, DRONE_BEARING) < 2.0 for a in recent)


class TrackFeed:
    """Track `track_id` naming `camera` on /segame/tracks at 10 Hz from a thread of its own while inside `with`: the
    test's own waits (an HTTP read of the fake's axis, a spin) on a loaded machine must not read to the driver as a
    lost track."""

    def __init__(self, publisher, track_id: int = 5) -> None:
        self.publisher, self.track_id, self.camera = publisher, track_id, "cam1"
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _run(self) -> None:
        while not self._stop.wait(0.1):
            self.publisher.publish(tracks(self.track_id, self.camera))

    def __enter__(self) -> TrackFeed:
        self._stop.clear()
        self.publisher.publish(tracks(self.track_id, self.camera))
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *_) -> None:
        self._stop.set()
        self._thread.join()


def test_a_cued_driver_holds_the_track_then_rejoins_its_schedule_and_stops_on_exit(processes, ros, tmp_path, creds):
    url = start_fake_camera(processes, "fake_reolink", creds)  # the driver's nominal RLC-823A figures
    epoch = float(int(time.time()))
    plan = SensorMountArray(plan_id="plan-cue", mounts=[SensorMount(
        sensor_id="cam1", position=Point(x=MOUNT[0], y=MOUNT[1], z=MOUNT[2]),
        schedule=PanSchedule(psi0=PSI0, half_sweep=HALF, period=PERIOD, epoch=Time(sec=int(epoch))))])
    ros.node.create_publisher(SensorMountArray, "/segame/plan/mounts", PLAN_QOS).publish(plan)
    params = {"camera_id": "cam1", "address": url, "credentials_file": str(creds), "home_heading": HOME,
              "request_timeout": 2.0, "cue_mode": "on_confirm", "cue_max_time": 60.0, "cue_track_timeout": 1.0,
              "cue_rest_time": 1.0}
    path = tmp_path / "cam1.yaml"
    path.write_text(yaml.safe_dump({"ptz_driver": {"ros__parameters": params}}))
    driver = processes.start("segame_ptz", "ptz_driver", params_file=path)
    states = ros.collect(PtzState, "/segame/ptz/cam1/state", STATE_QOS)
    driver.wait_for_output(r"plan plan-cue: psi0", timeout=30)
    assert ros.spin_until(lambda: states and states[-1].measured_valid
                          and abs(math.degrees(states[-1].tracking_error)) < 3.0, timeout=40), "never on schedule"

    pub = ros.node.create_publisher(FusedTrackArray, "/segame/tracks", STATE_QOS)
    heard = TrackFeed(pub)
    aims, deadline = [], time.monotonic() + 40.0
    with heard:  # /segame/tracks at 10 Hz while the drone is there
        while time.monotonic() < deadline:
            ros.spin_until(lambda: False, timeout=0.1)
            aims.append((time.monotonic(), true_aim(url)))
            if holds(aims):
                break
    assert "cue on track 5" in driver.output
    assert holds(aims), \
        f"not holding the drone: {math.degrees(aims[-1][1]):.1f} deg, the drone at " \
        f"{math.degrees(DRONE_BEARING):.1f}:\n{driver.output}"

    # the track is lost (no more messages): the cue ends and the camera goes back onto psi(t)
    lost_at = time.monotonic()
    driver.wait_for_output(r"cue on track 5 ends after .* \(the track went unheard", timeout=10)
    back = ros.spin_until(lambda: states[-1].measured_valid and abs(math.degrees(states[-1].tracking_error)) < 1.0
                          and time.monotonic() - lost_at > 1.0, timeout=PERIOD + 5.0)
    assert back, f"not back on schedule within a period: error {math.degrees(states[-1].tracking_error):.1f} deg"
    aim = true_aim(url)
    stamp = time.time()
    planned = PSI0 + (2 * HALF / math.pi) * math.asin(math.sin(2 * math.pi * (stamp - epoch) / PERIOD))
    assert off_by_deg(aim, planned) < 3.0, "the driver says it is back, the camera disagrees"

    # the same track again is not cued a second time
    with heard:
        ros.spin_until(lambda: False, timeout=2.0)
    assert driver.output.count("cue on track 5 for at most") == 1

    # track 7, then named for another camera and at once for none (the tracker clearing a camera that stopped
    # seeing it) before the driver ticks: the cue ends all the same while the track is still heard. Both states go in
    # one message, read before the next tick as two messages between two ticks are (two messages alone leave it to
    # the scheduler whether a tick falls between them)
    handed = TrackFeed(pub, 7)
    with handed:
        driver.wait_for_output(r"cue on track 7 for at most", timeout=10)
        handed.camera = ""
        both = tracks(7, "cam2")
        both.tracks.append(tracks(7, "").tracks[0])
        pub.publish(both)
        driver.wait_for_output(r"cue on track 7 ends after .* \(the tracker gave the cue to cam2", timeout=5)

    assert driver.stop() == 0
    ros.spin_until(lambda: False, timeout=1.5)  # past the coast after Stop (1.09 s)
    first = true_aim(url)
    ros.spin_until(lambda: False, timeout=1.5)
    assert off_by_deg(true_aim(url), first) < 0.05, f"the camera still pans after the driver exited:\n{driver.output}"
