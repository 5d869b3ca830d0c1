"""`ptz_driver` node: one process per camera, runs the planned pan schedule over Reolink HTTP or ONVIF.

The schedule comes from the planner's latched /segame/plan/mounts (the mount whose sensor_id is
this camera_id) or from parameters; it is phased from the plan's epoch, so every camera sweeps in
step with the others and with the attacker path the plan predicts. The control timer (its own
callback group, so a slow camera never delays state publishing) runs segame_ptz.driver; the state
timer publishes PtzState at `state_rate` (>= 10 Hz) whatever the link does.
"""

from __future__ import annotations

import math

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from segame_common.backoff import Backoff
from segame_common.credentials import CredentialsError, load_credentials
from segame_common.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher, diagnostic_status
from segame_common.link_status import LINK_CONFIG_ERROR, LINK_UP, link_name
from segame_common.node_main import run_node
from segame_common.pan_schedule import PanSchedule
from segame_common.parameters import read_only_float as _float
from segame_common.parameters import read_only_int
from segame_common.parameters import read_only_text as _text
from segame_common.qos import PLAN_QOS, STATE_QOS
from segame_common.time_conversions import seconds_from_time
from segame_msgs.msg import FusedTrack, FusedTrackArray, PtzState, SensorMountArray
from std_msgs.msg import Header

from .calibration import load, onvif_default, reolink_default
from .calibration_check import CONFIRMED, MISMATCH, NOMINAL, UNCHECKED
from .camera import ConfigError
from .cue import OFF, Cue, CueConfig, cue_track_from_msg
from .driver import MountFrame, PtzDriver
from .link import check_address
from .onvif import OnvifClient
from .reolink import LoginBudget, ReolinkClient

CALIBRATION_STATUS = {UNCHECKED: PtzState.CALIBRATION_UNCHECKED, CONFIRMED: PtzState.CALIBRATION_CONFIRMED,
                      NOMINAL: PtzState.CALIBRATION_NOMINAL, MISMATCH: PtzState.CALIBRATION_MISMATCH}


class PtzDriverNode(Node):
    def __init__(self) -> None:
        super().__init__("ptz_driver")
        d = _text
        self.declare_parameter("camera_id", "", d("camera id = the plan's sensor_id; \"\" = this node's name"))
        self.declare_parameter("backend", "reolink", d("reolink (HTTP API) | onvif"))
        self.declare_parameter("address", "http://127.0.0.1:80", d("camera base URL, http or https"))
        self.declare_parameter("credentials_file", "", d("YAML {username, password}, chmod 600"))
        self.declare_parameter("credentials_env", "", d("refused: a password in the environment stays "
                                                                     "readable in /proc; use credentials_file"))
        self.declare_parameter("tls_fingerprint", "", d("sha256 of the camera's certificate (https)"))
        self.declare_parameter("insecure_tls", False, d("https without pinning (explicit opt-out)"))
        self.declare_parameter("calibration_file", "", d("JSON from ptz_calibrate; '' = RLC-823A defaults"))
        self.declare_parameter("home_heading", 0.0, _float("map heading of camera pan 0 [rad], CCW from +x",
                                                           -2 * math.pi, 2 * math.pi))
        self.declare_parameter("pan_clockwise", True, d("camera pan grows clockwise seen from above"))
        self.declare_parameter("frame_id", "map", d("frame of the angles (REP 105)"))
        self.declare_parameter("control_rate", 20.0, _float("control loop rate [Hz]", 2.0, 100.0))
        self.declare_parameter("state_rate", 20.0, _float("PtzState publication rate [Hz]", 10.0, 100.0))
        self.declare_parameter("request_timeout", 0.5, _float("total deadline of every camera exchange [s]", 0.05,
                                                              10.0))
        self.declare_parameter("backoff_base", 0.5, _float("first retry delay after a link failure [s]", 0.05, 60.0))
        self.declare_parameter("backoff_max", 30.0, _float("longest retry delay [s]", 0.1, 600.0))
        self.declare_parameter("auth_retry", 60.0, _float("wait after a rejected password or lockout [s]", 1.0, 3600.0))
        self.declare_parameter("session_retry", 15.0, _float("least wait when the camera's sessions are all taken "
                                                             "(-5) [s]", 0.5, 3600.0))
        self.declare_parameter("login_budget", 4, read_only_int(
            "login attempts allowed per minute (Reolink), across reconnects; the camera locks out (-105) after "
            "about 6, counting every client's; one is kept for a Stop", 2, 30))
        self.declare_parameter("schedule_source", "plan", d("plan (/segame/plan/mounts) | parameters"))
        self.declare_parameter("schedule.psi0", 0.0, _float("sweep centre [rad], map frame", -2 * math.pi, 2 * math.pi))
        self.declare_parameter("schedule.half_sweep", 0.5, _float("signed half-sweep [rad]", -math.pi, math.pi))
        self.declare_parameter("schedule.period", 36.0, _float("sweep period [s]", 0.1, 3600.0))
        self.declare_parameter("schedule.epoch", 0.0, _float("UTC time the sweep is phased from [s]", 0.0, 1e10))
        self._declare_cue()
        p = self.get_parameter
        self.camera_id = str(p("camera_id").value) or self.get_name()
        self.frame_id = str(p("frame_id").value)
        self._fatal = ""
        backend = str(p("backend").value)
        path = str(p("calibration_file").value)
        address = str(p("address").value)
        pin = str(p("tls_fingerprint").value) or None
        insecure = bool(p("insecure_tls").value)
        try:
            if str(p("credentials_env").value):
                raise CredentialsError("credentials_env: a password in the environment stays readable in "
                                       "/proc/<pid>/environ; put it in credentials_file (chmod 600) instead")
            user, password = load_credentials(str(p("credentials_file").value))
            if backend not in ("reolink", "onvif"):
                raise ValueError(f"backend: {backend!r} is not reolink or onvif")
            check_address(address, pin, insecure)
            if path:
                cal = load(path)
            else:
                cal = onvif_default(self.camera_id) if backend == "onvif" else reolink_default(self.camera_id)
        except (CredentialsError, ConfigError, ValueError) as exc:
            self._fatal = str(exc)
            self.get_logger().error(f"cannot drive camera {self.camera_id}: {exc}")
            user, password, cal = "", "", reolink_default(self.camera_id)
        timeout = float(p("request_timeout").value)
        budget = LoginBudget(int(p("login_budget").value))  # one for every client this node makes

        def factory():
            if backend == "onvif":  # WS-Security signs each request: no sessions, no logins to count
                return OnvifClient(address, user, password, timeout=timeout, tls_fingerprint=pin,
                                   insecure_tls=insecure)
            return ReolinkClient(address, user, password, timeout=timeout, tls_fingerprint=pin, insecure_tls=insecure,
                                 login_budget=budget)

        frame = MountFrame(float(p("home_heading").value), bool(p("pan_clockwise").value))
        self.driver = PtzDriver(factory, cal, frame, self._log,
                                Backoff(float(p("backoff_base").value), float(p("backoff_max").value)),
                                auth_retry=float(p("auth_retry").value),
                                session_retry=float(p("session_retry").value), nominal_calibration=not path)
        self._setup_cue()
        self._pub_state = self.create_publisher(PtzState, f"/segame/ptz/{self.camera_id}/state", STATE_QOS)
        self._diagnostics = DiagnosticsPublisher(self)
        if str(p("schedule_source").value) == "parameters":
            self.driver.set_schedule(PanSchedule(float(p("schedule.psi0").value), float(p("schedule.half_sweep").value),
                                              float(p("schedule.period").value), float(p("schedule.epoch").value)))
        else:
            self.create_subscription(SensorMountArray, "/segame/plan/mounts", self._on_mounts, PLAN_QOS)
        control = MutuallyExclusiveCallbackGroup()
        publish = MutuallyExclusiveCallbackGroup()
        if not self._fatal:
            self.create_timer(1.0 / float(p("control_rate").value), self._control, callback_group=control)
        self.create_timer(1.0 / float(p("state_rate").value), self._publish_state, callback_group=publish)
        self.create_timer(1.0, self._publish_diagnostics, callback_group=publish)
        self.get_logger().info(f"camera {self.camera_id}: {backend} at {address}, calibration "
                               f"{path or 'defaults'}, schedule from {p('schedule_source').value}")

    def _declare_cue(self) -> None:
        self.declare_parameter("cue_mode", OFF, _text("cue-to-track: off | on_confirm (docs/tracker.md)"))
        self.declare_parameter("cue_max_time", 15.0, _float("longest cue [s]", 0.5, 3600.0))
        self.declare_parameter("cue_track_timeout", 1.0, _float("a cue ends when its track goes unheard this long "
                                                                "[s]", 0.1, 60.0))
        self.declare_parameter("cue_rest_time", 0.0, _float("least time between two cues [s]; 0 = one sweep period",
                                                            0.0, 3600.0))
        self.declare_parameter("tracks_topic", "/segame/tracks", _text("FusedTrackArray the cue follows"))

    def _setup_cue(self) -> None:
        p = self.get_parameter
        cfg = CueConfig(str(p("cue_mode").value), float(p("cue_max_time").value),
                        float(p("cue_track_timeout").value), float(p("cue_rest_time").value))
        if cfg.mode != OFF:
            self.driver.cue = Cue(self.camera_id, cfg, lambda text: self._log("info", text))
            self.create_subscription(FusedTrackArray, str(p("tracks_topic").value), self._on_tracks, STATE_QOS)

    def _on_tracks(self, msg: FusedTrackArray) -> None:
        cue, sched, now = self.driver.cue, self.driver.schedule, self._now()
        for t in msg.tracks:
            if t.kind == FusedTrack.KIND_FUSED:
                cue.offer(cue_track_from_msg(t), now)
        for track_id in msg.ended:
            cue.track_ended(int(track_id), now, sched.period if sched else 0.0)

    def _log(self, level: str, message: str) -> None:
        # one call site per severity: rclpy refuses a call site whose severity changes between calls
        text = f"{self.camera_id}: {message}"
        if level == "error":
            self.get_logger().error(text)
        elif level == "warn":
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_mounts(self, msg: SensorMountArray) -> None:
        for mount in msg.mounts:
            if mount.sensor_id == self.camera_id:
                s = mount.schedule
                values = (s.psi0, s.half_sweep, s.period)
                if not all(math.isfinite(v) for v in values) or s.period <= 0:
                    self._log("error", f"plan {msg.plan_id}: invalid schedule {values}; keeping the previous one")
                    return
                self.driver.set_schedule(PanSchedule(s.psi0, s.half_sweep, s.period, seconds_from_time(s.epoch),
                                                  msg.plan_id))
                if self.driver.cue is not None:
                    self.driver.cue.set_mount((mount.position.x, mount.position.y, mount.position.z))
                self._log("info", f"plan {msg.plan_id}: psi0 {s.psi0:.3f} rad, half-sweep {s.half_sweep:.3f} rad, "
                                  f"period {s.period:.1f} s, epoch {seconds_from_time(s.epoch):.3f}")
                return
        self._log("warn", f"plan {msg.plan_id} has no mount for sensor_id {self.camera_id!r}")

    def _control(self) -> None:
        self.driver.tick(self._now())

    def _publish_state(self) -> None:
        stamp = self.get_clock().now()
        st = self.driver.state(stamp.nanoseconds * 1e-9)
        if self._fatal:
            st.link, st.detail = LINK_CONFIG_ERROR, self._fatal
        msg = PtzState(header=Header(stamp=stamp.to_msg(), frame_id=self.frame_id),
                       camera_id=self.camera_id, plan_id=st.plan_id, commanded_pan=st.commanded,
                       measured_pan=st.measured if st.measured_valid else 0.0, measured_valid=st.measured_valid,
                       measured_pan_stddev=st.measured_sigma if st.measured_valid else 0.0,
                       tracking_error=st.error if st.measured_valid else 0.0, commanded_rate=st.commanded_rate,
                       link_status=st.link, link_detail=st.detail,
                       calibration_status=CALIBRATION_STATUS[self.driver.check.status],
                       speed_ratio=0.0 if math.isnan(self.driver.check.speed_ratio) else self.driver.check.speed_ratio)
        self._pub_state.publish(msg)

    def _publish_diagnostics(self) -> None:
        st = self.driver.state()
        check = self.driver.check
        level = OK if st.link == LINK_UP and st.reachable and not self._fatal else ERROR
        message = self._fatal or (st.detail if st.reachable else "schedule outside the camera's pan range")
        if check.status == MISMATCH:
            level, message = ERROR, check.message()
        elif check.status == NOMINAL and level == OK:
            level, message = WARN, check.message()
        elif st.too_fast and level == OK:
            level, message = WARN, "the plan pans faster than the camera's fastest calibrated level"
        values = {"link": link_name(LINK_CONFIG_ERROR if self._fatal else st.link), "plan_id": st.plan_id,
                  "tracking_error_deg": f"{math.degrees(st.error):.2f}",
                  "reconnects": max(0, self.driver.connects - 1), "calibration": check.status,
                  "speed_ratio": f"{check.speed_ratio:.3f}"}
        self._diagnostics.publish(diagnostic_status(f"segame/ptz/{self.camera_id}", self.camera_id, level, message,
                                                    values))

    def destroy_node(self) -> None:
        self.driver.close()
        super().destroy_node()


def main(args=None) -> None:
    run_node(PtzDriverNode, threads=3, args=args)


if __name__ == "__main__":
    main()
