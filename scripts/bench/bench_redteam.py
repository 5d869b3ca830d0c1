#!/usr/bin/env python3
"""How closely the red team flies the plan's attacker path on its clock: position RMS from the planned z(t)
and timing error against the epoch, per backend and speed, with packet loss on the link.

Each run starts the fake vehicle (segame_sim's fake_vehicle, or fake_crazyflie) as its own process on
127.0.0.1 with `--loss`, through segame_bringup's supervisor (its log in the run's folder, its stop ordered),
and flies it with the red team's ROS-free core (the vehicle client and
flight.RedteamFlight, as the node does, at 20 Hz): arm, take off, wait at z_0, launch on the clock. The
truth is the fake's own log of its true state (not the telemetry the client saw).
- position RMS: |x(t) - z(t - launch)| over the path, t from the launch to the end of the path;
- timing error: the shift tau (|tau| <= 2 s, 5 ms grid) that best aligns x(t) with z(t - launch - tau):
  how late (+) or early (-) the vehicle flies the plan's clock.
- late: how many seconds after the planned launch it launched (whole sweep periods when it reached z_0 too late).
Paths: the airfield plan's attacker path (`segame solve airfield`, solved once here) at its 2.5 m/s, and
the same path slowed to 1 m/s (its first `--slow-seconds`). A Crazyflie's full-state setpoint carries
positions in int16 millimetres (+-32.767 m from its origin), so it flies a `--cf-seconds` window of each;
its position controller's speed limit (posCtlPid.xyVelMax, 1 m/s) is raised to 1.5 x the path's speed
(a cflib parameter write).

    python scripts/bench/bench_redteam.py [--loss 0.05] [--backends px4,ardupilot,crazyflie] [--speeds 1.0,2.5]
        [--lead 15]
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from segame_bringup.description import NodeSpec, StopDeadlines
from segame_bringup.supervisor import Facility
from segame_redteam.flight import FOLLOWING, FlightConfig, RedteamFlight, common_period
from segame_redteam.frames import LocalFrame
from segame_redteam.path import FlightPath, path_from_waypoints

SITE_BOX = (0.0, 120.0, 0.0, 80.0)  # the airfield's map
ALTITUDE = 3.0
INSTALL = Path(__file__).resolve().parents[2] / "ros2_ws" / "install"
FAKE_START_S = 30.0  # [s] for a fake to print its port
FLYING_STATES = ("waiting_for_link", "ready", "preflight", "arming", "takeoff", "to_start", "waiting_for_launch",
                 FOLLOWING, "done", "land")


def airfield_plan(cache: Path) -> tuple[np.ndarray, np.ndarray, float]:
    """The airfield plan's attacker path (waypoints [m], times [s] after the epoch) and its directional
    cameras' common sweep period [s] (a vehicle late at z_0 waits whole periods, as the node's does), solved once."""
    if not cache.exists():
        subprocess.run([sys.executable, "-m", "segame_planner.cli", "solve", "airfield", "--out", str(cache)],
                       check=True, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
                       stdout=subprocess.DEVNULL)
    doc = json.loads(cache.read_text())
    period = common_period([s["period"] for s in doc["sensors"] if s["kind"] == "directional"])
    return np.array(doc["path"]["waypoints"], dtype=float), np.array(doc["path"]["times"], dtype=float), period


def window(path: FlightPath, seconds: float) -> FlightPath:
    """The path's first `seconds` (cut at the waypoint after it)."""
    keep = int(np.searchsorted(path.times, seconds, side="left")) + 1
    return FlightPath(path.times[:keep].copy(), path.points[:keep].copy())


def start_fake(facility: Facility, backend: str, loss: float, log: Path, seed: int) -> tuple[str, int]:
    """The fake as a node of `facility` (its name there) and the UDP port it listens on (from its log)."""
    name = f"fake_{backend}_{len(facility.nodes)}"
    args = ["--loss", str(loss), "--truth-log", str(log), "--seed", str(seed)]
    if backend == "crazyflie":
        spec = NodeSpec(name=name, package="segame_sim", executable="fake_crazyflie", args=args)
    else:
        spec = NodeSpec(name=name, package="segame_sim", executable="fake_vehicle", args=["--flavour", backend, *args])
    proc = facility.run(spec)
    deadline = time.monotonic() + FAKE_START_S
    while time.monotonic() < deadline:
        text = proc.log_path.read_text(errors="replace") if proc.log_path.exists() else ""
        match = re.search(r"listening on \S*127\.0\.0\.1:(\d+)", text)
        if match:
            return name, int(match.group(1))
        if proc.process is None or proc.process.poll() is not None:
            break
        time.sleep(0.05)
    facility.stop_node(name)
    raise RuntimeError(f"{backend} fake did not start (log {proc.log_path})")


def make_vehicle(backend: str, port: int, origin: tuple[float, float, float]):
    local = LocalFrame(origin)
    if backend == "crazyflie":
        from segame_redteam.crazyflie import CrazyflieVehicle

        return CrazyflieVehicle(f"udp://127.0.0.1:{port}", local)
    from segame_redteam.mavlink_vehicle import MavlinkVehicle

    return MavlinkVehicle(f"udpout:127.0.0.1:{port}", backend, local)


def truth_in_map(log: Path, backend: str, origin) -> tuple[np.ndarray, np.ndarray]:
    with open(log, newline="") as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time_s"]) for r in rows])
    if backend == "crazyflie":  # the Crazyflie's frame is ENU from its origin
        p = np.array([[float(r["x_m"]), float(r["y_m"]), float(r["z_m"])] for r in rows])
    else:  # NED from home
        p = np.array([[float(r["east_m"]), float(r["north_m"]), -float(r["down_m"])] for r in rows])
    return t, p + np.asarray(origin)


def errors(path: FlightPath, t: np.ndarray, p: np.ndarray, launch: float, tau: float) -> np.ndarray:
    """|x(t) - z(t - launch - tau)|: z piecewise linear between the waypoints, as the path defines it."""
    s = t - launch - tau
    ref = np.column_stack([np.interp(s, path.times, path.points[:, k]) for k in range(3)])
    return np.linalg.norm(p - ref, axis=1)


def fly(facility: Facility, backend: str, path: FlightPath, a: argparse.Namespace, workdir: Path, speed: float,
        sweep_period: float) -> dict:
    loss, seed, lead = a.loss, a.seed, a.lead
    mid = 0.5 * (path.points.min(axis=0) + path.points.max(axis=0))
    origin = (float(mid[0]), float(mid[1]), 0.0) if backend == "crazyflie" else (
        float(path.points[0][0]), float(path.points[0][1]), 0.0)
    log = workdir / f"truth-{backend}-{path.max_speed():.1f}-{seed}.csv"
    name, port = start_fake(facility, backend, loss, log, seed)
    vehicle = make_vehicle(backend, port, origin)
    if backend == "crazyflie":  # the firmware's 1 m/s, raised as a pilot would through cflib for the faster path
        vehicle.set_parameter("posCtlPid.xyVelMax", max(1.0, 1.5 * speed))
    config = FlightConfig(allow_arm=True, geofence=SITE_BOX, ceiling=30.0, end_action="land",
                          sweep_period=sweep_period)
    flight = RedteamFlight(vehicle, config)
    launch = time.time() + lead
    assert flight.set_path(path, launch) == ""
    try:
        next_tick = time.time()
        while time.time() < flight.launch + path.duration + 3.0:  # the launch a late vehicle moved on (flight.py)
            flight.tick(time.time())
            next_tick += 0.05
            time.sleep(max(0.0, next_tick - time.time()))
            if flight.state not in FLYING_STATES:
                raise RuntimeError(f"{backend}: flight ended in {flight.state}: {flight.reason}")
    finally:
        vehicle.close()
        facility.stop_node(name)
    t, p = truth_in_map(log, backend, origin)
    launch = flight.launch
    on_path = (t >= launch) & (t <= launch + path.duration)
    t, p = t[on_path], p[on_path]
    taus = np.arange(-2.0, 2.0001, 0.005)
    rms_by_tau = [math.sqrt(np.mean(errors(path, t, p, launch, tau) ** 2)) for tau in taus]
    e0 = errors(path, t, p, launch, 0.0)
    return {"rms": math.sqrt(np.mean(e0**2)), "max": float(e0.max()), "tau": float(taus[int(np.argmin(rms_by_tau))]),
            "samples": int(len(t)), "late_launch": flight.launch - flight.planned_launch}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--loss", type=float, default=0.05)
    ap.add_argument("--backends", default="px4,ardupilot,crazyflie")
    ap.add_argument("--speeds", default="1.0,2.5")
    ap.add_argument("--slow-seconds", type=float, default=60.0)
    ap.add_argument("--cf-seconds", type=float, default=24.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--lead", type=float, default=15.0,
                    help="[s] from the start to the planned launch: arming, take-off and the move to z_0 fit in it")
    a = ap.parse_args()
    workdir = Path(tempfile.mkdtemp(prefix="bench_redteam-"))
    waypoints, times, period = airfield_plan(Path(tempfile.gettempdir()) / "bench_redteam_airfield.json")
    plan = path_from_waypoints(times, np.column_stack([waypoints, np.zeros(len(times))]), ALTITUDE)
    print(f"airfield plan: {len(times)} waypoints over {plan.duration:.1f} s, top speed {plan.max_speed():.2f} m/s; "
          f"sweep period {period:.2f} s; loss {a.loss:.0%} each way; load {open('/proc/loadavg').read().split()[:3]}")
    print(f"{'backend':10} {'speed':>6} {'flown':>7} {'RMS [m]':>8} {'max [m]':>8} {'timing [s]':>10} "
          f"{'samples':>8} {'late [s]':>8}")
    facility = Facility.empty(workdir / "logs", INSTALL, StopDeadlines(sigint_s=3.0, sigterm_s=2.0, sigkill_s=2.0))
    with facility:
        for speed in (float(s) for s in a.speeds.split(",")):
            fly_speed(facility, a, plan, speed, workdir, period)
    print(f"load after: {open('/proc/loadavg').read().split()[:3]}; the fakes' truth logs in {workdir}")


def fly_speed(facility: Facility, a: argparse.Namespace, plan: FlightPath, speed: float, workdir: Path,
              sweep_period: float) -> None:
    scale = plan.max_speed() / speed
    path = FlightPath(plan.times * scale, plan.points) if scale > 1.0 else plan
    for backend in a.backends.split(","):
        flown = path
        if scale > 1.0:
            flown = window(flown, a.slow_seconds)
        if backend == "crazyflie":
            flown = window(flown, a.cf_seconds)
        r = fly(facility, backend, flown, a, workdir, speed, sweep_period)
        print(f"{backend:10} {speed:6.1f} {flown.duration:6.1f}s {r['rms']:8.3f} {r['max']:8.3f} "
              f"{r['tau']:+10.3f} {r['samples']:8d} {r['late_launch']:8.1f}", flush=True)


if __name__ == "__main__":
    main()
