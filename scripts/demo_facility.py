#!/usr/bin/env python3
"""The simulated facility, the whole chain, through the one supervisor (segame_bringup):

  scripts/demo_facility.py [--site case_study] [--cameras d4,...] [--seconds 0] [--lead 60]
                           [--description .../sim_facility.yaml] [--record out/demo.mcap] [--viewer]

planner -> sim (fake RLC-823A cameras, the drone flying the plan) -> a ptz_driver and a detector per camera,
each its own process, started from the shipped description, the planner and the sim on --site (the case study,
as `scripts/demo` solves; on the airfield's plan a camera that has the drone in view is 12 m or more from it,
where a 9 cm drone spans under 2 px at 640x360 and 30 deg, below the detector's smallest blob). This script
listens on DDS and prints, per camera: frames with the drone in view (the sim's CameraTruth), sightings, how
many match truth (the trial's gates) and their bearing error RMS; and how far the flown drone was from the
planner's path. The plan's
epoch (its sweeps' phase and the drone's launch) is set --lead seconds after the start, so that the drone
flies once the drivers and detectors are up; --seconds 0 watches until the plan's path ends. The recorder
(--record) and the Foxglove viewer (--viewer) join as two more nodes of the same facility. Ctrl-C stops
everything in reverse order. The cameras' login is a temporary 0600 file.

The figures are over the watched window (from every node ready, for --seconds), and the bag is re-scored over
the same window when the run ends (segame_trial.bag.score_cameras, the one scoring of both), printed beside the
live figures: exit 1 when they differ.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import secrets
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DESCRIPTION = REPO / "ros2_ws/src/segame_bringup/config/sim_facility.yaml"
PER_CAMERA = ("ptz_${camera}", "detector_${camera}")
TAIL = 1.5  # [s] listened to after the watched window: sightings of its last frames arrive after it


def credentials(directory: Path) -> Path:
    path = directory / "camera.yaml"
    path.write_text(f"username: admin\npassword: '{secrets.token_hex(9)}'\n")
    path.chmod(0o600)
    return path


def deeper(qos, depth: int = 1000):
    """`qos` with a queue `depth` deep."""
    from rclpy.qos import QoSProfile

    return QoSProfile(history=qos.history, depth=depth, reliability=qos.reliability, durability=qos.durability)


class Monitor:
    """What the chain publishes, collected by one rclpy node in this process."""

    def __init__(self) -> None:
        import rclpy
        from nav_msgs.msg import Odometry
        from segame_common.qos import EVENT_QOS, PLAN_QOS, STATE_QOS
        from segame_msgs.msg import AttackerPath, SightingArray

        rclpy.init()
        self.rclpy, self.node = rclpy, rclpy.create_node("demo_monitor")
        self.odometry, self.sightings, self.paths = [], [], []
        self.truth: dict[str, dict[float, int]] = {}  # camera -> frame stamp -> CameraTruth status
        # what is scored is kept whole however long this process is descheduled (the recorder keeps as deep a
        # queue): 20 s of the sim's 50 Hz truth, not the named profile's 0.2 s
        self.node.create_subscription(Odometry, "/segame/sim/truth", self.odometry.append, deeper(STATE_QOS))
        self.node.create_subscription(SightingArray, "/segame/sightings", self.sightings.append, deeper(EVENT_QOS))
        self.node.create_subscription(AttackerPath, "/segame/plan/attacker_path", self.paths.append, PLAN_QOS)

    def watch_camera(self, camera: str) -> None:
        from segame_common.qos import EVENT_QOS
        from segame_msgs.msg import CameraTruth

        if camera in self.truth:
            return
        frames = self.truth[camera] = {}
        self.node.create_subscription(CameraTruth, f"/segame/sim/{camera}/truth",
                                      lambda m: frames.__setitem__(_seconds(m.header.stamp), m.status), EVENT_QOS)

    def spin(self, seconds: float) -> None:
        self.rclpy.spin_once(self.node, timeout_sec=seconds)

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def _seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def path_deviation(monitor: Monitor) -> str:
    """How far the sim's drone was from the planner's attacker path at the same instants (after launch)."""
    if not monitor.paths or len(monitor.odometry) < 2:
        return "no plan path or no truth received"
    path = monitor.paths[-1]
    launch = _seconds(path.launch_time)
    times = launch + np.asarray(path.times, dtype=float)
    points = np.array([[p.x, p.y] for p in path.waypoints])
    flown = [(_seconds(m.header.stamp), m.pose.pose.position) for m in monitor.odometry]
    flown = [(t, p) for t, p in flown if times[0] <= t <= times[-1]]
    if not flown:
        return f"plan {path.plan_id}: the drone had not launched (launch at {launch:.1f})"
    t = np.array([f[0] for f in flown])
    xy = np.array([(f[1].x, f[1].y) for f in flown])

    def gaps(lag: float) -> np.ndarray:
        planned = np.stack([np.interp(t - lag, times, points[:, i]) for i in range(2)], axis=1)
        return np.hypot(*(planned - xy).T)

    lags = np.arange(-2.0, 2.001, 0.02)
    best = lags[int(np.argmin([np.median(gaps(lag)) for lag in lags]))]
    return (f"plan {path.plan_id}: drone vs the planner's path over {t[-1] - t[0]:.0f} s of flight: median "
            f"{np.median(gaps(0.0)):.2f} m, max {np.max(gaps(0.0)):.2f} m; it trails the path by {best:.2f} s "
            f"(then median {np.median(gaps(best)):.2f} m, max {np.max(gaps(best)):.2f} m)")


def watch_until_path_ends(monitor: Monitor) -> float:
    """Seconds from now to 2 s past the plan path's last waypoint (waiting up to 10 s for the path)."""
    deadline = time.monotonic() + 10.0
    while not monitor.paths and time.monotonic() < deadline:
        monitor.spin(0.05)
    if not monitor.paths:
        return 30.0
    path = monitor.paths[-1]
    launch = _seconds(path.launch_time)
    if launch < time.time():
        print(f"demo: the drone launched {time.time() - launch:.0f} s before every node was ready (raise --lead)")
    return max(5.0, launch + path.times[-1] + 2.0 - time.time())


def camera_scores(arrays: list, odometry: list, cameras, window: tuple[float, float]) -> dict | None:
    """Each camera's score over the watched window (segame_trial.bag.score_cameras: the one scoring of a live run
    and of its bag); None without truth around the window."""
    from segame_trial.bag import score_cameras

    mounts = {cam: tuple(entry.mount) for cam, entry in cameras.cameras.items()}
    try:
        return score_cameras(arrays, odometry, mounts, *window)
    except ValueError:
        return None


def camera_report(monitor: Monitor, cameras, window: tuple[float, float]) -> list[str]:
    from segame_msgs.msg import CameraTruth
    from segame_trial.scoring import DEFAULT_GATES

    scores = camera_scores(monitor.sightings, monitor.odometry, cameras, window)
    gates = f"{math.degrees(DEFAULT_GATES.bearing):g} deg, {DEFAULT_GATES.time:g} s"
    lines = []
    for cam in sorted(cameras.cameras):
        frames = [status for t, status in monitor.truth.get(cam, {}).items() if window[0] <= t <= window[1]]
        in_view = sum(status == CameraTruth.STATUS_IN_VIEW for status in frames)
        if scores is None:
            lines.append(f"{cam}: {in_view} of {len(frames)} frames in view, no truth received")
            continue
        score = scores[cam]
        rms = "-" if score.bearing_rms is None else f"{math.degrees(score.bearing_rms):.2f} deg"
        lines.append(f"{cam}: {in_view} of {len(frames)} frames in view (CameraTruth), {score.sightings} sightings, "
                     f"{score.matched} match truth ({gates}), bearing error RMS {rms}, "
                     f"{score.tracks} tracks ({score.false_tracks} false)")
    return lines


def rescore_bag(bag: Path, live: dict | None, cameras, window: tuple[float, float]) -> bool:
    """The bag scored as the live run was (same window, same mounts), printed beside the live scores; whether
    every figure is the same."""
    from segame_trial.bag import read_bag, scores_agree

    arrays, odometry = read_bag(bag)
    again = camera_scores(arrays, odometry, cameras, window)
    same = again is not None and all(scores_agree(live[cam], again[cam]) for cam in live)
    print(f"demo: {bag} re-scored over the watched window {window[0]:.2f}-{window[1]:.2f}: "
          f"{'the same as the live run' if same else 'DIFFERS from the live run'}")
    for cam in sorted(cameras.cameras):
        a, b = (None if s is None else s[cam] for s in (live, again))
        print(f"  {cam}: live {a}\n  {' ' * len(cam)}  bag  {b}")
    return same


def extra_nodes(facility, args, tmp: Path) -> None:
    """The recorder and the viewer, as more nodes of the same facility (the one supervisor)."""
    import yaml
    from segame_bringup.description import NodeSpec

    if args.record:
        params = tmp / "recorder.yaml"
        values = {"output": args.record, "discovery_period": 0.2}
        params.write_text(yaml.safe_dump({"/**": {"ros__parameters": values}}))
        facility.run(NodeSpec(name="recorder", package="segame_viewer", executable="recorder", params_file=str(params)))
    if args.viewer:
        params = tmp / "viewer.yaml"
        params.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"site_file": str(args.site)}}}))
        facility.run(NodeSpec(name="viewer", package="segame_viewer", executable="viewer", params_file=str(params)))
        print("demo: Foxglove app -> Open connection -> ws://127.0.0.1:8765 (see the viewer's log)")


def run(args: argparse.Namespace) -> int:
    from segame_bringup.cameras import read_cameras_file
    from segame_bringup.supervisor import Facility, FacilityError

    tmp = Path(tempfile.mkdtemp(prefix="segame-demo-"))
    log_dir = Path(args.log_dir or tmp / "logs")
    creds = str(credentials(tmp))
    overrides = {name: {"credentials_file": creds} for name in ("sim", *PER_CAMERA)}
    overrides["sim"]["site_file"] = str(args.site)
    if args.cameras:
        overrides["sim"]["cameras"] = args.cameras.split(",")
    overrides["planner"] = {"site_file": str(args.site), "schedule_epoch": float(int(time.time() + args.lead))}
    domain = int(os.environ.get("ROS_DOMAIN_ID") or random.randint(110, 200))
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    facility = Facility.from_file(args.description, log_dir, ros_domain_id=domain, overrides=overrides)
    monitor, live = Monitor(), None
    print(f"demo: facility {args.description}, ROS domain {domain}, logs in {log_dir}", flush=True)
    try:
        with facility:
            extra_nodes(facility, args, tmp)
            deadline = time.monotonic() + args.ready_timeout
            while not facility.ready():
                for line in facility.events():
                    print(f"  {line}", flush=True)
                monitor.spin(0.05)
                if time.monotonic() > deadline:
                    raise FacilityError(f"not ready after {args.ready_timeout:g} s")
            for line in facility.events():
                print(f"  {line}", flush=True)
            cameras = read_cameras_file(facility.cameras_file("sim"))
            for cam in cameras.cameras:
                monitor.watch_camera(cam)
            seconds = args.seconds or watch_until_path_ends(monitor)
            print(f"demo: {len(cameras.cameras)} cameras of plan {cameras.plan_id}: every node ready; "
                  f"watching for {seconds:.0f} s", flush=True)
            t0, window = time.monotonic(), (time.time(), time.time() + seconds)
            next_print = t0 + 10.0
            while time.monotonic() - t0 < seconds + TAIL:  # the tail: the detectors' last frames' sightings
                monitor.spin(0.05)
                facility.poll()
                for line in facility.events():
                    print(f"  {line}", flush=True)
                if time.monotonic() >= next_print:
                    next_print += 10.0
                    print(f"  t = {time.monotonic() - t0:3.0f} s: {len(monitor.sightings)} sighting messages, "
                          f"{len(monitor.odometry)} truth", flush=True)
            print(path_deviation(monitor))
            for line in camera_report(monitor, cameras, window):
                print(line)
            live = camera_scores(monitor.sightings, monitor.odometry, cameras, window)
    except FacilityError as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        pass
    finally:
        monitor.close()
        for line in facility.events():
            print(f"  {line}", flush=True)
    if args.record and Path(args.record).exists() and live is not None:
        report_on_bag(Path(args.record), args.site)
        return 0 if rescore_bag(Path(args.record), live, cameras, window) else 1
    return 0


def report_on_bag(bag: Path, site_path: Path) -> None:
    """What the bag holds, topic by topic, and the run's HTML report beside it."""
    from mcap.reader import make_reader
    from segame_viewer.report import main as report_main

    with bag.open("rb") as f:
        summary = make_reader(f).get_summary()
    counts = summary.statistics.channel_message_counts if summary and summary.statistics else {}
    for channel_id, channel in sorted(summary.channels.items() if summary else [], key=lambda c: c[1].topic):
        print(f"  bag {channel.topic}: {counts.get(channel_id, 0)} messages")
    report_main([str(bag), "--site", str(site_path), "--out", str(bag.with_name(bag.stem + "_report.html"))])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--site", default="case_study", help="a bundled site's name or a site file, planned and flown")
    ap.add_argument("--cameras", default="", help="serve only these cameras of the plan (comma-separated ids; CPU)")
    ap.add_argument("--description", default=str(DESCRIPTION), help="facility description (docs/bringup.md)")
    ap.add_argument("--seconds", type=float, default=0.0,
                    help="[s] watched once every node is ready; 0 = until the plan's path ends")
    ap.add_argument("--lead", type=float, default=60.0,
                    help="[s] the plan's epoch (the drone's launch) after the start: the bring-up's time")
    ap.add_argument("--ready-timeout", type=float, default=300.0, help="[s] for the planner's solve and the rest")
    ap.add_argument("--log-dir", default="", help="one <node>.log per node here (default: a temporary folder)")
    ap.add_argument("--record", default=str(REPO / "out" / "demo.mcap"), help="MCAP bag of the run ('': none)")
    ap.add_argument("--viewer", action="store_true", help="serve the run to Foxglove on ws://127.0.0.1:8765")
    args = ap.parse_args()
    from segame_planner.cli import resolve_site

    args.site = resolve_site(args.site).resolve()  # absolute: the nodes run in the description's workdir
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
