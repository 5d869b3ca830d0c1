#!/usr/bin/env python3
"""The simulated test facility, end to end, without launch: every part is its own process.

  scripts/demo_facility.py [--site airfield] [--seconds 30]

1. three fake Reolink cameras on 127.0.0.1 (fake_reolink, real HTTP API, kinematic pan axis);
2. the `planner` node solves the site and publishes the latched plan (mounts, schedules, path);
3. one `ptz_driver` per directional sensor of the site, taking its schedule from the plan;
4. this script listens on DDS and prints, per camera, link status and tracking error, and the plan;
5. the `recorder` writes every topic scoring needs to a ROS 2 MCAP bag (--record, default out/demo.mcap),
   from which the trial report is rendered (out/demo_report.html); `--viewer` also serves the run to
   the Foxglove app on ws://127.0.0.1:8765 (docs/viewer.md).
All processes are stopped at the end (Ctrl-C too). Credentials live in a temporary 0600 file.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
INSTALL = Path(os.environ.get("SEGAME_INSTALL", REPO / "ros2_ws" / "install"))


def exe(pkg: str, name: str) -> str:
    return str(INSTALL / pkg / "lib" / pkg / name)


class Procs:
    def __init__(self, logdir: Path) -> None:
        self.logdir, self.items = logdir, []

    def start(self, name: str, argv: list[str]) -> tuple[subprocess.Popen, Path]:
        log = self.logdir / f"{name}.log"
        p = subprocess.Popen(argv, stdout=open(log, "wb"), stderr=subprocess.STDOUT, start_new_session=True,
                             env=dict(os.environ, PYTHONUNBUFFERED="1"))
        self.items.append(p)
        return p, log

    def stop(self) -> None:
        for p in reversed(self.items):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        for p in self.items:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def wait_line(log: Path, pattern: str, timeout: float) -> re.Match:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = re.search(pattern, log.read_text(errors="replace")) if log.exists() else None
        if m:
            return m
        time.sleep(0.1)
    raise SystemExit(f"demo: {log.name} did not print {pattern!r} in {timeout} s; see {log}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--site", default="airfield")
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--record", default=str(REPO / "out" / "demo.mcap"), help="MCAP bag of the run ('': none)")
    ap.add_argument("--viewer", action="store_true", help="serve the run to Foxglove on ws://127.0.0.1:8765")
    args = ap.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(110, 200)))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from segame_common.qos import PLAN_QOS, STATE_QOS
    from segame_msgs.msg import PtzState, SolutionSummary
    from segame_planner.site import bundled_site, load_site

    site_path = bundled_site(args.site)
    site = load_site(site_path)
    cams = [s for s in site.sensors if s.directional]
    tmp = Path(tempfile.mkdtemp(prefix="segame-demo-"))
    creds = tmp / "cameras.yaml"
    creds.write_text("username: admin\npassword: " + os.urandom(9).hex() + "\n")
    creds.chmod(0o600)
    procs = Procs(tmp)
    try:
        if args.record:
            rec_params = tmp / "recorder.yaml"
            rec_params.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"output": args.record,
                                                                             "discovery_period": 0.2}}}))
            _, rec_log = procs.start("recorder", [exe("segame_viewer", "recorder"), "--ros-args", "--params-file",
                                                  str(rec_params)])
            wait_line(rec_log, r"recorder: writing", 60)
        if args.viewer:
            view_params = tmp / "viewer.yaml"
            view_params.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"site_file": str(site_path)}}}))
            _, view_log = procs.start("viewer", [exe("segame_viewer", "viewer"), "--ros-args", "--params-file",
                                                 str(view_params)])
            address = wait_line(view_log, r"serving (ws://\S+)", 60).group(1)
            print(f"demo: Foxglove app -> Open connection -> {address}")
        urls = {}
        for s in cams:
            _, log = procs.start(f"fake_{s.id}", [exe("segame_sim", "fake_reolink"), "--credentials-file",
                                                  str(creds), "--latency", "0.05"])
            urls[s.id] = wait_line(log, r"listening on (\S+)", 20).group(1)
        planner_params = tmp / "planner.yaml"
        planner_params.write_text(yaml.safe_dump({"planner": {"ros__parameters": {"site_file": str(site_path)}}}))
        _, planner_log = procs.start("planner", [exe("segame_planner", "planner"), "--ros-args", "--params-file",
                                                 str(planner_params)])
        for s in cams:
            # mount the camera so that the sweep centre is mid-range: pan 177.5 deg looks along psi0
            params = {"camera_id": s.id, "address": urls[s.id], "credentials_file": str(creds),
                      "home_heading": (s.psi0 + math.radians(177.5) + math.pi) % (2 * math.pi) - math.pi}
            path = tmp / f"{s.id}.yaml"
            path.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}))  # any node name
            procs.start(f"ptz_driver_{s.id}", [exe("segame_ptz", "ptz_driver"), "--ros-args", "-r",
                                               f"__node:=ptz_driver_{s.id}", "--params-file", str(path)])
        print(f"demo: {len(cams)} fake cameras, planner and {len(cams)} drivers started; logs in {tmp}")
        wait_line(planner_log, r"plan \S+:", 120)
        rclpy.init()
        node = rclpy.create_node("demo_monitor")
        states: dict[str, list] = {s.id: [] for s in cams}
        summaries: list = []
        for s in cams:
            node.create_subscription(PtzState, f"/segame/ptz/{s.id}/state", states[s.id].append, STATE_QOS)
        node.create_subscription(SolutionSummary, "/segame/plan/summary", summaries.append, PLAN_QOS)
        t0 = time.monotonic()
        next_print = t0 + 5.0
        while time.monotonic() - t0 < args.seconds:
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() >= next_print:
                next_print += 5.0
                line = []
                for s in cams:
                    m = states[s.id][-1] if states[s.id] else None
                    line.append(f"{s.id}: " + ("no state" if m is None else
                                f"link {['up', 'connecting', 'down', 'auth'][m.link_status]}, "
                                f"cmd {math.degrees(m.commanded_pan):7.1f} deg, "
                                f"err {math.degrees(m.tracking_error):5.2f} deg"))
                print(f"  t = {time.monotonic() - t0:4.0f} s  " + " | ".join(line), flush=True)
        if summaries:
            sm = summaries[-1]
            print(f"plan {sm.plan_id}: status {sm.status_text}, P_d {sm.detection_probability:.4f}, "
                  f"global attacker P_d {sm.global_attacker_detection_probability:.4f}")
        for s in cams:
            window = [m for m in states[s.id] if m.measured_valid][-200:]
            if window:
                e = np.degrees([m.tracking_error for m in window])
                print(f"{s.id}: {len(states[s.id])} states ({len(states[s.id]) / args.seconds:.1f} Hz), "
                      f"tracking error over the last {len(window)}: RMS {np.sqrt(np.mean(e ** 2)):.2f} deg, "
                      f"max {np.max(np.abs(e)):.2f} deg")
            else:
                print(f"{s.id}: no valid state received")
        node.destroy_node()
        rclpy.try_shutdown()
    except KeyboardInterrupt:
        pass
    finally:
        procs.stop()
    if args.record and Path(args.record).exists():
        report_on_bag(Path(args.record), site_path)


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


if __name__ == "__main__":
    sys.exit(main())
