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
from segame_common.parameters import declare_settings, read_only_text, read_settings
from segame_common.qos import PLAN_QOS, STATE_QOS
from segame_common.time_conversions import seconds_from_time, time_from_seconds
from segame_msgs.msg import FusedTrackArray, PtzState, SensorMountArray
from std_msgs.msg import Header

from .calibration import load, onvif_default, reolink_default
from .calibration_check import CONFIRMED, MISMATCH, NOMINAL, UNCHECKED
from .camera import ConfigError
from .cue import OFF, Cue, CueConfig, cue_track_from_msg
from .driver import MountFrame, PtzDriver
from .link import check_address
from .onvif import OnvifClient
from .reolink import LoginBudget, ReolinkClient
from .settings import DriverSettings, ScheduleSettings

CALIBRATION_STATUS = {UNCHECKED: PtzState.CALIBRATION_UNCHECKED, CONFIRMED: PtzState.CALIBRATION_CONFIRMED,
                      NOMINAL: PtzState.CALIBRATION_NOMINAL, MISMATCH: PtzState.CALIBRATION_MISMATCH}


class PtzDriverNode(Node):
    def __init__(self) -> None:
        super().__init__("ptz_driver")
        self._declare()
        cfg = read_settings(self, DriverSettings)
        self.camera_id = cfg.camera_id or self.get_name()
        self.frame_id = cfg.frame_id
        self._fatal = ""
        backend, path, address = cfg.backend, cfg.calibration_file, cfg.address
        pin = cfg.tls_fingerprint or None
        insecure = cfg.insecure_tls
        try:
            if cfg.credentials_env:
                raise CredentialsError("credentials_env: a password in the environment stays readable in "
                                       "/proc/<pid>/environ; put it in credentials_file (chmod 600) instead")
            user, password = load_credentials(cfg.credentials_file)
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
        timeout = cfg.request_timeout
        budget = LoginBudget(cfg.login_budget)  # one for every client this node makes

        def factory():
            if backend == "onvif":  # WS-Security signs each request: no sessions, no logins to count
                return OnvifClient(address, user, password, timeout=timeout, tls_fingerprint=pin,
                                   insecure_tls=insecure)
            return ReolinkClient(address, user, password, timeout=timeout, tls_fingerprint=pin, insecure_tls=insecure,
                                 login_budget=budget)

        frame = MountFrame(cfg.home_heading, cfg.pan_clockwise)
        self.driver = PtzDriver(factory, cal, frame, self._log, Backoff(cfg.backoff_base, cfg.backoff_max),
                                auth_retry=cfg.auth_retry, session_retry=cfg.session_retry,
                                nominal_calibration=not path, clock=self._now, stop_deadline=cfg.stop_deadline)
        self._setup_cue()
        self._pub_state = self.create_publisher(PtzState, f"/segame/ptz/{self.camera_id}/state", STATE_QOS)
        self._diagnostics = DiagnosticsPublisher(self)
        if cfg.schedule_source == "parameters":
            sched = read_settings(self, ScheduleSettings, "schedule.")
            self.driver.set_schedule(PanSchedule(sched.psi0, sched.half_sweep, sched.period, sched.epoch))
        else:
            self.create_subscription(SensorMountArray, "/segame/plan/mounts", self._on_mounts, PLAN_QOS)
        control = MutuallyExclusiveCallbackGroup()
        publish = MutuallyExclusiveCallbackGroup()
        if not self._fatal:
            self.create_timer(1.0 / cfg.control_rate, self._control, callback_group=control)
            # one-shot, armed by a tick whose turn's Stop falls before the next tick (driver.stop_at)
            self._stop_timer = self.create_timer(1.0, self._timed_stop, callback_group=control, autostart=False)
            self.driver.control_period = 1.0 / cfg.control_rate
        self.create_timer(1.0 / cfg.state_rate, self._publish_state, callback_group=publish)
        self.create_timer(1.0, self._publish_diagnostics, callback_group=publish)
        self.get_logger().info(f"camera {self.camera_id}: {backend} at {address}, calibration "
                               f"{path or 'defaults'}, schedule from {cfg.schedule_source}")

    def _declare(self) -> None:
        """Every parameter, from the core's settings dataclasses (segame_common.parameter_docs reads this)."""
        declare_settings(self, DriverSettings)
        declare_settings(self, ScheduleSettings, "schedule.")
        declare_settings(self, CueConfig, "cue_")
        self.declare_parameter("tracks_topic", "/segame/tracks", read_only_text("FusedTrackArray the cue follows"))

    def _setup_cue(self) -> None:
        cfg = read_settings(self, CueConfig, "cue_")
        if cfg.mode != OFF:
            self.driver.cue = Cue(self.camera_id, cfg, lambda text: self._log("info", text))
            self.create_subscription(FusedTrackArray, str(self.get_parameter("tracks_topic").value),
                                     self._on_tracks, STATE_QOS)

    def _on_tracks(self, msg: FusedTrackArray) -> None:
        cue, sched, now = self.driver.cue, self.driver.schedule, self._now()
        for t in msg.tracks:  # a ray carries on a cue only (cue.py)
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
        self._stop_timer.cancel()
        self.driver.tick(self._now())
        if self.driver.stop_at is not None:
            self._stop_timer.timer_period_ns = max(int((self.driver.stop_at - self._now()) * 1e9), 1)
            self._stop_timer.reset()

    def _timed_stop(self) -> None:
        self._stop_timer.cancel()
        self.driver.timed_stop(self._now())

    def _publish_state(self) -> None:
        st = self.driver.state(self._now(), at_reading=True)
        if self._fatal:
            st.link, st.detail = LINK_CONFIG_ERROR, self._fatal
        # stamped at the reading's instant while a pan is measured (PtzState.msg: the time of the measurement)
        stamp = time_from_seconds(st.measured_at) if st.measured_valid else self.get_clock().now().to_msg()
        msg = PtzState(header=Header(stamp=stamp, frame_id=self.frame_id),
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
        check, last_timed = self.driver.check, self.driver.last_timed_stop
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
                  "reconnects": max(0, self.driver.connects - 1), "resends": self.driver.stall.resends,
                  # the turn's Stops sent between two ticks, and the instant the last was planned for [s, UTC]
                  "timed_stops": self.driver.timed_stops,
                  "last_timed_stop": "" if last_timed is None else f"{last_timed:.6f}",
                  "timed_stops_late": self.driver.late_timed_stops,  # sent by the tick after it: the timer late
                  "calibration": check.status,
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
