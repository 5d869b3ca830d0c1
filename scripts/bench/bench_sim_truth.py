"""The sim's Odometry truth rate and the frames each camera delivers, with the planner's own plan on the airfield
(3 cameras) and 2 HTTP-FLV clients on each camera, decoding as detectors would; prints the rate at the source
(from the stamps), the frames per second each camera's clients decoded, the CPU of the sim and every process
under it (truth, camera processes), and the load. Each client decodes in a process of its own, as a detector
does, so the subscriber that counts the Odometry does not share an interpreter with six decoders. `--load N`
runs N busy loops (`python -c 'while 1: pass'`) beside it, one per core for N = 2 here.

    python scripts/bench/bench_sim_truth.py --seconds 30 [--load 2] [--fps 10]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import re
import subprocess
import tempfile
import time
from pathlib import Path
from urllib.parse import quote

import live_facility as lf  # noqa: F401 - sets the ROS domain first
import numpy as np
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from segame_common.qos import PLAN_QOS, STATE_QOS
from segame_common.time_conversions import time_from_seconds
from segame_msgs.msg import AttackerPath, PanSchedule, SensorMount, SensorMountArray, SensorSpec

FLV = "/flv?port=1935&app=bcs&stream=channel0_main.bcs&user=admin&password="


def publish_solution(ros, solution: dict, site_hash: str, epoch: float) -> tuple:
    mounts = ros.node.create_publisher(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
    path = ros.node.create_publisher(AttackerPath, "/segame/plan/attacker_path", PLAN_QOS)
    msgs = [SensorMount(sensor_id=s["id"], building_id=s["building"],
                        position=Point(x=s["position"][0], y=s["position"][1]),
                        spec=SensorSpec(kind=SensorSpec.KIND_DIRECTIONAL, fov=s["fov"], range=s["range"]),
                        schedule=PanSchedule(psi0=s["psi0"], half_sweep=s["half_sweep"], period=s["period"],
                                             epoch=time_from_seconds(epoch)))
            for s in solution["sensors"] if s["kind"] == "directional"]
    mounts.publish(SensorMountArray(plan_id="bench", site_hash=site_hash, mounts=msgs))
    points = [Point(x=float(x), y=float(y), z=3.0) for x, y in solution["path"]["waypoints"]]
    path.publish(AttackerPath(plan_id="bench", site_hash=site_hash, launch_time=time_from_seconds(epoch),
                              waypoints=points, times=solution["path"]["times"],
                              max_speed=solution["mission"]["max_speed"]))
    return mounts, path, len(msgs)


def client(url: str, stop, decoded) -> None:
    """One stream decoded until `stop` (a multiprocessing Event); `decoded` (a shared int) counts frames."""
    import av

    try:
        with av.open(url, options={"fflags": "nobuffer"}, timeout=(10.0, 5.0)) as container:
            for _ in container.decode(container.streams.video[0]):
                with decoded.get_lock():
                    decoded.value += 1
                if stop.is_set():
                    return
    except (av.error.FFmpegError, OSError):  # the sim closed the stream at the end of the run
        return


def descendants(pid: int) -> list[int]:
    """`pid` and every process under it (the sim: its truth process, its camera spawner and cameras)."""
    try:
        children = [int(c) for task in Path(f"/proc/{pid}/task").iterdir()
                    for c in (task / "children").read_text().split()]
    except OSError:
        return []
    return [pid] + [d for c in children for d in descendants(c)]


def sim_cpu(pid: int) -> float:
    """CPU seconds of the sim and every process under it."""
    total = 0.0
    for p in descendants(pid):
        try:
            total += lf.cpu_seconds(p)
        except OSError:
            pass
    return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--clients", type=int, default=2, help="HTTP-FLV clients per camera")
    parser.add_argument("--fps", type=float, default=15.0, help="the cameras' video_fps")
    parser.add_argument("--load", type=int, default=0, help="busy loops run beside the sim")
    args = parser.parse_args()
    busy = [subprocess.Popen(["python", "-c", "while 1: pass"]) for _ in range(args.load)]
    try:
        measure(args)
    finally:
        for loop in busy:
            loop.kill()
            loop.wait()


def measure(args) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        out = tmp / "solution.json"
        subprocess.run(["segame", "solve", str(lf.SITE), "--out", str(out)], check=True, capture_output=True)
        solution = json.loads(out.read_text())
        ros, procs = lf.RosTestNode("bench_sim_truth"), lf.NodeProcesses(tmp)
        try:
            keep = publish_solution(ros, solution, lf.hashlib.sha256(lf.SITE.read_bytes()).hexdigest(),  # noqa: F841
                                    float(int(time.time())) + 2.0)
            creds = lf.write_credentials(tmp)
            password = re.search(r"password: '(.*)'", creds.read_text()).group(1)
            sim = procs.start("segame_sim", "sim", params_file=lf.write_params(tmp, "sim", {
                "site_file": str(lf.SITE), "credentials_file": str(creds), "video_width": 640, "video_height": 360,
                "video_fps": args.fps}))
            deadline = time.monotonic() + 60
            while len(re.findall(r"camera (\S+) on (http://127\.0\.0\.1:\d+)", sim.output)) < keep[2]:
                assert time.monotonic() < deadline and sim.running(), sim.output
                ros.spin_until(lambda: False, 0.2)
            urls = [u for _, u in re.findall(r"camera (\S+) on (http://127\.0\.0\.1:\d+)", sim.output)]
            spawn = multiprocessing.get_context("spawn")  # a fresh interpreter: no fork of this ROS process
            stop, counts = spawn.Event(), [spawn.Value("q", 0) for _ in range(len(urls) * args.clients)]
            streams = [f"{u}{FLV}{quote(password, safe='')}" for u in urls for _ in range(args.clients)]
            clients = [spawn.Process(target=client, args=(s, stop, counts[k]), daemon=True)
                       for k, s in enumerate(streams)]
            for c in clients:
                c.start()
            ros.spin_until(lambda: all(c.value > 0 for c in counts), 60.0)  # every client decoding
            odometry = ros.collect(Odometry, "/segame/sim/truth", STATE_QOS)
            cpu0, sent0 = sim_cpu(sim.popen.pid), [c.value for c in counts]
            ros.spin_until(lambda: False, args.seconds)
            cpu = sim_cpu(sim.popen.pid) - cpu0
            per_client = [c.value - s0 for c, s0 in zip(counts, sent0, strict=True)]
            sent = sum(per_client)
            stop.set()
            for c in clients:
                c.join(timeout=10.0)
                if c.is_alive():
                    c.terminate()
            stamps = np.array([lf.seconds_of(m.header.stamp) for m in odometry])
            gaps = np.diff(stamps)
            print(f"{len(urls)} cameras, {args.clients} FLV clients each, 640x360 at {args.fps:g} fps, "
                  f"{args.seconds:.0f} s, {args.load} busy loops beside; "
                  f"sim processes: {len(descendants(sim.popen.pid))}")
            print(f"Odometry at the source: {len(stamps) / (stamps[-1] - stamps[0]):.1f} Hz "
                  f"(median gap {1e3 * np.median(gaps):.1f} ms, p95 {1e3 * np.percentile(gaps, 95):.1f} ms, "
                  f"max {1e3 * gaps.max():.1f} ms)")
            print(f"frames decoded by the clients: {sent / args.seconds:.1f} /s in all "
                  f"({sent / args.seconds / max(1, len(counts)):.1f} per client); "
                  f"sim CPU {cpu / args.seconds:.2f} cores (with every process under it)")
            for k, url in enumerate(urls):
                rates = [n / args.seconds for n in per_client[k * args.clients:(k + 1) * args.clients]]
                print(f"  camera {k} ({url}): {' / '.join(f'{r:.1f}' for r in rates)} frames/s per client "
                      f"(of {args.fps:g})")
            print(f"load average: {Path('/proc/loadavg').read_text().strip()}")
            del keep
        finally:
            procs.stop_all()
            ros.close()


if __name__ == "__main__":
    main()
