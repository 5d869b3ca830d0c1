"""The driver's settings: dataclasses whose fields (default, description, range) the `ptz_driver` node declares
its ROS parameters from, so the node, the core and docs/ptz.md's table agree in one place (no ROS here)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from segame_common.settings import check_settings, setting

from .driver import STOP_DEADLINE


@dataclass(frozen=True)
class DriverSettings:
    camera_id: str = setting("", "camera id = the plan's sensor_id; \"\" = this node's name")
    backend: str = setting("reolink", "reolink (HTTP API) | onvif")
    address: str = setting("http://127.0.0.1:80", "camera base URL, http or https")
    credentials_file: str = setting("", "YAML {username, password}, chmod 600")
    credentials_env: str = setting("", "refused: a password in the environment stays readable in /proc; use "
                                       "credentials_file")
    tls_fingerprint: str = setting("", "sha256 of the camera's certificate (https)")
    insecure_tls: bool = setting(False, "https without pinning (explicit opt-out)")
    calibration_file: str = setting("", "JSON from ptz_calibrate; '' = RLC-823A defaults")
    home_heading: float = setting(0.0, "map heading of camera pan 0 [rad], CCW from +x", -2 * math.pi, 2 * math.pi)
    pan_clockwise: bool = setting(True, "camera pan grows clockwise seen from above")
    frame_id: str = setting("map", "frame of the angles (REP 105)")
    control_rate: float = setting(20.0, "control loop rate [Hz]", 2.0, 100.0)
    state_rate: float = setting(20.0, "PtzState publication rate [Hz]", 10.0, 100.0)
    request_timeout: float = setting(0.5, "total deadline of every camera exchange [s]", 0.05, 10.0)
    stop_deadline: float = setting(STOP_DEADLINE, "at a stop or a lost link, the Stop is sent again while it "
                                                  "fails, this long in all (a tick in flight included) [s]", 0.1, 60.0)
    backoff_base: float = setting(0.5, "first retry delay after a link failure [s]", 0.05, 60.0)
    backoff_max: float = setting(30.0, "longest retry delay [s]", 0.1, 600.0)
    auth_retry: float = setting(60.0, "wait after a rejected password or lockout [s]", 1.0, 3600.0)
    session_retry: float = setting(15.0, "least wait when the camera's sessions are all taken (-5) [s]", 0.5,
                                   3600.0)
    login_budget: int = setting(4, "login attempts allowed per minute (Reolink), across reconnects; the camera "
                                   "locks out (-105) after about 6, counting every client's; one is kept for a "
                                   "Stop", 2, 30)
    schedule_source: str = setting("plan", "plan (/segame/plan/mounts) | parameters")

    def __post_init__(self) -> None:
        check_settings(self)


@dataclass(frozen=True)
class ScheduleSettings:
    """`schedule.*`: the sweep when `schedule_source` is parameters (segame_common.pan_schedule)."""

    psi0: float = setting(0.0, "sweep centre [rad], map frame", -2 * math.pi, 2 * math.pi)
    half_sweep: float = setting(0.5, "signed half-sweep [rad]", -math.pi, math.pi)
    period: float = setting(36.0, "sweep period [s]", 0.1, 3600.0)
    epoch: float = setting(0.0, "UTC time the sweep is phased from [s]", 0.0, 1e10)

    def __post_init__(self) -> None:
        check_settings(self)
