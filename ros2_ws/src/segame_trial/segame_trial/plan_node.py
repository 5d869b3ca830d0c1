"""`trial_plan` node: one flight's plan (flights.FlightPlan, a JSON file the trial writes) published latched.

The mounts and pan schedules go out as the planner's own message builder makes them (segame_planner's
conversions: one way to build a plan message), on the planner's topics, so the sim, the drivers, the
detectors and the tracker take a trial's plan exactly as they take the planner's. A plan file or site that
cannot be used stops the node at start with one line (node_main: exit 2).
"""

from __future__ import annotations

from geometry_msgs.msg import Point
from rclpy.node import Node
from segame_common.node_main import run_node
from segame_common.parameters import read_only_text
from segame_common.qos import PLAN_QOS
from segame_common.time_conversions import time_from_seconds
from segame_msgs.msg import AttackerPath, SensorMountArray
from std_msgs.msg import Header

from .flights import FlightPlan, read_flight_plan


def attacker_path(plan: FlightPlan, site, header: Header) -> AttackerPath:
    return AttackerPath(header=header, plan_id=plan.plan_id, site_hash=site.site_hash,
                        launch_time=time_from_seconds(plan.launch_time),
                        waypoints=[Point(x=x, y=y, z=plan.altitude) for x, y in plan.waypoints],
                        times=list(plan.times), max_speed=site.mission.max_speed)


class TrialPlanNode(Node):
    def __init__(self) -> None:
        super().__init__("trial_plan")
        import numpy as np
        from segame_planner.conversions import mounts_message
        from segame_planner.site import load_site

        site_file = self.declare_parameter("site_file", "", read_only_text("site YAML the plan is for")).value
        plan_file = self.declare_parameter("plan_file", "",
                                           read_only_text("the flight's plan JSON (docs/trial.md)")).value
        frame_id = self.declare_parameter("frame_id", "map", read_only_text("frame of the plan (REP 105)")).value
        if not site_file or not plan_file:
            raise ValueError("site_file and plan_file: both must be given")
        site = load_site(site_file)
        plan = read_flight_plan(plan_file)
        if len(plan.positions) != len(site.sensors):
            raise ValueError(f"{plan_file}.positions: {len(plan.positions)} positions for the site's "
                             f"{len(site.sensors)} sensors")
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=frame_id)
        self._mounts = self.create_publisher(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
        self._path = self.create_publisher(AttackerPath, "/segame/plan/attacker_path", PLAN_QOS)
        self._mounts.publish(mounts_message(site, np.asarray(plan.positions), plan.epoch, header, plan.plan_id))
        self._path.publish(attacker_path(plan, site, header))
        self.get_logger().info(f"plan {plan.plan_id}: {len(plan.positions)} mounts, {len(plan.waypoints)} waypoints, "
                               f"launch {plan.launch_time:.3f}, epoch {plan.epoch:.3f}")


def main(args=None) -> None:
    run_node(TrialPlanNode, threads=1, args=args)


if __name__ == "__main__":
    main()
