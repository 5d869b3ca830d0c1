"""`sim` node: the test facility. The world of the site file, the drone flying a path, and each directional
camera of the plan as a fake RLC-823A (HTTP API + video at its own pan, plan_cameras.py) in a process of its own
(camera_process.py) that ptz_driver and the detector use as they would a real camera.

Publishes the drone's truth (nav_msgs/Odometry, /segame/sim/truth, `truth_rate` >= 50 Hz) and every
rendered frame's truth (segame_msgs/CameraTruth, /segame/sim/<camera>/truth), also written to one CSV
per camera in `truth_log_dir` (columns: fakes.video.TRUTH_COLUMNS, docs/sim.md). The cameras start
when the first plan for this site arrives: a plan whose site_hash is not this site's is refused, with
a log line and an ERROR on /diagnostics, and the cameras already serving go on. Clock: the wall clock
(docs/sim.md says why).
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from segame_common.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher, diagnostic_status
from segame_common.node_main import run_node
from segame_common.parameters import read_only_float as _float
from segame_common.parameters import read_only_int as _int
from segame_common.parameters import read_only_text as text
from segame_common.parameters import settable
from segame_common.qos import EVENT_QOS, IMAGE_QOS, PLAN_QOS, STATE_QOS
from segame_common.time_conversions import seconds_from_time, time_from_seconds
from segame_msgs.msg import AttackerPath, CameraTruth, SensorMountArray, SensorSpec
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from .camera_process import CameraOrder, CameraProcess, CameraSpawner, CameraStartError, start_camera_spawner
from .fakes.common import load_credentials
from .plan_cameras import CameraSetup, sweep_problem
from .render.frame import FrameTruth
from .truth_process import TruthSettings, follow_vehicle, start_truth_process
from .world.drone_copy import DroneCopy
from .world.flight import Flight, FlightLimits, TimedPath, read_path_csv, straight_path
from .world.site import load_world

STATUS = {"in_view": CameraTruth.STATUS_IN_VIEW, "occluded": CameraTruth.STATUS_OCCLUDED,
          "out_of_frame": CameraTruth.STATUS_OUT_OF_FRAME}
POSE_MARGIN = 1000.0  # [m] a setpoint farther than this outside the site's map is refused
MAX_ALTITUDE = 1000.0  # [m]
PATH_SOURCES = ("plan", "straight", "csv", "pose", "none")
NEW_FLIGHT_PARAMETERS = ("seed", "wind_x", "wind_y", "truth_log_dir")  # set at runtime: the next flight
CAMERA_START_TIMEOUT = 60.0  # [s] for a camera process to serve (its fork, its ports; a loaded machine)
CAMERA_STOP_TIMEOUT = 5.0  # [s] for the camera processes to end their streams and exit, then killed


def camera_homes(items: list[str]) -> dict[str, float]:
    """`camera_homes` entries ID=HEADING [rad] as {id: heading}; ValueError (one line naming the entry)."""
    homes = {}
    for k, item in enumerate(i for i in items if i):
        sid, sep, value = item.partition("=")
        try:
            heading = float(value)
        except ValueError:
            heading = math.nan
        if not sep or not sid or not math.isfinite(heading):
            raise ValueError(f"camera_homes[{k}]: {item!r} is not ID=HEADING (a finite heading in rad)")
        homes[sid] = heading
    return homes


class SimNode(Node):
    def __init__(self, truth_pipe, truth_process, spawner: CameraSpawner) -> None:
        """`truth_pipe`, `truth_process`: truth_process.start_truth_process()'s; `spawner`:
        camera_process.start_camera_spawner()'s; both forked before ROS."""
        super().__init__("sim")
        self._spawner = spawner
        self._declare()
        p = lambda name: self.get_parameter(name).value  # noqa: E731
        self.world = load_world(p("site_file"))
        self.credentials = load_credentials(p("credentials_file"))
        if p("path_source") not in PATH_SOURCES:
            raise ValueError(f"path_source: {p('path_source')!r} is not one of {', '.join(PATH_SOURCES)}")
        self.frame_id, self.altitude = p("frame_id"), p("altitude")
        self.truth_dir = Path(p("truth_log_dir")) if p("truth_log_dir") else None
        self.cameras: dict[str, CameraProcess] = {}
        self.slots: dict[str, int] = {}  # camera -> its index (ports, seed), from its first start
        self.down: set[str] = set()  # cameras whose process ended: not started again
        self.homes = camera_homes(p("camera_homes"))
        self.problems: dict[str, str] = {}  # input -> its newest problem; good input of that kind clears it
        self.plan_id = ""
        limits = FlightLimits(max_speed=p("max_speed") or self.world.max_speed, max_accel=p("max_accel"),
                              wind=(p("wind_x"), p("wind_y")), gust=p("gust"), seed=p("seed"),
                              drawn_from_launch=p("drone_from_launch"))
        start = self._now()
        path = self._initial_path(p("path_source"), start)
        # the drone as this node decides it; every camera process and the truth process fly a copy told the same
        self.drone = DroneCopy(limits, None if path is None else Flight(path, limits))
        self._limits = limits
        vehicle_topic = ""
        if p("drone_source") == "redteam_truth":  # the vehicle's telemetry moves the drone, from its first sample
            if p("path_source") != "none":
                raise ValueError("path_source: must be none with drone_source redteam_truth (the vehicle flies)")
            vehicle_topic = p("redteam_truth_topic")
            follow_vehicle(self, vehicle_topic, STATE_QOS, self._on_vehicle_sample)
        elif p("drone_source") != "plan":
            raise ValueError(f"drone_source: {p('drone_source')!r} is not plan or redteam_truth")
        self._camera_pubs: dict[str, object] = {}
        self.create_subscription(SensorMountArray, "/segame/plan/mounts", self._on_mounts, PLAN_QOS)
        if p("path_source") == "plan":
            self.create_subscription(AttackerPath, "/segame/plan/attacker_path", self._on_path, PLAN_QOS)
        if p("path_source") == "pose":
            self.create_subscription(PoseStamped, p("pose_topic"), self._on_pose, STATE_QOS)
        self._diagnostics = DiagnosticsPublisher(self)
        # truth in a process of its own, flying its own copy of the drone: in this one a renderer holding the
        # interpreter lock while preempted stalls it (11-20 Hz beside four stream clients on one thread)
        self._truth_pipe, self._truth = truth_pipe, truth_process
        self._truth_pipe.send(TruthSettings(p("truth_rate"), self.frame_id, p("child_frame_id"), limits, path,
                                            vehicle_topic))
        self.create_timer(1.0, self._publish_diagnostics)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.get_logger().info(f"sim: site {self.world.site_hash[:12]}, drone path from {p('path_source')}; "
                               "waiting for a plan")

    def _declare(self) -> None:
        self.declare_parameter("site_file", "", text("site YAML (the planner's)"))
        self.declare_parameter("credentials_file", "", text("YAML {username, password} of every fake camera"))
        self.declare_parameter("cameras", [""], text("sensor ids to simulate; [''] = every directional mount"))
        self.declare_parameter("base_port", 0, _int("first camera's port (then +1 each); 0 = any free", 0, 65000))
        self.declare_parameter("onvif_base_port", 0, _int("first camera's ONVIF port (then +1 each); 0 = any free",
                                                          0, 65000))
        self.declare_parameter("publish_images", False, text("also publish each camera's frames as sensor_msgs/Image "
                                                             "(bgr8) on /segame/sim/<camera>/image"))
        self.declare_parameter("image_frame_id", "{camera}_optical_frame", text("frame id of the images; {camera} "
                                                                                 "is the camera id"))
        self.declare_parameter("rtsp_base_port", 0, _int("first camera's RTSP port (then +1 each); 0 = any free",
                                                         0, 65000))
        self.declare_parameter("video_width", CameraSetup.width, _int("[px]", 64, 3840))
        self.declare_parameter("video_height", CameraSetup.height, _int("[px]", 36, 2160))
        self.declare_parameter("video_fps", CameraSetup.fps, _float("[1/s]", 1.0, 60.0))
        self.declare_parameter("video_hfov", CameraSetup.hfov, _float("horizontal field of view [rad]", 0.05, 3.0))
        self.declare_parameter("counts_per_degree", CameraSetup.counts_per_degree,
                               _float("fake cameras: pan counts per degree", 1.0, 1e3))
        self.declare_parameter("seed", 0, settable(_int("clutter, noise and gust seed (a set starts a new flight, "
                                                        "see truth_log_dir)", 0, 2**31 - 1)))
        self.declare_parameter("path_source", "plan", text("plan | straight | csv | pose | none"))
        self.declare_parameter("drone_source", "plan", text("plan (fly path_source) | redteam_truth (the vehicle)"))
        self.declare_parameter("redteam_truth_topic", "/segame/redteam/truth", text("nav_msgs/Odometry, map frame"))
        self.declare_parameter("path_csv", "", text("CSV t_s, x_m, y_m[, z_m] (t after launch)"))
        self.declare_parameter("pose_topic", "/segame/redteam/pose", text("geometry_msgs/PoseStamped setpoint"))
        self.declare_parameter("launch_delay", 5.0, _float("straight/csv: launch after start [s]", 0.0, 3600.0))
        self.declare_parameter("altitude", 3.0, _float("flight altitude where the path has none [m]", 0.1, 500.0))
        self.declare_parameter("max_speed", 0.0, _float("[m/s] the drone's top speed; 0 = the site's "
                                                        "attacker.max_speed", 0.0, 50.0))
        self.declare_parameter("max_accel", FlightLimits.max_accel, _float("[m/s^2]", 0.05, 50.0))
        self.declare_parameter("wind_x", 0.0, settable(_float("mean wind east [m/s] (a set starts a new flight)",
                                                              -30.0, 30.0)))
        self.declare_parameter("wind_y", 0.0, settable(_float("mean wind north [m/s] (a set starts a new flight)",
                                                              -30.0, 30.0)))
        self.declare_parameter("gust", FlightLimits.gust, _float("gust amplitude [m/s]", 0.0, 30.0))
        self.declare_parameter("drone_from_launch", False, text(
            "draw the drone from its path's launch on (before it, it waits out of every camera's view, Odometry still "
            "at the path's first point); false = it holds the first point in view"))
        self.declare_parameter("truth_rate", 50.0, _float("Odometry rate [Hz]", 50.0, 1000.0))
        self.declare_parameter("truth_log_dir", "", settable(text(
            "one truth CSV per camera here; '' = none. Setting it, seed, wind_x or wind_y at runtime starts a new "
            "flight: no drone until the next attacker_path, which it flies from its first point; every camera's "
            "clutter of the new seed and its truth CSV in the new folder")))
        self.declare_parameter("camera_homes", [""], text(
            "ID=HEADING [rad] per camera: the home heading it is installed with, so that the sweeps of every plan "
            "it will serve lie within its pan's end stops ([''] = each camera's first plan's sweep + 10 deg)"))
        self.declare_parameter("cameras_file", "", text("YAML the sim writes each camera's addresses and home "
                                                        "heading to (no credentials); '' = none"))
        self.declare_parameter("frame_id", "map", text("world frame (REP 105)"))
        self.declare_parameter("child_frame_id", "drone", text("the drone's body frame"))

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _initial_path(self, source: str, start: float) -> TimedPath | None:
        w, launch = self.world, start + self.get_parameter("launch_delay").value
        if source == "straight":
            return straight_path(w.start, w.goal, w.horizon, launch, self.altitude)
        if source == "csv":
            try:
                return read_path_csv(self.get_parameter("path_csv").value, launch, self.altitude)
            except ValueError as exc:
                self._problem(f"path_csv: {exc}; the drone stays on the ground", "path_csv")
        return None

    def _problem(self, text: str, source: str = "") -> None:
        """One line naming the input, and an ERROR on /diagnostics until good input of the same `source`
        (path_csv, attacker_path, pose, plan, cameras, camera <id>) comes."""
        self.get_logger().error(text)
        source = source or text.split(":", 1)[0]
        self.problems.pop(source, None)
        self.problems[source] = text

    def _good(self, source: str) -> None:
        self.problems.pop(source, None)

    def _on_vehicle_sample(self, t: float, position: tuple, velocity: tuple) -> None:
        self.drone.add_sample(t, position, velocity)
        for camera in self.cameras.values():
            camera.add_sample(t, position, velocity)

    def _on_path(self, msg: AttackerPath) -> None:
        if msg.site_hash != self.world.site_hash:
            self._problem(f"attacker_path of plan {msg.plan_id}: site_hash {msg.site_hash[:12]} is not this "
                          f"site's {self.world.site_hash[:12]}; ignored", "attacker_path")
            return
        launch = seconds_from_time(msg.launch_time)
        pts = np.array([[q.x, q.y, q.z if q.z > 0 else self.altitude] for q in msg.waypoints], dtype=float)
        try:
            path = TimedPath(launch + np.asarray(msg.times, dtype=float), pts)
        except ValueError as exc:
            self._problem(f"attacker_path of plan {msg.plan_id}: {exc}; ignored", "attacker_path")
            return
        if path.top_speed() > self._limits.max_speed * 1.01:  # 1%: the planner's own rounding of its legs
            self._problem(f"attacker_path of plan {msg.plan_id}: needs {path.top_speed():.2f} m/s, the drone's "
                          f"max_speed is {self._limits.max_speed:.2f} m/s; ignored", "attacker_path")
            return
        self._fly(path)
        self._good("attacker_path")
        self.get_logger().info(f"drone: flying plan {msg.plan_id}'s path, launch at {launch:.3f}, "
                               f"top speed {path.top_speed():.2f} of {self._limits.max_speed:.2f} m/s")

    def _fly(self, path: TimedPath) -> None:
        """The drone flies `path` from now on, here and in the truth process (the same path and instant)."""
        at = self._now()
        self.drone.tell(path, at)
        for camera in self.cameras.values():
            camera.tell(path, at)
        try:
            self._truth_pipe.send((path, at))
        except OSError as exc:  # the truth process is gone: /diagnostics says so
            self._problem(f"truth: the truth process does not take paths ({type(exc).__name__})", "truth")

    def _on_parameters_set(self, params) -> None:
        """A runtime set of seed, wind_x, wind_y or truth_log_dir: the next flight (NEW_FLIGHT_PARAMETERS)."""
        if any(q.name in NEW_FLIGHT_PARAMETERS for q in params):
            self._new_flight()

    def _new_flight(self) -> None:
        """As a sim started afresh with the current parameters, its cameras kept serving: no drone until the next
        path (flown from its first point, from rest, here and in the truth process), every camera's clutter and
        noise of the seed, truth rows to the new folder."""
        p = lambda name: self.get_parameter(name).value  # noqa: E731
        self._limits = replace(self._limits, wind=(p("wind_x"), p("wind_y")), seed=p("seed"))
        self.drone.new_flight(self._limits)
        try:
            self._truth_pipe.send(self._limits)
        except OSError as exc:
            self._problem(f"truth: the truth process does not take flights ({type(exc).__name__})", "truth")
        self.truth_dir = Path(p("truth_log_dir")) if p("truth_log_dir") else None
        try:
            if self.truth_dir is not None:
                self.truth_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            self._problem(f"truth_log_dir: {self.truth_dir}: {exc.strerror}; no truth log", "truth_log_dir")
            self.truth_dir = None
        else:
            self._good("truth_log_dir")
        for sid, camera in self.cameras.items():
            camera.new_flight(self._limits, p("seed") + self.slots[sid],
                              self.truth_dir / f"{sid}.csv" if self.truth_dir else None)
        self.get_logger().info(f"new flight: seed {p('seed')}, wind ({p('wind_x'):.3f}, {p('wind_y'):.3f}) m/s, "
                               f"truth to {self.truth_dir}; the drone waits for a path")

    def _on_pose(self, msg: PoseStamped) -> None:
        q = msg.pose.position
        if not all(math.isfinite(x) for x in (q.x, q.y, q.z)):
            self._problem("pose: non-finite position; ignored", "pose")
            return
        x0, x1, y0, y1 = self.world.area
        if not (x0 - POSE_MARGIN <= q.x <= x1 + POSE_MARGIN and y0 - POSE_MARGIN <= q.y <= y1 + POSE_MARGIN
                and 0.0 <= q.z <= MAX_ALTITUDE):
            self._problem(f"pose: ({q.x:.6g}, {q.y:.6g}, {q.z:.6g}) m is outside the site's map by more than "
                          f"{POSE_MARGIN:g} m or above {MAX_ALTITUDE:g} m; ignored, the drone keeps its last setpoint",
                          "pose")
            return
        self._fly(TimedPath(np.array([self._now()]), np.array([[q.x, q.y, q.z]])))
        self._good("pose")

    def _on_mounts(self, msg: SensorMountArray) -> None:
        if msg.site_hash != self.world.site_hash:
            self._problem(f"plan {msg.plan_id}: site_hash {msg.site_hash[:12]} is not this site's "
                          f"{self.world.site_hash[:12]}; cameras unchanged", "plan")
            return
        self._good("plan")
        wanted = [c for c in self.get_parameter("cameras").value if c]
        mounts = {m.sensor_id: m for m in msg.mounts if m.spec.kind == SensorSpec.KIND_DIRECTIONAL}
        for name in wanted:
            if name not in mounts:
                self._problem(f"cameras: {name!r} is not a directional mount of plan {msg.plan_id}", "cameras")
        self.plan_id = msg.plan_id
        starting = []
        for sid, mount in mounts.items():
            if wanted and sid not in wanted:
                continue
            if sid in self.cameras:
                self._move_camera(sid, mount, msg.plan_id)
            elif sid not in self.down:
                started = self._start_camera(sid, mount)
                if started is not None:
                    starting.append(started)
        for camera in starting:  # forked one after the other, their starts waited for together
            self._serve_camera(camera)
        self._write_cameras_file()  # once per plan, whole: a reader starting one driver per camera sees them all

    def _move_camera(self, sid: str, mount, plan_id: str) -> None:
        """A serving camera to this plan's mount and sweep, its home heading, addresses and streams kept; a sweep
        its pan range cannot reach from that home leaves it where it was (one line, ERROR on /diagnostics)."""
        camera = self.cameras[sid]
        s = camera.setup
        where = (mount.position.x, mount.position.y, self.world.mount_heights.get(sid, 4.0))
        if (np.allclose(where, s.mount, rtol=0.0, atol=1e-9) and mount.schedule.psi0 == s.psi0
                and mount.schedule.half_sweep == s.half_sweep):
            return
        why = camera.move(where, mount.schedule.psi0, mount.schedule.half_sweep)
        if why:
            self._problem(f"camera {sid}: plan {plan_id}: {why}; camera unchanged", f"camera {sid}")
            return
        self._good(f"camera {sid}")
        self.get_logger().info(f"camera {sid} moved for plan {plan_id}: mount={where[0]:.3f},{where[1]:.3f},"
                               f"{where[2]:.3f} home_heading={camera.setup.home_heading:.9f} (kept)")

    def _start_camera(self, sid: str, mount) -> tuple[CameraProcess, tuple] | None:
        """The camera's process forked (not yet serving), with its ports, or None (one line)."""
        p = lambda name: self.get_parameter(name).value  # noqa: E731
        slot = self.slots.setdefault(sid, len(self.slots))
        height = self.world.mount_heights.get(sid, 4.0)
        setup = CameraSetup(sid, (mount.position.x, mount.position.y, height), mount.schedule.psi0,
                            mount.schedule.half_sweep, p("video_width"), p("video_height"), p("video_fps"),
                            p("video_hfov"), p("counts_per_degree"), p("seed") + slot)
        home = self.homes.get(sid)
        why = "" if home is None else sweep_problem(home, setup.psi0, setup.half_sweep)
        if why:
            self._problem(f"camera_homes: {sid}: {why}; installed with the sweep's own home")
        elif home is not None:
            setup = replace(setup, installed_home=home)
        ports = tuple(p(name) + slot if p(name) else 0 for name in ("base_port", "rtsp_base_port", "onvif_base_port"))
        log = self.truth_dir / f"{sid}.csv" if self.truth_dir is not None else None
        if log is not None:
            log.parent.mkdir(parents=True, exist_ok=True)
        try:
            camera = self._spawner.start(CameraOrder(setup, self.world, self.credentials, self.drone, log, ports,
                                                     p("publish_images")))
        except CameraStartError as exc:
            self._problem(f"camera {sid}: {exc}")
            return None
        return camera, ports

    def _serve_camera(self, started: tuple[CameraProcess, tuple]) -> None:
        """A forked camera serving (its truth and images published as they come), or one line why not."""
        p = lambda name: self.get_parameter(name).value  # noqa: E731
        camera, (port, rtsp_port, onvif_port) = started
        sid, setup = camera.setup.camera_id, camera.setup
        try:
            camera.wait_ready(CAMERA_START_TIMEOUT)
        except CameraStartError as exc:
            self._problem(f"camera {sid}: cannot serve on port {port} / RTSP {rtsp_port} / ONVIF {onvif_port}: {exc}")
            return
        # one message per frame drawn, each needed by whoever matches frames to truth: STATE_QOS's newest 10
        # (0.7 s at 15 fps) would drop for good what a reader stalled longer on a loaded machine had not acked
        truth_pub = self.create_publisher(CameraTruth, f"/segame/sim/{sid}/truth", EVENT_QOS)
        image_pub = (self.create_publisher(Image, f"/segame/sim/{sid}/image", IMAGE_QOS) if p("publish_images")
                     else None)
        frame_id = str(p("image_frame_id")).replace("{camera}", sid)
        camera.listen(lambda *truth: self._camera_truth(sid, truth_pub, *truth),
                      lambda t, image: self._publish_image(image_pub, frame_id, t, image))
        self.cameras[sid] = camera
        self.get_logger().info(f"camera {sid} on {camera.url} rtsp {camera.rtsp_url()} onvif {camera.onvif_url} "
                               f"home_heading={setup.home_heading:.9f} "
                               f"mount={setup.mount[0]:.3f},{setup.mount[1]:.3f},{setup.mount[2]:.3f} pid={camera.pid}")

    def _write_cameras_file(self) -> None:
        """Every serving camera's addresses and home heading, for whoever starts its driver and detector (a
        facility supervisor): written whole to a temporary file and renamed, so a reader never sees half."""
        path = self.get_parameter("cameras_file").value
        if not path:
            return
        cameras = {sid: {"address": cam.url, "onvif_address": cam.onvif_url, "rtsp_url": cam.rtsp_url(),
                         "rtsp_sub_url": cam.rtsp_url("/h264Preview_01_sub"),
                         "flv_path": "/flv?port=1935&app=bcs&stream=channel0_main.bcs&user={user}&password={password}",
                         "home_heading": float(cam.setup.home_heading), "mount": [float(x) for x in cam.setup.mount],
                         "width": cam.setup.width, "height": cam.setup.height, "hfov": float(cam.setup.hfov)}
                   for sid, cam in self.cameras.items()}
        target = Path(path)
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            scratch = target.with_name(target.name + ".tmp")
            scratch.write_text(yaml.safe_dump({"plan_id": self.plan_id, "site_hash": self.world.site_hash,
                                               "cameras": cameras}, sort_keys=True))
            os.replace(scratch, target)
        except OSError as exc:
            self._problem(f"cameras_file: {path}: {exc.strerror}", "cameras_file")

    def _camera_truth(self, sid: str, pub, stream: int, frame: int, t: float, yaw: float,
                      truth: FrameTruth | None) -> None:
        msg = CameraTruth(header=Header(stamp=time_from_seconds(t), frame_id=self.frame_id), camera_id=sid,
                          stream=stream, frame=frame, pan=float(yaw))
        if truth is None:
            msg.status, msg.u, msg.v = CameraTruth.STATUS_NO_DRONE, math.nan, math.nan
        else:
            msg.status, msg.u, msg.v = STATUS[truth.status], truth.u, truth.v
            msg.size, msg.range = truth.size, truth.range
        pub.publish(msg)

    @staticmethod
    def _publish_image(pub, frame_id: str, t: float, image: np.ndarray) -> None:
        """A frame its camera process sent (one more stream of it), stamped with the instant it shows."""
        height, width = image.shape[:2]
        pub.publish(Image(header=Header(stamp=time_from_seconds(t), frame_id=frame_id), height=height, width=width,
                          encoding="bgr8", is_bigendian=0, step=3 * width, data=image.tobytes()))

    def _reap_cameras(self) -> None:
        """A camera whose process ended: one line, an ERROR on /diagnostics; the other cameras go on."""
        for sid, camera in list(self.cameras.items()):
            if camera.ended.is_set():
                del self.cameras[sid]
                self.down.add(sid)
                camera.join(0.0)
                self._problem(f"camera {sid}: its process (pid {camera.pid}) ended; the sim's other cameras go on, "
                              "this one stays down", f"camera {sid}")
                self._write_cameras_file()

    def _publish_diagnostics(self) -> None:
        self._reap_cameras()
        level = ERROR if self.problems else (OK if self.cameras else WARN)
        message = "; ".join(self.problems.values()) if self.problems else (
            f"{len(self.cameras)} cameras serving" if self.cameras else "waiting for a plan for this site")
        if not self._truth.is_alive() and "truth" not in self.problems:
            self._problem(f"truth: the truth process ended (exit code {self._truth.exitcode}); no Odometry", "truth")
        values = {"plan_id": self.plan_id, "site_hash": self.world.site_hash, "drone": self.drone.flight is not None,
                  "truth_process": self._truth.is_alive()}
        for sid, cam in self.cameras.items():
            values[f"{sid}.url"] = cam.url
            values[f"{sid}.streams"] = cam.active_streams
            values[f"{sid}.pid"] = cam.pid
        self._diagnostics.publish(diagnostic_status("segame sim", "sim", level, message, values))

    def destroy_node(self) -> None:
        for camera in self.cameras.values():  # told together, so their clients' streams end together
            camera.stop()
        for camera in self.cameras.values():
            camera.join(CAMERA_STOP_TIMEOUT)
        self._spawner.close()
        self._truth_pipe.close()  # the truth process ends when its pipe does
        self._truth.join(timeout=2.0)
        if self._truth.is_alive():
            self._truth.terminate()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    spawner = start_camera_spawner()  # first: the truth process closes its pipe, so only this process holds it
    truth_pipe, truth_process = start_truth_process(inherited=(spawner.connection,))
    try:
        run_node(lambda: SimNode(truth_pipe, truth_process, spawner), args=args)
    except (ValueError, OSError, KeyError, TypeError) as exc:  # site, credentials, parameters: one line
        print(f"sim: {type(exc).__name__ if isinstance(exc, (KeyError, TypeError)) else ''}{exc}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
