"""The tracker as a process: two camera processes' sightings of one drone, one camera's arriving 0.1 s after
capture and the other's 0.8 s (an idle detector's latency and a loaded one's), become one fused track of both,
which ends when the sightings stop; a sighting of another plan, a non-finite one and one in another frame are
refused and counted."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point
from segame_common.qos import EVENT_QOS, PLAN_QOS, STATE_QOS
from segame_common.time_conversions import seconds_from_time, time_from_seconds
from segame_msgs.msg import FusedTrack, FusedTrackArray, SensorMount, SensorMountArray, Sighting, SightingArray
from std_msgs.msg import Header

PUBLISHER = Path(__file__).resolve().parent / "sighting_publisher.py"
PLAN = "plan-tracker-7"
CAMERAS = {"west": ((0.0, 0.0, 4.0), math.radians(45)), "east": ((30.0, 0.0, 4.0), math.radians(135))}
LATENCY = {"west": 0.1, "east": 0.8}  # [s] capture to publication
START, END, DURATION = np.array([5.0, 15.0, 8.0]), np.array([18.0, 17.0, 8.65]), 6.0  # 2.2 m/s
LOST_TIMEOUT = 2.0


def truth(t: float, t0: float) -> np.ndarray:
    return START + (END - START) * (t - t0) / DURATION


def start_publishers(tmp_path) -> list[tuple[subprocess.Popen, Path]]:
    """One sighting publisher per camera (a test fixture, not a node: started here, not by the supervisor),
    each waiting for the flight's start on its stdin once the tracker hears it."""
    publishers = []
    for seed, (name, (mount, heading)) in enumerate(CAMERAS.items()):
        argv = [sys.executable, str(PUBLISHER), "--camera", name, "--mount", ",".join(map(str, mount)),
                "--heading", str(heading), "--plan", PLAN, "--duration", str(DURATION),
                "--line", ":".join(",".join(map(str, p)) for p in (START, END)), "--seed", str(seed + 1),
                "--latency", str(LATENCY[name])]
        log = tmp_path / f"publisher-{name}.log"
        with log.open("w") as out:
            publishers.append((subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=out, stderr=subprocess.STDOUT,
                                                text=True), log))
    return publishers


def test_two_cameras_one_drone_one_fused_track_that_ends(processes, ros, tmp_path):
    params = tmp_path / "tracker.yaml"
    params.write_text(f"/**:\n  ros__parameters:\n    lost_timeout: {LOST_TIMEOUT}\n    confirm_updates: 10\n")
    tracker = processes.start("segame_tracker", "tracker", params_file=params)
    publishers = start_publishers(tmp_path)  # they start (Python, rclpy, numpy) beside the tracker
    try:
        tracker.wait_for_output("tracks on /segame/tracks", timeout=60)
        tracks: list[FusedTrackArray] = ros.collect(FusedTrackArray, "/segame/tracks", STATE_QOS)
        diagnostics: list[DiagnosticArray] = ros.collect(DiagnosticArray, "/diagnostics", 10)
        mounts = [SensorMount(sensor_id=name, position=Point(x=p[0], y=p[1], z=p[2]))
                  for name, (p, _) in CAMERAS.items()]
        plan_pub = ros.node.create_publisher(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
        plan_pub.publish(SensorMountArray(header=Header(frame_id="map"), plan_id=PLAN, mounts=mounts))
        ros.wait_for_node("tracker", timeout=30)
        assert ros.spin_until(lambda: any(m.plan_id == PLAN for m in tracks), timeout=30), "the plan never reached it"

        stray = ros.node.create_publisher(SightingArray, "/segame/sightings", EVENT_QOS)
        header = Header(stamp=time_from_seconds(time.time()), frame_id="map")
        stray.publish(SightingArray(header=header, sightings=[
            Sighting(header=header, camera_id="west", plan_id="another-plan", bearing=1.0, bearing_stddev=0.01,
                     elevation=0.1, elevation_stddev=0.01, track_id=99),
            Sighting(header=header, camera_id="west", plan_id=PLAN, bearing=math.nan, bearing_stddev=0.01,
                     elevation=0.1, elevation_stddev=0.01, track_id=98),
            Sighting(header=Header(stamp=header.stamp, frame_id="west_optical_frame"), camera_id="west", plan_id=PLAN,
                     bearing=1.0, bearing_stddev=0.01, elevation=0.1, elevation_stddev=0.01, track_id=97)]))

        for proc, log in publishers:
            ros.spin_until(lambda p=proc, f=log: "ready" in f.read_text() or p.poll() is not None, 60)
            assert "ready" in log.read_text() and proc.poll() is None, log.read_text()
        t0 = time.time() + 1.0  # the publishers draw their sightings, then wait for it
        for proc, _ in publishers:
            proc.stdin.write(f"{t0!r}\n")
            proc.stdin.close()
        ros.spin_until(lambda: time.time() > t0 + DURATION + LOST_TIMEOUT + 2.0, timeout=DURATION + 30.0)
    finally:
        for proc, _ in publishers:
            if not proc.stdin.closed:
                proc.stdin.close()  # a publisher still waiting for its start exits
            try:
                proc.wait(timeout=20.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    for _, log in publishers:
        assert "done" in log.read_text(), log.read_text()

    during = [m for m in tracks if t0 + 3.0 < seconds_from_time(m.header.stamp) < t0 + DURATION]
    assert during, "no track messages during the flight"
    ids = {t.track_id for m in tracks for t in m.tracks if t.kind == FusedTrack.KIND_FUSED}
    assert len(ids) == 1, f"one drone gave 3-D tracks {sorted(ids)}"
    # the late camera's first rays come before the tracker knows its latency, after the other camera's of the
    # same instants were filtered: a ray track of its own for a moment, merged into the first one's id
    others = {t.track_id: seconds_from_time(m.header.stamp) for m in tracks for t in m.tracks if t.track_id not in ids}
    assert all(stamp < t0 + 3.0 for stamp in others.values()), f"ray tracks beside the 3-D one: {others}"
    fused = [(m, t) for m in during for t in m.tracks if t.kind == FusedTrack.KIND_FUSED and t.confirmed]
    assert len(fused) > 0.8 * len(during), f"{len(fused)} of {len(during)} messages hold a confirmed 3-D track"
    # both cameras in (almost) every one: a publisher process stalled past lost_timeout on a loaded machine
    # drops out until its next sighting
    both = sum(sorted(t.cameras) == ["east", "west"] for _, t in fused)
    assert both >= 0.9 * len(fused), f"{both} of {len(fused)} confirmed tracks name both cameras"
    errors = []
    for m, t in fused:
        assert t.plan_id == PLAN
        stamp = seconds_from_time(m.header.stamp)
        errors.append(np.linalg.norm(np.array([t.position.x, t.position.y, t.position.z]) - truth(stamp, t0)))
        assert errors[-1] < 1.5, f"{errors[-1]:.2f} m off at {stamp - t0:.1f} s"
        cov = np.array(t.covariance).reshape(6, 6)
        assert np.all(np.linalg.eigvalsh(cov) > 0)
    # states are as of the slower camera's rays, 0.8 s back, and published predicted to now: 0.36-0.41 m RMS in
    # the core on these flights (0.17-0.21 m with both cameras 0.1 s behind)
    assert math.sqrt(np.mean(np.square(errors))) < 0.6

    (track_id,) = ids
    ended = [m for m in tracks if track_id in m.ended]
    assert len(ended) == 1, "the lost track must end exactly once"
    end_stamp = seconds_from_time(ended[0].header.stamp)
    assert t0 + DURATION - 1.0 < end_stamp < t0 + DURATION + LOST_TIMEOUT + 1.5
    assert all(not m.tracks for m in tracks if seconds_from_time(m.header.stamp) >= end_stamp)

    def counted(key: str) -> int:
        for d in reversed(diagnostics):
            for status in d.status:
                if status.name == "segame/tracker":
                    return int({kv.key: kv.value for kv in status.values}[key])
        return -1

    assert ros.spin_until(lambda: counted("other_plan") == 1 and counted("invalid") == 1
                          and counted("wrong_frame") == 1, timeout=5)
    # none should be: a publisher stalled past max_reorder_delay on a loaded machine loses those it held
    assert counted("late") <= 0.05 * counted("received"), f"{counted('late')} sightings lost as late"
    assert "refused (invalid): bearing: not finite" in tracker.output
    assert "refused (wrong_frame): header.frame_id: 'west_optical_frame'" in tracker.output
    assert tracker.running()
