"""A Crazyflie 2.1 through cflib (its `udp://host:port` link: one CRTP packet per datagram), without ROS, with
the methods the flight core calls on any vehicle.

- cflib connects (platform version, the log and parameter TOCs, every parameter read) and is asked again,
  link closed and reopened, when that has not finished within CONNECT_DEADLINE;
- logging: two blocks at 20 ms (stateEstimate.x/y/z/vx/vy/vz; stabilizer.roll/pitch/yaw, pm.vbat,
  supervisor.info): the truth at 50 Hz;
- the generic commander: FULL_STATE setpoints (position, velocity feed-forward; int16 mm, so within
  +-32.767 m of the Crazyflie's origin), and NOTIFY_SETPOINT_STOP before a high-level command;
- the high-level commander, which flies on board without the link: GO_TO to hold, LAND to land, GO_TO home
  then LAND to return;
- `set_parameter` for the position controller's limits (posCtlPid.xyVelMax), as a pilot sets them.
cflib's UDP link assumes a lossless one (a simulator on the same host) and never resends; a radio link
drops packets, so the driver is told to resend what expects an answer, as cflib's radio driver is.
The Crazyflie's frame is x, y, z up from its origin, axes along the map's (`local.origin` is its map
position; no NED here). Its firmware's commander watchdog levels it 0.5 s after the last setpoint and cuts
the motors after 2 s: a lost link is a fall unless a high-level command was sent before (docs/redteam.md).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from urllib.parse import urlparse

import cflib.crtp
import numpy as np
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from scipy.spatial.transform import Rotation

from .frames import LocalFrame
from .vehicle import FOLLOW, HOLD, LAND, OTHER, RETURN, ClockOffset, Telemetry, TruthSample

STATE_BLOCK = ["stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stateEstimate.vx", "stateEstimate.vy",
               "stateEstimate.vz"]
STATUS_BLOCK = ["stabilizer.roll", "stabilizer.pitch", "stabilizer.yaw", "pm.vbat", "supervisor.info"]
LOG_PERIOD_MS = 20  # 50 Hz
CONNECT_DEADLINE = 5.0  # [s] for cflib's whole connection set-up
HANDOVER_COPIES = 3
INT16_MAX_M = 32.767
BATTERY_EMPTY, BATTERY_FULL = 3.0, 4.2  # [V] one LiPo cell
# the TOCs are fetched on every connection on purpose (no cache directory): cflib warns on each
logging.getLogger("cflib.crazyflie.toccache").setLevel(logging.ERROR)
_drivers = threading.Lock()


def _init_drivers() -> None:
    """cflib's link drivers, registered once per process (each call appends them again)."""
    with _drivers:
        if not cflib.crtp.CLASSES:
            cflib.crtp.init_drivers()


class CrazyflieError(RuntimeError):
    pass


class CrazyflieVehicle:
    """One Crazyflie at `url` (udp://127.0.0.1:19850)."""

    def __init__(self, url: str, local: LocalFrame, on_truth: Callable[[TruthSample], None] | None = None) -> None:
        parsed = urlparse(url)
        if parsed.scheme != "udp" or not parsed.hostname or not parsed.port:
            raise ValueError(f"url: {url!r} is not udp://host:port")
        _init_drivers()
        self.url, self.local, self.on_truth = url, local, on_truth
        self._lock = threading.Lock()
        self._telemetry = Telemetry(mode=OTHER, mode_name="crazyflie: connecting")
        self._values: dict[str, float] = {}
        self._clock = ClockOffset()
        self._stop = threading.Event()
        self._connected = threading.Event()
        self._mode = OTHER
        self._home: np.ndarray | None = None
        self._land_at = math.inf  # [s] monotonic: RETURN lands when its move is over
        self._cf = Crazyflie(rw_cache=None)
        self._cf.packet_received.add_callback(self._on_packet)
        self._cf.fully_connected.add_callback(lambda uri: self._connected.set())
        self._connector = threading.Thread(target=self._connect, daemon=True, name="cflib-connect")
        self._connector.start()

    # ---- link ----------------------------------------------------------------------------------------------
    def _connect(self) -> None:
        while not self._stop.is_set():
            self._connected.clear()
            self._cf.open_link(self.url)
            if self._cf.link is not None:
                self._cf.link.needs_resending = True
            if self._connected.wait(CONNECT_DEADLINE):
                break
            self._cf.close_link()  # on the ground: its zero-thrust setpoint is harmless
            self._note(f"crazyflie: no connection within {CONNECT_DEADLINE:g} s, trying again")
        if not self._stop.is_set():
            self._start_logging()

    def _start_logging(self) -> None:
        try:
            for name, variables in (("state", STATE_BLOCK), ("status", STATUS_BLOCK)):
                config = LogConfig(name, period_in_ms=LOG_PERIOD_MS)
                for variable in variables:
                    config.add_variable(variable)
                self._cf.log.add_config(config)
                config.data_received_cb.add_callback(self._on_log_data)
                config.start()
            self._note("crazyflie")
        except (KeyError, AttributeError) as exc:  # a variable missing from the TOC, or the link went away
            self._note(f"crazyflie: logging not set up: {exc}")

    def _note(self, mode_name: str) -> None:
        with self._lock:
            self._telemetry.mode_name = mode_name

    def close(self) -> None:
        """Leave the Crazyflie flying what it was last given: cflib's close_link sends a zero-thrust setpoint
        first, which stops the motors, so in the air only the link is closed."""
        self._stop.set()
        self._connected.set()
        self._connector.join(timeout=CONNECT_DEADLINE + 2.0)
        tel = self.telemetry()
        if tel.landed is False and self._cf.link is not None:
            link, self._cf.link = self._cf.link, None
            link.close()
        self._cf.close_link()

    def _on_packet(self, _packet) -> None:
        with self._lock:
            self._telemetry.heard_at = time.time()
        self._land_when_returned()

    def _land_when_returned(self) -> None:
        """RETURN's second half: land over home once the move there is over (the mode stays RETURN)."""
        if time.monotonic() >= self._land_at:
            self._land_at = math.inf
            tel = self.telemetry()
            height = tel.truth.position[2] - self.local.origin[2] if tel.truth is not None else 1.0
            self._hand_over(lambda hl: hl.land(0.0, max(float(height) / 0.5, 1.0), yaw=None))

    # ---- logging -------------------------------------------------------------------------------------------
    def _on_log_data(self, stamp_ms: int, data: dict, config: LogConfig) -> None:
        arrival = time.time()
        self._values.update(data)
        if config.name == "status":
            self._on_status()
        else:
            self._on_state(stamp_ms, arrival)

    def _on_status(self) -> None:
        v = self._values
        info = int(v["supervisor.info"])
        with self._lock:
            t = self._telemetry
            t.armed = bool(info & 0b10)
            t.landed = not bool(info & 0b10000)
            t.battery_pct = 100.0 * min(max((v["pm.vbat"] - BATTERY_EMPTY) / (BATTERY_FULL - BATTERY_EMPTY), 0.0), 1.0)

    def _on_state(self, stamp_ms: int, arrival: float) -> None:
        v = self._values
        p = np.array([v["stateEstimate.x"], v["stateEstimate.y"], v["stateEstimate.z"]], dtype=float)
        vel = np.array([v["stateEstimate.vx"], v["stateEstimate.vy"], v["stateEstimate.vz"]], dtype=float)
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(vel))):
            return
        # stabilizer.pitch is nose-up positive in the Crazyflie's log (the opposite of the body's y rotation)
        angles = [math.radians(v.get("stabilizer.yaw", 0.0)), -math.radians(v.get("stabilizer.pitch", 0.0)),
                  math.radians(v.get("stabilizer.roll", 0.0))]
        sample = TruthSample(t=self._clock.stamp(stamp_ms, arrival), position=p + np.asarray(self.local.origin),
                             velocity=vel, orientation=Rotation.from_euler("ZYX", angles).as_quat(), boot_ms=stamp_ms)
        with self._lock:
            self._telemetry.truth = sample
        if self.on_truth is not None:
            self.on_truth(sample)

    # ---- the flight core's vehicle interface ---------------------------------------------------------------
    def telemetry(self) -> Telemetry:
        with self._lock:
            t = self._telemetry
            return Telemetry(t.heard_at, t.armed, self._mode, t.mode_name, t.battery_pct, t.landed, t.truth, {})

    def needs_setpoints_before_follow(self) -> bool:
        return False

    def needs_takeoff_command(self) -> bool:
        return False

    def first_item_is_home(self) -> bool:
        return False

    def set_parameter(self, name: str, value: float) -> None:
        """A firmware parameter (e.g. posCtlPid.xyVelMax), once connected; CrazyflieError otherwise."""
        if not self._connected.wait(CONNECT_DEADLINE) or self._stop.is_set():
            raise CrazyflieError(f"{name}: not connected to {self.url}")
        self._cf.param.set_value(name, value)

    def arm(self) -> None:
        self._cf.supervisor.send_arming_request(True)

    def _crazyflie_frame(self, p_map) -> np.ndarray:
        return np.asarray(p_map, dtype=float) - np.asarray(self.local.origin)

    def request_mode(self, mode: str) -> None:
        """FOLLOW takes setpoints; HOLD, LAND and RETURN hand the vehicle to the on-board high-level commander."""
        tel = self.telemetry()
        here = self._crazyflie_frame(tel.truth.position) if tel.truth is not None else np.zeros(3)
        self._land_at = math.inf
        if mode == FOLLOW:
            self._mode = FOLLOW
            if self._home is None:
                self._home = here.copy()
            return
        if mode == HOLD:
            self._hand_over(lambda hl: hl.go_to(*here, 0.0, 1.0))
        elif mode == LAND:
            self._hand_over(lambda hl: hl.land(0.0, max(float(here[2]) / 0.5, 1.0), yaw=None))
        elif mode == RETURN:
            home = self._home if self._home is not None else np.zeros(3)
            goal = np.array([home[0], home[1], here[2]])
            duration = max(float(np.linalg.norm(goal - here)) / 0.5, 1.0)
            self._hand_over(lambda hl: hl.go_to(*goal, 0.0, duration))
            self._land_at = time.monotonic() + duration + 0.5
        self._mode = mode

    def _hand_over(self, command: Callable) -> None:
        """The high-level command, then NOTIFY_SETPOINT_STOP (the low-level stream yields to it), each sent
        HANDOVER_COPIES times: neither is answered, so cflib never resends them, and a stop without the
        command that follows it leaves the Crazyflie with no setpoint at all, which stops its motors."""
        for _ in range(HANDOVER_COPIES):
            command(self._cf.high_level_commander)
        for _ in range(HANDOVER_COPIES):
            self._cf.commander.send_notify_setpoint_stop()

    def send_setpoint(self, position, velocity, yaw: float = math.nan) -> None:
        """FULL_STATE: position [mm] and velocity [mm/s] as int16, level attitude, no rates."""
        if self._mode != FOLLOW:
            return
        p, v = self._crazyflie_frame(position), np.asarray(velocity, dtype=float)
        if np.any(np.abs(p) > INT16_MAX_M) or np.any(np.abs(v) > INT16_MAX_M):
            raise ValueError(f"setpoint {np.round(p, 2).tolist()} is beyond +-{INT16_MAX_M} m of the Crazyflie's "
                             "origin (FULL_STATE carries int16 millimetres)")
        self._cf.commander.send_full_state_setpoint(p.tolist(), v.tolist(), [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0],
                                                    0.0, 0.0, 0.0)
