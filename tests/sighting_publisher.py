"""A stand-in for one camera's detector in the tracker's system test: a process that publishes the
sightings a camera at a fixed heading makes of a drone flying a straight line (segame_tracker.synthetic:
the true angles plus noise of the stated sigmas), each at its capture time plus a latency, on
/segame/sightings, then exits.

    python sighting_publisher.py --camera west --mount 0,0,4 --heading 0.785 --plan plan-7 \
        --start 1766530000.0 --line 5,15,8:25,18,9 --duration 10 [--latency 0.1]

Without --start, it prints "ready" once a subscriber (the tracker) has matched its publisher, then reads
the flight's start [s, UTC] from one line of stdin: the test starts every process at once and sets the
start when all are ready, not a guessed lead ahead.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import rclpy
from segame_common.qos import EVENT_QOS
from segame_common.time_conversions import time_from_seconds
from segame_msgs.msg import Sighting, SightingArray
from segame_tracker.synthetic import SweepCamera, observe
from std_msgs.msg import Header

LATENCY = 0.1  # [s] capture to publication, as an idle detector's decode and judging take


def triple(text: str) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in text.split(","))
    return x, y, z


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--camera", required=True)
    ap.add_argument("--mount", type=triple, required=True)
    ap.add_argument("--heading", type=float, required=True)
    ap.add_argument("--plan", required=True)
    ap.add_argument("--start", type=float, default=None, help="UTC time of the flight's start [s] (default: stdin)")
    ap.add_argument("--line", required=True, help="x,y,z:x,y,z start and end of the flight [m]")
    ap.add_argument("--duration", type=float, required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--latency", type=float, default=LATENCY, help="[s] capture to publication")
    args = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node(f"sightings_{args.camera}")
    pub = node.create_publisher(SightingArray, "/segame/sightings", EVENT_QOS)
    start = args.start
    if start is None:
        while pub.get_subscription_count() == 0:
            time.sleep(0.02)
        print(f"{args.camera}: ready", flush=True)
        start = float(sys.stdin.readline())
    a, b = (np.array(triple(p)) for p in args.line.split(":"))
    times = np.arange(0.0, args.duration, 0.01)
    positions = a + np.outer(times / args.duration, b - a)
    cam = SweepCamera(args.camera, args.mount, args.heading, phase=0.02 * args.seed)
    seen = [o.sighting for o in observe([cam], times, positions, np.random.default_rng(args.seed), args.plan,
                                        t0=start)]
    print(f"{args.camera}: {len(seen)} sightings to publish", flush=True)
    k = 0
    while k < len(seen):
        now = time.time()
        while k < len(seen) and seen[k].t + args.latency <= now:
            s = seen[k]
            header = Header(stamp=time_from_seconds(s.t), frame_id="map")
            x, y, z = args.mount
            msg = Sighting(header=header, camera_id=s.camera_id, plan_id=s.plan_id, bearing=s.bearing,
                           bearing_stddev=s.bearing_sigma, elevation=s.elevation, elevation_stddev=s.elevation_sigma,
                           track_id=s.detector_track, score=0.9)
            msg.ray_origin.x, msg.ray_origin.y, msg.ray_origin.z = x, y, z
            pub.publish(SightingArray(header=header, sightings=[msg]))
            k += 1
        time.sleep(0.01 if k >= len(seen) else min(0.05, max(0.0, seen[k].t + args.latency - time.time())))
    print(f"{args.camera}: done", flush=True)
    time.sleep(0.5)  # let the last messages go out before the participant leaves
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
