"""The shipped simulated facility, the whole chain, through the supervisor: planner -> sim -> a ptz_driver and a
detector per camera, each its own process, from config/sim_facility.yaml, with one camera served (CPU) at
320x180, 10 fps. The test flies the drone (the sim's pose input, as the red team would) 2.5 m in front of it,
swinging about where the plan's schedule points it, and checks that sightings keep arriving with bearings on
the drone's true bearing (/segame/sim/truth, from the camera's mount in the sim's cameras file). The plan the
sim serves is the planner's: the same plan id, the mounts where the planner put them."""

from __future__ import annotations

import math
import os
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from harness import CAMERA_PASSWORD
from nav_msgs.msg import Odometry
from segame_bringup.cameras import read_cameras_file
from segame_bringup.supervisor import Facility
from segame_common.pan_schedule import pan_angle
from segame_common.qos import EVENT_QOS, PLAN_QOS, STATE_QOS
from segame_msgs.msg import CameraTruth, SensorMountArray, SightingArray

DESCRIPTION = "ros2_ws/src/segame_bringup/config/sim_facility.yaml"
CAMERA = "ptzcam01"  # of the airfield site the shipped facility plans; the sim serves this one only (CPU)
# small frames (a quarter of the shipped 640x360's render and decode: more frames when CPU is short); the
# detector's intrinsics scale with the width. A 9 cm drone 2.5 m out spans ~6 px at 320 px across 87 deg: the
# wide view (the shipped 30 deg holds a drone 1 m below the camera only from 6.6 m out, where it spans 8 px)
WIDE = math.radians(87.0)
LIGHT = {"video_width": 320, "video_height": 180, "video_fps": 10.0, "video_hfov": WIDE}
WIDE_INTRINSICS = "ros2_ws/src/segame_detector/config/intrinsics_sim_640x360.yaml"
OUT = 2.5  # [m] from the camera, 1 m below it
SWING = math.radians(12.0)  # [rad] the drone's bearing swings this far either side of the camera's pan ...
SWING_S = 8.0  # [s] ... once per this period
MATCH = math.radians(3.0)  # a sighting on the drone: within 3 deg of the true bearing at its capture stamp
WANTED = 8  # matched sightings (a confirmed track's first ones are enough: the bearing is checked on each)


def _seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def true_bearings(odometry: list, mount: tuple, stamps: np.ndarray) -> np.ndarray:
    """The bearing from `mount` to the drone at each stamp, its position interpolated in the sim's truth."""
    t = np.array([_seconds(m.header.stamp) for m in odometry])
    order = np.argsort(t)
    x = np.array([m.pose.pose.position.x for m in odometry])[order]
    y = np.array([m.pose.pose.position.y for m in odometry])[order]
    return np.arctan2(np.interp(stamps, t[order], y) - mount[1], np.interp(stamps, t[order], x) - mount[0])


def bearing_errors(arrays: list, camera: str, odometry: list, mount: tuple) -> np.ndarray:
    """Wrapped error [rad] of every sighting of `camera` taken while truth covers its stamp."""
    sightings = [s for a in arrays for s in a.sightings if s.camera_id == camera]
    if not sightings or len(odometry) < 2:
        return np.zeros(0)
    covered = (_seconds(odometry[0].header.stamp), _seconds(odometry[-1].header.stamp))
    sightings = [s for s in sightings if covered[0] <= _seconds(s.header.stamp) <= covered[1]]
    stamps = np.array([_seconds(s.header.stamp) for s in sightings])
    measured = np.array([s.bearing for s in sightings])
    return (measured - true_bearings(odometry, mount, stamps) + math.pi) % (2 * math.pi) - math.pi


def fly_in_view(ros, mount: tuple, schedule, truths: list):
    """Setpoints 10 Hz on the sim's pose input, OUT metres from the camera at a bearing that swings about where
    the camera points: its true pan in the newest CameraTruth (the plan's psi(t) until one came), so that a
    driver behind its schedule on a loaded machine does not lose the drone. The drone keeps moving against
    the background (one hovering on the line of sight of a rotating camera is still to its ego-motion)."""
    publisher = ros.node.create_publisher(PoseStamped, "/segame/redteam/pose", STATE_QOS)
    epoch = _seconds(schedule.epoch)

    def publish() -> None:
        t = time.time()
        pan = truths[-1].pan if truths else pan_angle(t - epoch, schedule.psi0, schedule.half_sweep, schedule.period)
        bearing = pan + SWING * math.sin(2 * math.pi * t / SWING_S)
        msg = PoseStamped()
        msg.header.frame_id = "map"
        msg.pose.position.x = mount[0] + OUT * math.cos(bearing)
        msg.pose.position.y = mount[1] + OUT * math.sin(bearing)
        msg.pose.position.z = mount[2] - 1.0
        msg.pose.orientation.w = 1.0
        publisher.publish(msg)

    return ros.node.create_timer(0.1, publish), publisher


def test_the_shipped_sim_facility_sees_the_drone_where_truth_has_it(ros, tmp_path, creds, repo):
    overrides = {"sim": {"credentials_file": str(creds), "path_source": "pose", "cameras": [CAMERA], **LIGHT},
                 "ptz_${camera}": {"credentials_file": str(creds)},
                 "detector_${camera}": {"credentials_file": str(creds), "intrinsics_file": WIDE_INTRINSICS}}
    plans = ros.collect(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
    odometry = ros.collect(Odometry, "/segame/sim/truth", STATE_QOS)
    sightings = ros.collect(SightingArray, "/segame/sightings", EVENT_QOS)
    log_dir = tmp_path / "facility"
    facility = Facility.from_file(repo / DESCRIPTION, log_dir, ros_domain_id=int(os.environ["ROS_DOMAIN_ID"]),
                                  overrides=overrides)
    with facility:
        assert ros.spin_until(facility.ready, timeout=240.0), facility.events()
        cameras = read_cameras_file(facility.cameras_file("sim"))
        assert ros.spin_until(lambda: bool(plans), timeout=10.0)
        plan = plans[-1]
        assert cameras.plan_id == plan.plan_id
        directional = {m.sensor_id: m for m in plan.mounts if m.spec.kind == m.spec.KIND_DIRECTIONAL}
        assert CAMERA in directional and list(cameras.cameras) == [CAMERA]
        assert set(facility.alive()) == {"planner", "sim", f"ptz_{CAMERA}", f"detector_{CAMERA}"}
        for cam, entry in cameras.cameras.items():  # the sim's camera stands where the planner put it
            assert math.dist(entry.mount[:2], (directional[cam].position.x, directional[cam].position.y)) < 1e-6
        camera = CAMERA
        mount = cameras.cameras[camera].mount
        truths = ros.collect(CameraTruth, f"/segame/sim/{camera}/truth", EVENT_QOS)
        keep = fly_in_view(ros, mount, directional[camera].schedule, truths)  # noqa: F841

        def matched() -> int:
            return int(np.sum(np.abs(bearing_errors(sightings, camera, odometry, mount)) < MATCH))

        arrived = ros.spin_until(lambda: matched() >= WANTED, timeout=120.0)
        in_view = [t.size for t in truths if t.status == CameraTruth.STATUS_IN_VIEW]
        statuses = np.bincount([t.status for t in truths], minlength=4).tolist()  # in view, occluded, out, none
        errors = bearing_errors(sightings, camera, odometry, mount)
        on_drone = errors[np.abs(errors) < MATCH]
        rms = math.degrees(float(np.sqrt(np.mean(on_drone ** 2)))) if on_drone.size else math.nan
        report = (f"{camera}: {len(in_view)} of {len(truths)} truth frames in view (median "
                  f"{np.median(in_view) if in_view else 0:.1f} px; statuses {statuses}), {errors.size} sightings, "
                  f"{on_drone.size} within {math.degrees(MATCH):g} deg, RMS {rms:.2f} deg; logs in {log_dir}")
        print(report)
        assert arrived, report
        assert rms < 1.5, report
        assert facility.dead() == {}, facility.dead()
    assert facility.alive() == []
    logs = "".join(p.read_text(errors="replace") for p in log_dir.glob("*.log"))
    assert CAMERA_PASSWORD not in logs, "the cameras' password in a log"
