"""`segame_facility DESCRIPTION [--log-dir D] [--ros-domain-id N]`: run a facility until SIGINT or SIGTERM."""

from __future__ import annotations

import argparse
import signal
import sys
import time

from segame_bringup.description import DescriptionError
from segame_bringup.supervisor import POLL_S, Facility


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="segame_facility", description=__doc__)
    parser.add_argument("description", help="facility description YAML (docs/bringup.md)")
    parser.add_argument("--log-dir", default="log/facility", help="one <node>.log per node here")
    parser.add_argument("--ros-domain-id", type=int, default=None, help="ROS_DOMAIN_ID of every node")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        facility = Facility.from_file(args.description, log_dir=args.log_dir, ros_domain_id=args.ros_domain_id)
    except DescriptionError as exc:
        print(f"segame_facility: {exc}", file=sys.stderr)
        return 2
    stopping = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stopping.append(signum))
    try:
        while not stopping:
            facility.poll()
            for line in facility.events():
                print(line, flush=True)
            time.sleep(POLL_S)
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the ordered stop short
        facility.stop()
        for line in facility.events():
            print(line, flush=True)
    return 1 if facility.dead() else 0


if __name__ == "__main__":
    sys.exit(main())
