"""`redteam` node: fly the plan's attacker path (or a0, or a CSV) on the sweep clock with a MAVLink vehicle or a
Crazyflie, and publish the vehicle's own telemetry as truth.

Subscribes /segame/plan/attacker_path and /segame/plan/mounts (the sweep periods, for a late launch),
publishes /segame/redteam/truth (nav_msgs/Odometry, map frame, every telemetry sample) and
/segame/redteam/pose (the setpoint, geometry_msgs/PoseStamped), offers /segame/redteam/abort
(segame_msgs/srv/RedteamAbort: hold | land | return), and reports every state change on /diagnostics
and in the log. The flight itself is flight.RedteamFlight; the links are mavlink_vehicle and crazyflie.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from segame_common.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher, diagnostic_status
from segame_common.node_main import run_node
from segame_common.parameters import read_only_float as _float
from segame_common.parameters import read_only_int
from segame_common.parameters import read_only_text as text
from segame_common.qos import PLAN_QOS, STATE_QOS
from segame_common.time_conversions import seconds_from_time, time_from_seconds
from segame_msgs.msg import AttackerPath, SensorMountArray, SensorSpec
from segame_msgs.srv import RedteamAbort
from std_msgs.msg import Header

from .flight import (
    FAILED,
    HOLDING,
    LANDING,
    LINK_LOST_HOLD,
    LINK_LOST_LAND,
    RETURNING,
    FlightConfig,
    RedteamFlight,
    common_period,
)
from .frames import LocalFrame
from .mavlink_vehicle import ARDUPILOT, PX4, MavlinkVehicle, MissionError, MissionItem, mav
from .path import FlightPath, path_from_waypoints, read_path_csv, straight_path
from .site import load_redteam_site
from .truth_log import TruthLog
from .vehicle import TruthSample

PATH_SOURCES = ("plan", "straight", "csv")
VEHICLES = ("mavlink", "crazyflie")
ALARM_STATES = (HOLDING, LANDING, RETURNING, LINK_LOST_HOLD, LINK_LOST_LAND, FAILED)
DEFAULTS = FlightConfig()


def odometry(sample: TruthSample, frame_id: str, child_frame_id: str) -> Odometry:
    msg = Odometry(header=Header(stamp=time_from_seconds(sample.t), frame_id=frame_id), child_frame_id=child_frame_id)
    pose, twist = msg.pose.pose, msg.twist.twist
    pose.position.x, pose.position.y, pose.position.z = (float(x) for x in sample.position)
    q = sample.orientation
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = (float(x) for x in q)
    twist.linear.x, twist.linear.y, twist.linear.z = (float(x) for x in sample.velocity)
    return msg


def mission_items(path: FlightPath, home: tuple[float, float, float], first_is_home: bool) -> list[MissionItem]:
    """The preview mission: (home,) take-off at z_0's height, then every waypoint."""
    items = [MissionItem(mav.MAV_CMD_NAV_WAYPOINT, home)] if first_is_home else []
    z0 = path.points[0]
    items.append(MissionItem(mav.MAV_CMD_NAV_TAKEOFF, (home[0], home[1], float(z0[2]))))
    items += [MissionItem(mav.MAV_CMD_NAV_WAYPOINT, tuple(map(float, p))) for p in path.points]
    return items


class RedteamNode(Node):
    def __init__(self) -> None:
        super().__init__("redteam")
        self._declare()
        p = lambda name: self.get_parameter(name).value  # noqa: E731
        for name, allowed in (("path_source", PATH_SOURCES), ("vehicle", VEHICLES), ("flavour", (PX4, ARDUPILOT)),
                              ("end_action", ("hold", "land"))):
            if p(name) not in allowed:
                raise ValueError(f"{name}: {p(name)!r} is not one of {', '.join(allowed)}")
        origin = tuple(float(x) for x in p("vehicle_origin"))
        if len(origin) != 3 or not all(math.isfinite(x) for x in origin):
            raise ValueError(f"vehicle_origin: needs 3 finite numbers [m], got {list(origin)}")
        self.site = load_redteam_site(p("site_file"))
        self.frame_id, self.child_frame_id = p("frame_id"), p("child_frame_id")
        self.altitude = p("altitude")
        self._lock = threading.Lock()
        self.problems: list[str] = []
        self.history: list[str] = []
        self.plan_id = ""
        self.mission_status = "not uploaded"
        self.uploads_mission = p("upload_mission") and p("vehicle") == "mavlink"  # a Crazyflie has no missions
        self._truth_pub = self.create_publisher(Odometry, p("truth_topic"), STATE_QOS)
        self._pose_pub = self.create_publisher(PoseStamped, p("pose_topic"), STATE_QOS)
        self._diagnostics = DiagnosticsPublisher(self)
        self._log = TruthLog(p("truth_log")) if p("truth_log") else None
        self.local = LocalFrame(origin)
        self.vehicle = self._make_vehicle()
        config = FlightConfig(allow_arm=p("allow_arm"), geofence=self.site.box, geofence_margin=p("geofence_margin"),
                              ceiling=p("ceiling"), link_timeout=p("link_timeout"),
                              link_land_after=p("link_land_after"), low_battery_pct=p("low_battery_pct"),
                              end_action=p("end_action"), sweep_period=p("sweep_period"),
                              launch_lead=p("launch_lead"))
        self.flight = RedteamFlight(self.vehicle, config, on_state=self._on_state, on_setpoint=self._on_setpoint)
        self._upload_thread: threading.Thread | None = None
        self.create_service(RedteamAbort, "/segame/redteam/abort", self._on_abort)
        if p("path_source") == "plan":
            self.create_subscription(AttackerPath, "/segame/plan/attacker_path", self._on_plan_path, PLAN_QOS)
            self.create_subscription(SensorMountArray, "/segame/plan/mounts", self._on_mounts, PLAN_QOS)
        else:
            self._take_path(self._initial_path(p("path_source")), time.time() + p("launch_delay"), "parameters")
        self.create_timer(1.0 / p("setpoint_rate"), self._tick)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"redteam: {p('vehicle')} {p('flavour') if p('vehicle') == 'mavlink' else ''} at "
                               f"{p('url')}, path from {p('path_source')}, allow_arm={p('allow_arm')}")

    def _declare(self) -> None:
        d = DEFAULTS
        self.declare_parameter("site_file", "", text("site YAML (the planner's): geofence, a0, geodetic origin"))
        self.declare_parameter("vehicle", "mavlink", text("mavlink | crazyflie"))
        self.declare_parameter("url", "udpout:127.0.0.1:14540", text("pymavlink connection string, or the "
                                                                      "Crazyflie's udp://host:port"))
        self.declare_parameter("flavour", PX4, text("px4 | ardupilot (mode numbers, take-off, mission item 0)"))
        self.declare_parameter("gcs_system_id", 255, read_only_int(
            "MAVLink system id this ground station sends as (another GCS on the link needs its own)", 1, 255))
        self.declare_parameter("gcs_component_id", mav.MAV_COMP_ID_MISSIONPLANNER, read_only_int(
            "MAVLink component id this ground station sends as", 1, 255))
        self.declare_parameter("path_source", "plan", text("plan | straight | csv"))
        self.declare_parameter("path_csv", "", text("CSV t_s, x_m, y_m[, z_m] (t after launch)"))
        self.declare_parameter("launch_delay", 20.0, _float("straight/csv: launch after start [s]", 0.0, 3600.0))
        self.declare_parameter("altitude", 3.0, _float("flight height where the path has none [m]", 0.3, 120.0))
        self.declare_parameter("vehicle_origin", [0.0, 0.0, 0.0], ParameterDescriptor(
            description="map position [m] of the vehicle's local NED origin (where it was armed)", read_only=True))
        self.declare_parameter("allow_arm", False, text("the range officer's switch: nothing arms without it"))
        self.declare_parameter("geofence_margin", d.geofence_margin, _float("[m] around the site's map box", 0.0, 1e3))
        self.declare_parameter("ceiling", d.ceiling, _float("highest map height allowed [m]", 1.0, 1e3))
        self.declare_parameter("link_timeout", d.link_timeout, _float("vehicle silent this long: hold [s]", 0.3, 60.0))
        self.declare_parameter("link_land_after", d.link_land_after, _float("link lost this long: land [s]",
                                                                            0.5, 600.0))
        self.declare_parameter("low_battery_pct", d.low_battery_pct, _float("land below [%]", 0.0, 90.0))
        self.declare_parameter("end_action", d.end_action, text("at the path's end: hold | land"))
        self.declare_parameter("sweep_period", 0.0, _float("late launch waits k periods [s]; 0: from the plan",
                                                           0.0, 3600.0))
        self.declare_parameter("launch_lead", d.launch_lead, _float("at z_0 this long before the launch [s]",
                                                                    0.0, 60.0))
        self.declare_parameter("setpoint_rate", 20.0, _float("setpoints per second [Hz]", 10.0, 50.0))
        self.declare_parameter("upload_mission", True, text("upload the path as a mission for the pilot's preview"))
        self.declare_parameter("truth_topic", "/segame/redteam/truth", text("nav_msgs/Odometry, map frame"))
        self.declare_parameter("pose_topic", "/segame/redteam/pose", text("the setpoint, geometry_msgs/PoseStamped"))
        self.declare_parameter("truth_log", "", text("CSV of the truth; '' = none"))
        self.declare_parameter("frame_id", "map", text("world frame (REP 105)"))
        self.declare_parameter("child_frame_id", "redteam_drone", text("the vehicle's body frame"))

    def _make_vehicle(self):
        url = self.get_parameter("url").value
        try:
            if self.get_parameter("vehicle").value == "crazyflie":
                from .crazyflie import CrazyflieVehicle

                return CrazyflieVehicle(url, self.local, on_truth=self._on_truth)
            return MavlinkVehicle(url, self.get_parameter("flavour").value, self.local, self.site.geodetic,
                                  on_truth=self._on_truth, system=self.get_parameter("gcs_system_id").value,
                                  component=self.get_parameter("gcs_component_id").value)
        except (ValueError, TypeError, OSError) as exc:  # pymavlink parses the string itself
            raise ValueError(f"url: cannot open {url!r}: {exc}") from None

    def _initial_path(self, source: str) -> FlightPath:
        if source == "straight":
            return straight_path(self.site.start, self.site.goal, self.site.horizon, self.altitude)
        return read_path_csv(self.get_parameter("path_csv").value, self.altitude)

    # ---- inputs ---------------------------------------------------------------------------------------------
    def _problem(self, message: str) -> None:
        self.get_logger().error(message)
        with self._lock:
            self.problems = [*self.problems[-4:], message]

    def _on_plan_path(self, msg: AttackerPath) -> None:
        if msg.site_hash != self.site.site_hash:
            self._problem(f"attacker_path of plan {msg.plan_id}: site_hash {msg.site_hash[:12]} is not this site's "
                          f"{self.site.site_hash[:12]}; ignored")
            return
        try:
            path = path_from_waypoints(msg.times, [[q.x, q.y, q.z] for q in msg.waypoints], self.altitude)
            launch = seconds_from_time(msg.launch_time) + float(msg.times[0])
        except (ValueError, IndexError) as exc:
            self._problem(f"attacker_path of plan {msg.plan_id}: {exc}; ignored")
            return
        self.plan_id = msg.plan_id
        self._take_path(path, launch, f"plan {msg.plan_id}")

    def _on_mounts(self, msg: SensorMountArray) -> None:
        if msg.site_hash != self.site.site_hash or self.get_parameter("sweep_period").value > 0.0:
            return
        periods = [m.schedule.period for m in msg.mounts if m.spec.kind == SensorSpec.KIND_DIRECTIONAL]
        period = common_period(periods)
        self.flight.config = dataclasses.replace(self.flight.config, sweep_period=period)
        self.get_logger().info(f"plan {msg.plan_id}: sweep period {period:.3f} s for a late launch")

    def _take_path(self, path: FlightPath, launch: float, source: str) -> None:
        refused = self.flight.set_path(path, launch) if not self.uploads_mission else self.flight.fence_problem(path)
        if refused:
            self._problem(f"{source}: {refused}")
            return
        self.get_logger().info(f"path from {source}: {len(path.times)} waypoints over {path.duration:.1f} s, "
                               f"launch at {launch:.3f} (in {launch - time.time():.1f} s)")
        if self.uploads_mission and self._upload_thread is None:
            self._upload_thread = threading.Thread(target=self._upload, args=(path, launch), daemon=True)
            self._upload_thread.start()

    def _upload(self, path: FlightPath, launch: float) -> None:
        """Mission upload and read-back, off the executor; the flight takes the path when they are done."""
        vehicle = self.vehicle
        deadline = time.monotonic() + 30.0
        while vehicle.telemetry().heard_at < 0 and time.monotonic() < deadline:
            time.sleep(0.2)
        if vehicle.telemetry().heard_at < 0:
            self.mission_status = "not uploaded: no vehicle heard in 30 s"
            self._problem(f"mission: {self.mission_status}")
        else:
            self._upload_and_read_back(path)
        refused = self.flight.set_path(path, launch)
        if refused:
            self._problem(refused)

    def _upload_and_read_back(self, path: FlightPath) -> None:
        vehicle = self.vehicle
        try:
            items = mission_items(path, tuple(self.local.origin), vehicle.first_item_is_home())
            repeats = vehicle.upload_mission(items, log=self.get_logger().info)
            sent = vehicle.mission_messages(items)
            got = vehicle.download_mission()
            first = 1 if vehicle.first_item_is_home() else 0
            pairs = zip(sent[first:], got[first:], strict=False)
            differences = [d for s, g in pairs if (d := vehicle.item_matches(s, g))]
            if len(got) != len(sent):
                differences.insert(0, f"{len(got)} items read back, {len(sent)} sent")
            self.mission_status = (f"{len(sent)} items uploaded ({repeats} re-requested), read back: "
                                   + ("identical" if not differences else differences[0]))
            if differences:
                self._problem(f"mission: {self.mission_status}")
            else:
                self.get_logger().info(f"mission: {self.mission_status}")
        except MissionError as exc:
            self.mission_status = str(exc)
            self._problem(f"mission: {exc} (the flight does not need it)")

    def _on_abort(self, request: RedteamAbort.Request, response: RedteamAbort.Response) -> RedteamAbort.Response:
        refused = self.flight.abort(str(request.action)[:16], time.time())
        response.accepted = not refused
        response.message = refused or f"state {self.flight.state}"
        if refused:
            self.get_logger().warning(f"abort: {refused}")
        return response

    # ---- outputs --------------------------------------------------------------------------------------------
    def _tick(self) -> None:
        now = time.time()
        try:
            self.flight.tick(now)
        except (ValueError, ArithmeticError, OSError) as exc:  # e.g. a setpoint the link cannot carry
            self._problem(f"flight: {exc}; hold")
            self.flight.abort("hold", now)

    def _on_state(self, state: str, reason: str) -> None:
        line = f"state {state}: {reason}"
        if state in ALARM_STATES:  # rclpy refuses two severities from one call site
            self.get_logger().warning(line)
        else:
            self.get_logger().info(line)
        with self._lock:
            self.history = [*self.history[-9:], state]
        self._publish_diagnostics()

    def _on_truth(self, sample: TruthSample) -> None:
        self._truth_pub.publish(odometry(sample, self.frame_id, self.child_frame_id))
        if self._log is not None:
            self._log.write(sample, self.flight.state)

    def _on_setpoint(self, t: float, p: np.ndarray, v: np.ndarray) -> None:
        msg = PoseStamped(header=Header(stamp=time_from_seconds(t), frame_id=self.frame_id))
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(x) for x in p)
        msg.pose.orientation.w = 1.0
        self._pose_pub.publish(msg)

    def _publish_diagnostics(self) -> None:
        state, tel = self.flight.state, self.vehicle.telemetry()
        with self._lock:
            problems, history = list(self.problems), list(self.history)
        level = ERROR if state in ALARM_STATES or problems else (OK if state != "waiting_for_link" else WARN)
        values = {"state": state, "reason": self.flight.reason, "history": " > ".join(history),
                  "armed": tel.armed, "mode": tel.mode_name, "battery_pct": tel.battery_pct,
                  "link_age_s": f"{time.time() - tel.heard_at:.2f}", "mission": self.mission_status,
                  "plan_id": self.plan_id, "launch": f"{self.flight.launch:.3f}"}
        message = f"{state}: {self.flight.reason}" + (f"; {problems[-1]}" if problems else "")
        self._diagnostics.publish(diagnostic_status("segame redteam", "redteam", level, message, values))

    def destroy_node(self) -> None:
        """Losing the node is losing control: tell an airborne vehicle to hold first."""
        tel = self.vehicle.telemetry()
        if tel.armed:
            self.vehicle.request_mode("hold")
            self.get_logger().warning("redteam: stopping with the vehicle armed; hold sent")
        self.vehicle.close()
        if self._log is not None:
            self._log.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    run_node(RedteamNode, args=args)


if __name__ == "__main__":
    main()
