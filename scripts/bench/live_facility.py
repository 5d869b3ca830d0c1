"""The one-camera facility that the live scripts run as processes: a plan published from here, `sim`
serving its camera, and the nodes' parameter files (bench_detector_live.py, check_sim_clock.py).

Importing this module puts the run in a ROS domain of its own (101-200, apart from the tests' 1-100);
nodes start from ros2_ws/install through segame_testing.processes, exactly as the system tests start them.
"""

from __future__ import annotations

import hashlib
import math
import os
import random
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
os.environ["ROS_DOMAIN_ID"] = str(random.Random(os.getpid()).randint(101, 200))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from builtin_interfaces.msg import Time  # noqa: E402
from geometry_msgs.msg import Point  # noqa: E402
from segame_common.qos import PLAN_QOS  # noqa: E402
from segame_msgs.msg import AttackerPath, PanSchedule, SensorMount, SensorMountArray, SensorSpec  # noqa: E402
from segame_testing.processes import NodeProcess, NodeProcesses, RosTestNode  # noqa: E402,F401 - for the scripts

CAMERA = "ptzcam01"
MOUNT = (47.5, 52.0)  # [m] on the airfield's hangar_east south wall
HFOV = math.radians(87.0)  # [rad]
SITE = REPO / "ros2_ws/src/segame_planner/sites/airfield.yaml"
LEG = 8.0  # [s] per crossing of the drone, 7 m at 0.875 m/s


def stamp(t: float) -> Time:
    return Time(sec=int(t), nanosec=int((t % 1.0) * 1e9))


def seconds_of(t: Time) -> float:
    return t.sec + 1e-9 * t.nanosec


def publish_plan(ros: RosTestNode, launch: float, seconds: float) -> tuple:
    """The camera sweeps +-25 deg about south every 25 s from `launch` - 3 s; the drone crosses 5 m in front
    of it, back and forth, from `launch` [s, wall clock] for `seconds`. Keep the returned publishers alive."""
    site_hash = hashlib.sha256(SITE.read_bytes()).hexdigest()
    mounts = ros.node.create_publisher(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
    path = ros.node.create_publisher(AttackerPath, "/segame/plan/attacker_path", PLAN_QOS)
    schedule = PanSchedule(psi0=math.radians(-90.0), half_sweep=math.radians(25.0), period=25.0,
                           epoch=stamp(launch - 3.0))
    mount = SensorMount(sensor_id=CAMERA, building_id="hangar_east", position=Point(x=MOUNT[0], y=MOUNT[1]),
                        spec=SensorSpec(kind=SensorSpec.KIND_DIRECTIONAL, fov=0.5, range=35.0), schedule=schedule)
    mounts.publish(SensorMountArray(plan_id="live-plan", site_hash=site_hash, mounts=[mount]))
    legs = max(2, math.ceil(seconds / LEG))
    path.publish(AttackerPath(plan_id="live-plan", site_hash=site_hash, launch_time=stamp(launch),
                              waypoints=[Point(x=44.0 if k % 2 == 0 else 51.0, y=47.0, z=3.0) for k in range(legs + 1)],
                              times=[LEG * k for k in range(legs + 1)], max_speed=1.0))
    return mounts, path


def write_params(directory: Path, node: str, params: dict) -> Path:
    path = directory / f"{node}.yaml"
    path.write_text(yaml.safe_dump({node: {"ros__parameters": params}}))
    return path


def write_credentials(directory: Path) -> Path:
    """A 0600 credentials file with a password made for this run."""
    path = directory / "camera.yaml"
    password = "live-" + "".join(random.choice("abcdefghjkmnpqrstuvwxyz23456789") for _ in range(10))
    path.write_text(f"username: admin\npassword: '{password}'\n")
    path.chmod(0o600)
    return path


def start_sim(procs: NodeProcesses, directory: Path, creds: Path, **params) -> tuple[NodeProcess, str, float]:
    """`sim` on the airfield with the plan's path; returns it, its camera's HTTP URL and home heading [rad]
    once the camera serves (the plan must be published: the sim builds its cameras from it)."""
    sim = procs.start("segame_sim", "sim", params_file=write_params(directory, "sim", {
        "site_file": str(SITE), "credentials_file": str(creds), "path_source": "plan", "video_hfov": HFOV,
        **params}))
    found = sim.wait_for_output(rf"camera {CAMERA} on (http://127\.0\.0\.1:\d+) .* home_heading=(\S+)", timeout=30)
    return sim, found.group(1), float(found.group(2))


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process [s] (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return sum(int(v) for v in fields[11:13]) / os.sysconf("SC_CLK_TCK")
