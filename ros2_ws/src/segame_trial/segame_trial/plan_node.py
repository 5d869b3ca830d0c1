"""`trial_plan` node: one flight's plan (flights.FlightPlan, a JSON file the trial writes) published latched.

The mounts and pan schedules go out as the planner's own message builder makes them (segame_planner's
conversions: one way to build a plan message), on the planner's topics, so the sim, the drivers, the
detectors and the tracker take a trial's plan exactly as they take the planner's. A plan file or site that
cannot be used stops the node at start with one line (node_main: exit 2). Setting `plan_file` at runtime
publishes that file's plan (the trial's next flight in the same facility); one that cannot be used is refused
with one line and the last plan stays.
"""

from __future__ import annotations

from geometry_msgs.msg import Point
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from segame_common.node_main import run_node
from segame_common.parameters import read_only_text, settable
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
        from segame_planner.site import load_site

        site_file = self.declare_parameter("site_file", "", read_only_text("site YAML the plan is for")).value
        plan_file = self.declare_parameter("plan_file", "", settable(read_only_text(
            "the flight's plan JSON (docs/trial.md); set at runtime, the next flight's plan is published (a file "
            "that cannot be used is refused with one line, the last plan kept)"))).value
        self._frame_id = self.declare_parameter("frame_id", "map", read_only_text("frame of the plan (REP 105)")).value
        if not site_file or not plan_file:
            raise ValueError("site_file and plan_file: both must be given")
        self._site = load_site(site_file)
        self._mounts = self.create_publisher(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
        self._path = self.create_publisher(AttackerPath, "/segame/plan/attacker_path", PLAN_QOS)
        self._publish(self._checked_plan(plan_file))
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def _checked_plan(self, plan_file: str) -> FlightPlan:
        plan = read_flight_plan(plan_file)
        if len(plan.positions) != len(self._site.sensors):
            raise ValueError(f"{plan_file}.positions: {len(plan.positions)} positions for the site's "
                             f"{len(self._site.sensors)} sensors")
        return plan

    def _publish(self, plan: FlightPlan) -> None:
        import numpy as np
        from segame_planner.conversions import mounts_message

        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self._frame_id)
        self._mounts.publish(mounts_message(self._site, np.asarray(plan.positions), plan.epoch, header, plan.plan_id))
        self._path.publish(attacker_path(plan, self._site, header))
        self.get_logger().info(f"plan {plan.plan_id}: {len(plan.positions)} mounts, {len(plan.waypoints)} waypoints, "
                               f"launch {plan.launch_time:.3f}, epoch {plan.epoch:.3f}")

    def _on_set_parameters(self, params) -> SetParametersResult:
        """A new plan_file is read and checked before it is taken, and published."""
        for q in params:
            if q.name == "plan_file":
                try:
                    plan = self._checked_plan(str(q.value))
                except ValueError as exc:
                    self.get_logger().error(f"plan_file: {' '.join(str(exc).split())}; the last plan kept")
                    return SetParametersResult(successful=False, reason=" ".join(str(exc).split()))
                self._publish(plan)
        return SetParametersResult(successful=True)


def main(args=None) -> None:
    run_node(TrialPlanNode, threads=1, args=args)


if __name__ == "__main__":
    main()
