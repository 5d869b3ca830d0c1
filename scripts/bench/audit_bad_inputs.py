#!/usr/bin/env python3
"""Issue 34's "bad input still unclean" list, each input fed to the installed executables as the issue describes
it; one row per case: what came back, and whether it is the one line naming the field (exit 2 for a CLI, the
node up and answering for a node).

  scripts/bench/audit_bad_inputs.py [--only NAME,NAME] [--log-dir DIR]

Independent of the suite's tests for these cases: its own inputs, its own judgement of the outputs.
"""

from __future__ import annotations

import argparse
import copy
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import yaml
from segame_testing.processes import NodeProcesses, RosTestNode, executable

REPO = Path(__file__).resolve().parents[2]
SITES = REPO / "ros2_ws" / "src" / "segame_planner" / "sites"
PASSWORD = "audit-pw-7f3"


def one_line(text: str, words: str) -> bool:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return len(lines) == 1 and words in lines[0] and "Traceback" not in text


def cli(args: list[str], timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run(args, capture_output=True, text=True, timeout=timeout)


def detect_inputs(folder: Path) -> tuple[Path, Path, Path]:
    """A 1 s clip, its pan log and intrinsics."""
    video, pan, cam = folder / "clip.mp4", folder / "pan.csv", folder / "cam.yaml"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 10, (160, 90))
    for k in range(10):
        writer.write(np.full((90, 160, 3), 100 + k, np.uint8))
    writer.release()
    pan.write_text("time_s,pan_rad\n" + "".join(f"{k / 10:.2f},0.1\n" for k in range(20)))
    cam.write_text("width: 160\nheight: 90\nhfov_by_zoom: [1.0]\n")
    return video, pan, cam


def case_detect(folder: Path) -> list[tuple[str, bool, str]]:
    video, pan, cam = detect_inputs(folder)
    sparse = folder / "big.csv"
    with sparse.open("wb") as f:
        f.truncate(300 * 1024 * 1024)
    far = folder / "far.yaml"
    far.write_text("width: 160\nheight: 90\nhfov_by_zoom: [1.0]\nprincipal_point: [1e300, 45]\n")
    segame = str(executable("segame_planner", "segame"))
    out = str(folder / "s.csv")
    rows = []
    for name, extra, words in (
            ("detect --pan-log /dev/zero", ["--pan-log", "/dev/zero", "--intrinsics", str(cam), "--out", out],
             "/dev/zero"),
            ("detect --pan-log 300 MB file", ["--pan-log", str(sparse), "--intrinsics", str(cam), "--out", out],
             "big.csv"),
            ("detect --out into a missing folder", ["--pan-log", str(pan), "--intrinsics", str(cam), "--out",
                                                    str(folder / "nowhere" / "s.csv")], "--out"),
            ("detect --video-start nan", ["--pan-log", str(pan), "--intrinsics", str(cam), "--out", out,
                                          "--video-start", "nan"], "--video-start"),
            ("detect principal_point 1e300", ["--pan-log", str(pan), "--intrinsics", str(far), "--out", out],
             "principal_point")):
        run = subprocess.run(["/usr/bin/time", "-f", "MAXRSS %M", segame, "detect", str(video), *extra],
                             capture_output=True, text=True, timeout=300)
        rss = next((int(x.split()[1]) for x in run.stderr.splitlines() if x.startswith("MAXRSS")), 0)
        err = "\n".join(x for x in run.stderr.splitlines() if not x.startswith(("MAXRSS", "Command exited")))
        ok = run.returncode == 2 and one_line(err, words) and rss < 400_000
        rows.append((name, ok, f"exit {run.returncode}, RSS {rss / 1024:.0f} MiB: {err.strip()[:150]}"))
    fifo = folder / "site-fifo.yaml"
    os.mkfifo(fifo)
    try:
        run = cli([segame, "solve", str(fifo)], timeout=30)
        rows.append(("segame solve FIFO", run.returncode == 2 and one_line(run.stderr, str(fifo)),
                     f"exit {run.returncode}: {run.stderr.strip()[:150]}"))
    except subprocess.TimeoutExpired:
        rows.append(("segame solve FIFO", False, "blocked 30 s"))
    return rows


def planner_params(folder: Path, site: str) -> Path:
    path = folder / "planner.yaml"
    path.write_text(yaml.safe_dump({"planner": {"ros__parameters": {"site_file": site, "solver": {"seed": 0}}}}))
    return path


def case_planner(folder: Path, procs: NodeProcesses, ros: RosTestNode) -> list[tuple[str, bool, str]]:
    from segame_common.qos import PLAN_QOS
    from segame_msgs.msg import AttackerPath, SensorMountArray
    from segame_msgs.srv import EvaluatePlacement, SolveSite

    rows = []
    fifo = folder / "planner-fifo.yaml"
    os.mkfifo(fifo)
    planner = procs.start("segame_planner", "planner", params_file=planner_params(folder, str(fifo)))
    try:
        line = planner.wait_for_output(r".*(FIFO|not a regular file).*", timeout=90).group(0)
        rows.append(("planner site_file FIFO", str(fifo) in line and planner.running(), line.strip()[:150]))
    except AssertionError:
        rows.append(("planner site_file FIFO", False, planner.output[-200:]))
    solve = ros.node.create_client(SolveSite, "/segame/planner/solve")
    evaluate = ros.node.create_client(EvaluatePlacement, "/segame/planner/evaluate")
    mounts = ros.collect(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
    paths = ros.collect(AttackerPath, "/segame/plan/attacker_path", PLAN_QOS)
    good = ros.call(solve, SolveSite.Request(site_file=str(SITES / "case_study.yaml")), timeout=300)
    ros.spin_until(lambda: bool(mounts) and bool(paths), timeout=10)
    if not (good.success and mounts and paths):
        return rows + [("planner solves case_study", False, good.message)]
    bad = copy.deepcopy(list(mounts[-1].mounts))
    bad[0].schedule.period = math.nan
    res = ros.call(evaluate, EvaluatePlacement.Request(mounts=bad, path=paths[-1]))
    rows.append(("/evaluate NaN period", not res.success and "period" in res.message,
                 f"success {res.success}, P_d {res.detection_probability:.4f}: {res.message[:120]}"))
    # valid but huge options, then a normal solve: the first must give way
    huge = solve.call_async(SolveSite.Request(site_file=str(SITES / "case_study.yaml"),
                                              options_yaml="{scan_points: 100000, rrt_iterations: 1000000, "
                                                           "initializer: stp_rrt, max_rounds: 100000}"))
    ros.spin_until(lambda: "solving site" in planner.output.split("plan ")[-1], timeout=10)
    time.sleep(3.0)
    t0 = time.monotonic()
    normal = solve.call_async(SolveSite.Request(site_file=str(SITES / "case_study.yaml")))
    done = ros.spin_until(lambda: huge.done() and normal.done(), timeout=240)
    wait = time.monotonic() - t0
    detail = (f"huge: {huge.result().message[:60]!r}; next: {normal.result().success} after {wait:.0f} s"
              if done else f"not answered in {wait:.0f} s")
    rows.append(("huge-options solve superseded", done and not huge.result().success and normal.result().success,
                 detail))
    planner.stop()  # its latched plan is for another site than the sim's: an ERROR of its own there
    return rows


def case_driver(folder: Path, procs: NodeProcesses, creds: Path) -> list[tuple[str, bool, str]]:
    """A FIFO as credentials_file; SIGINT while the driver's first login is in flight (every reply 1.5 s late)."""
    fifo = folder / "creds-fifo.yaml"
    os.mkfifo(fifo)
    rows = []
    params = folder / "drv-fifo.yaml"
    params.write_text(yaml.safe_dump({"ptz_driver": {"ros__parameters": {
        "camera_id": "audit", "address": "http://127.0.0.1:9", "credentials_file": str(fifo)}}}))
    driver = procs.start("segame_ptz", "ptz_driver", params_file=params, log_name="drv-fifo")
    try:
        driver.wait_for_output(r"not a regular file", timeout=90)
        code = driver.stop(timeout=10.0)
        rows.append(("driver credentials_file FIFO", code == 0, f"exit {code} at SIGINT"))
    except AssertionError:
        rows.append(("driver credentials_file FIFO", False, driver.output[-200:]))
    log = folder / "commands.log"
    camera = procs.start("segame_sim", "fake_reolink", "--credentials-file", str(creds), "--command-log", str(log),
                         "--max-sessions", "1000", "--login-burst", "1000", log_name="cam")
    url = camera.wait_for_output(r"listening on (\S+)", timeout=30).group(1)
    import httpx

    verdicts = []
    for k, pause in enumerate((0.2, 0.9, 1.6, 2.4, 3.2)):  # inside the login, the read, the first move
        httpx.post(f"{url}/__fault", json={"mode": "slow", "seconds": 0.0, "delay": 0.7})
        params = folder / f"drv-{k}.yaml"
        params.write_text(yaml.safe_dump({"ptz_driver": {"ros__parameters": {
            "camera_id": "audit", "address": url, "credentials_file": str(creds), "request_timeout": 2.0,
            "schedule_source": "parameters", "schedule.half_sweep": 0.7, "schedule.period": 20.0,
            "schedule.epoch": float(int(time.time()))}}}))
        started = time.time()
        driver = procs.start("segame_ptz", "ptz_driver", params_file=params, log_name=f"drv-{k}")
        driver.wait_for_output(r"camera audit: reolink at", timeout=90)
        time.sleep(pause)
        driver.signal("SIGINT")
        code = driver.wait(timeout=20.0)
        sent = [line.split()[1] for line in log.read_text().splitlines() if float(line.split()[0]) >= started] \
            if log.exists() else []
        verdicts.append((code, sent[-1] if sent else "none", len(sent)))
    ok = all(code == 0 and last in ("Stop", "none") for code, last, _ in verdicts)
    rows.append(("SIGINT during connect", ok, "; ".join(f"exit {c}, last {last} of {n}" for c, last, n in verdicts)))
    return rows


def case_sim(folder: Path, procs: NodeProcesses, ros: RosTestNode, creds: Path) -> list[tuple[str, bool, str]]:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from segame_common.qos import STATE_QOS

    rows = []
    spec = yaml.safe_load((SITES / "case_study.yaml").read_text())
    spec["buildings"][0]["vertices"] = [[20, 15], [35, 15], [27, 20], [35, 30], [20, 30]]
    notched = folder / "notched.yaml"
    notched.write_text(yaml.safe_dump(spec))

    def params(name: str, site: Path, **extra) -> Path:
        path = folder / f"{name}.yaml"
        path.write_text(yaml.safe_dump({"sim": {"ros__parameters": {"site_file": str(site),
                                                                    "credentials_file": str(creds), **extra}}}))
        return path

    sim = procs.start("segame_sim", "sim", params_file=params("sim-notched", notched), log_name="sim-notched")
    code = sim.wait(timeout=90)
    rows.append(("sim non-convex building", code == 2 and one_line(sim.output, "convex"),
                 f"exit {code}: {sim.output.strip()[:150]}"))
    ragged = folder / "ragged.csv"
    ragged.write_text("t_s,x_m,y_m\n0,5,5\n4,9\n8,12,12\n")
    site = SITES / "airfield.yaml"
    sim = procs.start("segame_sim", "sim", params_file=params("sim-ragged", site, path_source="csv",
                                                              path_csv=str(ragged)), log_name="sim-ragged")
    try:
        line = sim.wait_for_output(r".*ragged\.csv:3.*", timeout=90).group(0)
        rows.append(("sim ragged path row", sim.running() and "TypeError" not in sim.output, line.strip()[:150]))
    except AssertionError:
        rows.append(("sim ragged path row", False, sim.output[-200:]))
    sim.stop()
    diags = ros.collect(DiagnosticArray, "/diagnostics", 10)
    odom = ros.collect(Odometry, "/segame/sim/truth", STATE_QOS)
    pose = ros.node.create_publisher(PoseStamped, "/segame/redteam/pose", STATE_QOS)

    def send(x: float) -> None:
        msg = PoseStamped()
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, 25.0, 4.0
        pose.publish(msg)

    def at(x: float) -> bool:
        return bool(odom) and abs(odom[-1].pose.pose.position.x - x) < 0.3

    def level():
        found = [s.level for d in diags for s in d.status if s.name == "segame sim"]
        return found[-1] if found else None

    sim = procs.start("segame_sim", "sim", params_file=params("sim-pose", site, path_source="pose"),
                      log_name="sim-pose")
    reached = ros.spin_until(lambda: (send(30.0), at(30.0))[1], timeout=90)
    send(1e308)
    ros.spin_until(lambda: level() == DiagnosticStatus.ERROR, timeout=10)
    ros.spin_until(lambda: False, timeout=2.0)
    held = at(30.0)
    ok = reached and held and "Traceback" not in sim.output
    rows.append(("sim pose 1e308 m", ok, f"reached {reached}, held at x=30: {held}, "
                 f"x now {odom[-1].pose.pose.position.x if odom else float('nan'):.3g}"))
    error_seen = level() == DiagnosticStatus.ERROR
    moved = ros.spin_until(lambda: (send(34.0), at(34.0))[1], timeout=60)
    cleared = ros.spin_until(lambda: level() is not None and level() != DiagnosticStatus.ERROR, timeout=15)
    rows.append(("sim diagnostics ERROR clears", error_seen and moved and cleared,
                 f"ERROR seen {error_seen}, next good pose flown {moved}, cleared {cleared}"))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="", help="detect,planner,driver,sim")
    ap.add_argument("--log-dir", default="")
    args = ap.parse_args()
    chosen = set(filter(None, args.only.split(","))) or {"detect", "planner", "driver", "sim"}
    folder = Path(args.log_dir or tempfile.mkdtemp(prefix="audit34-"))
    folder.mkdir(parents=True, exist_ok=True)
    creds = folder / "camera-credentials.yaml"  # not detect_inputs' cam.yaml (the intrinsics it writes beside it)
    creds.write_text(f"username: admin\npassword: '{PASSWORD}'\n")
    creds.chmod(0o600)
    os.environ.setdefault("ROS_DOMAIN_ID", str(50 + os.getpid() % 50))
    procs = NodeProcesses(folder)
    ros = RosTestNode("audit34") if chosen - {"detect"} else None
    rows = []
    try:
        if "detect" in chosen:
            rows += case_detect(folder)
        if "planner" in chosen:
            rows += case_planner(folder, procs, ros)
        if "driver" in chosen:
            rows += case_driver(folder, procs, creds)
        if "sim" in chosen:
            rows += case_sim(folder, procs, ros, creds)
    finally:
        procs.stop_all()
        if ros:
            ros.close()
    print("| input | clean | what came back |\n|---|---|---|")
    for name, ok, detail in rows:
        print(f"| {name} | {'yes' if ok else 'NO'} | {detail.replace('|', '/')} |")
    print(f"\nlogs: {folder}")
    sys.exit(0 if all(ok for _, ok, _ in rows) else 1)


if __name__ == "__main__":
    main()
