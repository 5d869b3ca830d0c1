"""`fake_vehicle`: a multirotor autopilot on 127.0.0.1 that speaks MAVLink 2 over UDP, for the red team's tests.

Written from the MAVLink common message set and the two autopilots' documented behaviour, not from any
client of it. It listens on one UDP port and sends to whoever last sent it a packet (ArduPilot SITL's
server mode). What it does, as the autopilots do:
- HEARTBEAT at 1 Hz (type quadrotor, autopilot PX4 or ArduPilotMega, base_mode with CUSTOM_MODE_ENABLED
  and SAFETY_ARMED, custom_mode in the flavour's encoding: PX4 main mode << 16 | sub mode << 24;
  ArduCopter's mode number); SYS_STATUS (battery), EXTENDED_SYS_STATE (landed state), HOME_POSITION and
  SYSTEM_TIME at 1 Hz; LOCAL_POSITION_NED, GLOBAL_POSITION_INT and ATTITUDE at `telemetry_rate` (PX4) or
  at the interval a ground station asks for (ArduPilot sends none before it is asked; PX4 takes it too).
- COMMAND_LONG: DO_SET_MODE (176), COMPONENT_ARM_DISARM (400), NAV_TAKEOFF (22), NAV_LAND (21),
  NAV_RETURN_TO_LAUNCH (20), SET_MESSAGE_INTERVAL (511); each answered with COMMAND_ACK. SET_MODE (11) too.
- PX4 flavour: OFFBOARD is refused unless setpoints arrived in the last 0.5 s; in OFFBOARD, no setpoint for
  COM_OF_LOSS_T (1 s) falls back to AUTO.LOITER. ArduPilot flavour: GUIDED ignores setpoints until a
  NAV_TAKEOFF has lifted it; a target not renewed for GUID_TIMEOUT (3 s) stops the vehicle where it is.
- Arming checks: the battery above `arm_min_battery`, not in LAND or RTL, a flavour-armable mode; a vehicle
  armed on the ground that has not taken off disarms after 10 s (COM_DISARM_PRFLT, DISARM_DELAY), and
  after landing it disarms after 2 s.
- GCS heartbeat lost for `gcs_timeout`: LAND (the datalink-loss failsafe configured to land).
  Battery below 10 %: LAND.
- The mission protocol (MISSION_COUNT / MISSION_REQUEST_INT / MISSION_ITEM_INT / MISSION_ACK, with
  re-requests after 0.5 s, 5 tries; MISSION_REQUEST_LIST for read-back). ArduPilot keeps item 0 as home
  and answers it with the home position; PX4 refuses MAV_FRAME_LOCAL_NED items (UNSUPPORTED_FRAME).
- Kinematics (fixed 10 ms steps on the wall clock): position loop with velocity feed-forward, velocity loop
  with an integrator, horizontal and vertical speed limits, an acceleration limit, wind through linear
  drag, Gaussian noise on the reported position. Truth (no noise) to a CSV at 50 Hz.
Faults (times after the first arming): packet loss both ways (`loss`), link drops (`link_drop
START:SECONDS`, nothing in or out), gusts beyond the vehicle's authority (`gust
START:SECONDS:NORTH:EAST`), the first `reject_modes` mode changes refused, every `rerequest_every`-th
mission item ignored once (so it is re-requested).
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import random
import socket
import sys
import time
from dataclasses import dataclass, field

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mav  # noqa: E402

DT = 0.01  # [s] integration step
TRUTH_PERIOD = 0.02  # [s]
PX4, ARDUPILOT = "px4", "ardupilot"
# PX4 main modes (px4_custom_mode.h) and AUTO sub modes
PX4_POSCTL, PX4_AUTO, PX4_OFFBOARD = 3, 4, 6
PX4_AUTO_TAKEOFF, PX4_AUTO_LOITER, PX4_AUTO_MISSION, PX4_AUTO_RTL, PX4_AUTO_LAND = 2, 3, 4, 5, 6
# ArduCopter mode numbers
AC_STABILIZE, AC_AUTO, AC_GUIDED, AC_LOITER, AC_RTL, AC_LAND, AC_BRAKE = 0, 3, 4, 5, 6, 9, 17
# the fake's own behaviour names, one per way the vehicle can be steered
TRACK, HOLD, LAND, RTL, TAKEOFF, IDLE = "track", "hold", "land", "rtl", "takeoff", "idle"
EARTH_A, EARTH_F = 6378137.0, 1.0 / 298.257223563
MISSION_RETRY, MISSION_TRIES = 0.5, 5
STREAMS = {32: "local_position", 33: "global_position", 30: "attitude"}  # message id -> its builder


def mode_name(flavour: str, custom: int) -> str:
    if flavour == PX4:
        main, sub = (custom >> 16) & 0xFF, (custom >> 24) & 0xFF
        if main == PX4_AUTO:
            return {PX4_AUTO_TAKEOFF: "AUTO.TAKEOFF", PX4_AUTO_LOITER: "AUTO.LOITER", PX4_AUTO_MISSION: "AUTO.MISSION",
                    PX4_AUTO_RTL: "AUTO.RTL", PX4_AUTO_LAND: "AUTO.LAND"}.get(sub, f"AUTO.{sub}")
        return {PX4_POSCTL: "POSCTL", PX4_OFFBOARD: "OFFBOARD"}.get(main, f"MAIN{main}")
    return {AC_STABILIZE: "STABILIZE", AC_AUTO: "AUTO", AC_GUIDED: "GUIDED", AC_LOITER: "LOITER", AC_RTL: "RTL",
            AC_LAND: "LAND", AC_BRAKE: "BRAKE"}.get(custom, f"MODE{custom}")


def px4_mode(main: int, sub: int = 0) -> int:
    return (main << 16) | (sub << 24)


@dataclass
class Config:
    port: int = 0
    flavour: str = PX4
    home: tuple[float, float, float] = (52.0, 4.0, 10.0)  # lat [deg], lon [deg], alt AMSL [m]
    max_speed: float = 5.0  # [m/s] horizontal
    max_climb: float = 2.0  # [m/s]
    max_accel: float = 4.0  # [m/s^2]
    wind: tuple[float, float] = (0.0, 0.0)  # [m/s] north, east
    noise: float = 0.02  # [m] reported position sigma
    loss: float = 0.0
    # faults in time after the first arming (a flight's own clock, whenever the ground station connected)
    link_drops: list[tuple[float, float]] = field(default_factory=list)  # (start [s], duration [s])
    gusts: list[tuple[float, float, float, float]] = field(default_factory=list)  # start, duration [s], north, east
    reject_modes: int = 0
    rerequest_every: int = 0
    battery_seconds: float = 900.0  # flight time from full [s]
    battery_start: float = 100.0  # [%]
    arm_min_battery: float = 20.0  # [%]
    gcs_timeout: float = 5.0  # [s]
    telemetry_rate: float = 25.0  # [Hz]
    truth_log: str = ""
    seed: int = 0


class FakeVehicle:
    """The autopilot's state and its MAVLink side; `run` serves until stopped."""

    def __init__(self, cfg: Config) -> None:
        self.cfg = cfg
        self.rng = random.Random(cfg.seed)
        self.noise_rng = np.random.default_rng(cfg.seed)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", cfg.port))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.peer: tuple[str, int] | None = None
        self.link = mav.MAVLink(None, srcSystem=1, srcComponent=1)
        self.link.robust_parsing = True
        self.boot = time.monotonic()
        self.p = np.zeros(3)  # NED [m] from home
        self.v = np.zeros(3)
        self.integral = np.zeros(3)
        self.armed = False
        self.landed = True
        self.took_off = False
        self.behaviour = IDLE
        self.custom_mode = px4_mode(PX4_POSCTL) if cfg.flavour == PX4 else AC_LOITER
        self.target = np.zeros(3)
        self.target_v = np.zeros(3)
        self.setpoint_at = -math.inf  # [s after boot]
        self.hold_at = np.zeros(3)
        self.armed_at = 0.0
        self.first_armed_at = math.inf
        self.landed_since = 0.0
        self.battery = cfg.battery_start
        self.gcs_seen = -math.inf
        self.mode_rejections_left = cfg.reject_modes
        self.mission: list = []
        self.upload: dict | None = None  # count, next seq, last request time, tries, ignored seqs
        self.download_count = 0
        # PX4 streams its telemetry to a ground station by default; ArduPilot sends it when asked (SRx_ or
        # SET_MESSAGE_INTERVAL), so its default is off
        self.default_period = 1.0 / cfg.telemetry_rate if cfg.flavour == PX4 else math.inf
        self.stream_period = {key: self.default_period for key in STREAMS}
        self.stream_due = {key: 0.0 for key in STREAMS}
        self.truth = None
        if cfg.truth_log:
            self.truth_file = open(cfg.truth_log, "w", newline="")
            self.truth = csv.writer(self.truth_file)
            self.truth.writerow(["time_s", "boot_ms", "north_m", "east_m", "down_m", "vn_m_s", "ve_m_s", "vd_m_s",
                                 "mode", "armed", "battery_pct"])

    # ---- time and link -------------------------------------------------------------------------------------
    def now(self) -> float:
        return time.monotonic() - self.boot

    def link_down(self, t: float) -> bool:
        t -= self.first_armed_at
        return any(start <= t < start + length for start, length in self.cfg.link_drops)

    def send(self, msg) -> None:
        if self.peer is None or self.link_down(self.now()) or self.rng.random() < self.cfg.loss:
            return
        try:
            self.sock.sendto(msg.pack(self.link), self.peer)
        except OSError:
            pass

    def log(self, text: str) -> None:
        print(f"fake_vehicle: t={self.now():.2f} {text}", flush=True)

    def receive(self) -> None:
        while True:
            try:
                data, addr = self.sock.recvfrom(2048)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            if self.link_down(self.now()) or self.rng.random() < self.cfg.loss:
                continue
            self.peer = addr
            try:
                messages = self.link.parse_buffer(data) or []
            except mav.MAVError:
                continue
            for msg in messages:
                self.handle(msg)

    # ---- messages in ---------------------------------------------------------------------------------------
    def handle(self, msg) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.type == mav.MAV_TYPE_GCS:
                self.gcs_seen = self.now()
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self.on_setpoint(msg)
        elif kind == "COMMAND_LONG":
            result = self.on_command(msg)
            self.send(mav.MAVLink_command_ack_message(msg.command, result, 0, 0, msg.get_srcSystem(),
                                                      msg.get_srcComponent()))
        elif kind == "SET_MODE":
            self.set_mode(msg.custom_mode)
        elif kind == "MISSION_COUNT":
            self.on_mission_count(msg)
        elif kind == "MISSION_ITEM_INT":
            self.on_mission_item(msg)
        elif kind == "MISSION_REQUEST_LIST":
            self.download_count = len(self.mission)
            self.send(mav.MAVLink_mission_count_message(msg.get_srcSystem(), msg.get_srcComponent(),
                                                        len(self.mission), 0))
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self.on_mission_request(msg)
        elif kind == "MISSION_ACK":
            pass

    def on_setpoint(self, msg) -> None:
        if msg.coordinate_frame != mav.MAV_FRAME_LOCAL_NED:
            return
        mask = msg.type_mask
        values = [msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz]
        if not all(math.isfinite(x) for x in values):
            return
        self.setpoint_at = self.now()
        if self.cfg.flavour == ARDUPILOT and not self.took_off:
            return  # GUIDED: a target on the ground is ignored until NAV_TAKEOFF has lifted the vehicle
        pos_ignored = mask & 0b111 == 0b111
        vel_ignored = mask & 0b111000 == 0b111000
        self.target = self.p.copy() if pos_ignored else np.array(values[:3])
        self.target_v = np.zeros(3) if vel_ignored else np.array(values[3:])
        if self.in_follow_mode() and self.behaviour in (TRACK, HOLD, IDLE, TAKEOFF):
            self.behaviour = TRACK

    def in_follow_mode(self) -> bool:
        if self.cfg.flavour == PX4:
            return (self.custom_mode >> 16) & 0xFF == PX4_OFFBOARD
        return self.custom_mode == AC_GUIDED

    def on_command(self, msg) -> int:
        c = msg.command
        if c == mav.MAV_CMD_DO_SET_MODE:
            if not int(msg.param1) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                return mav.MAV_RESULT_UNSUPPORTED
            custom = px4_mode(int(msg.param2), int(msg.param3)) if self.cfg.flavour == PX4 else int(msg.param2)
            return self.set_mode(custom)
        if c == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            return self.arm() if msg.param1 == 1.0 else self.disarm(forced=msg.param2 == 21196.0)
        if c == mav.MAV_CMD_NAV_TAKEOFF:
            return self.takeoff(msg.param7)
        if c == mav.MAV_CMD_NAV_LAND:
            return self.set_mode(self.flavour_mode(LAND))
        if c == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            return self.set_interval(msg.param1, msg.param2)
        if c == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return self.set_mode(self.flavour_mode(RTL))
        return mav.MAV_RESULT_UNSUPPORTED

    def flavour_mode(self, behaviour: str) -> int:
        if self.cfg.flavour == PX4:
            sub = {HOLD: PX4_AUTO_LOITER, LAND: PX4_AUTO_LAND, RTL: PX4_AUTO_RTL, TAKEOFF: PX4_AUTO_TAKEOFF}[behaviour]
            return px4_mode(PX4_AUTO, sub)
        return {HOLD: AC_BRAKE, LAND: AC_LAND, RTL: AC_RTL, TAKEOFF: AC_GUIDED}[behaviour]

    def set_mode(self, custom: int) -> int:
        name = mode_name(self.cfg.flavour, custom)
        known = not name.startswith(("MAIN", "MODE", "AUTO.")) or name in (
            "AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.RTL", "AUTO.LAND", "AUTO.MISSION")
        if not known:
            return mav.MAV_RESULT_UNSUPPORTED
        if self.mode_rejections_left > 0:
            self.mode_rejections_left -= 1
            self.log(f"mode {name} rejected (fault)")
            return mav.MAV_RESULT_TEMPORARILY_REJECTED
        if name == "OFFBOARD" and self.now() - self.setpoint_at > 0.5:
            self.log("mode OFFBOARD rejected: no setpoint stream")
            return mav.MAV_RESULT_TEMPORARILY_REJECTED
        self.enter(custom)
        return mav.MAV_RESULT_ACCEPTED

    def enter(self, custom: int) -> None:
        name = mode_name(self.cfg.flavour, custom)
        if custom != self.custom_mode:
            self.log(f"mode {mode_name(self.cfg.flavour, self.custom_mode)} -> {name}")
        self.custom_mode = custom
        self.hold_at = self.p.copy()
        if name in ("AUTO.LAND", "LAND"):
            self.behaviour = LAND if not self.landed else IDLE
        elif name in ("AUTO.RTL", "RTL"):
            self.behaviour = RTL if not self.landed else IDLE
        elif name in ("AUTO.LOITER", "BRAKE", "LOITER", "POSCTL"):
            self.behaviour = HOLD if not self.landed else IDLE
        elif name == "AUTO.TAKEOFF":
            self.behaviour = TAKEOFF
        elif name in ("OFFBOARD", "GUIDED"):
            self.behaviour = HOLD if not self.landed else IDLE
            self.target, self.target_v = self.p.copy(), np.zeros(3)

    def arm(self) -> int:
        name = mode_name(self.cfg.flavour, self.custom_mode)
        if self.armed:
            return mav.MAV_RESULT_ACCEPTED
        if self.battery < self.cfg.arm_min_battery:
            self.log(f"arming refused: battery {self.battery:.0f} %")
            return mav.MAV_RESULT_DENIED
        if name in ("AUTO.LAND", "LAND", "AUTO.RTL", "RTL"):
            self.log(f"arming refused in {name}")
            return mav.MAV_RESULT_DENIED
        self.armed, self.armed_at, self.took_off = True, self.now(), False
        self.first_armed_at = min(self.first_armed_at, self.armed_at)
        self.log(f"armed in {name}")
        return mav.MAV_RESULT_ACCEPTED

    def disarm(self, forced: bool = False) -> int:
        if self.armed and not self.landed and not forced:
            return mav.MAV_RESULT_DENIED
        if self.armed:
            self.log("disarmed")
        self.armed, self.behaviour = False, IDLE
        return mav.MAV_RESULT_ACCEPTED

    def takeoff(self, altitude: float) -> int:
        if not self.armed or not math.isfinite(altitude) or altitude <= 0.0:
            return mav.MAV_RESULT_DENIED
        self.target, self.target_v = np.array([self.p[0], self.p[1], -altitude]), np.zeros(3)
        if self.cfg.flavour == PX4:
            self.enter(self.flavour_mode(TAKEOFF))
            self.target = np.array([self.p[0], self.p[1], -altitude])
        self.behaviour, self.took_off, self.landed = TAKEOFF, True, False
        self.log(f"taking off to {altitude:.1f} m")
        return mav.MAV_RESULT_ACCEPTED

    # ---- mission protocol ----------------------------------------------------------------------------------
    def on_mission_count(self, msg) -> None:
        if msg.mission_type != mav.MAV_MISSION_TYPE_MISSION:
            self.send(mav.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(),
                                                      mav.MAV_MISSION_UNSUPPORTED, msg.mission_type))
            return
        self.upload = {"count": msg.count, "items": [], "asked": -math.inf, "tries": 0, "ignored": set(),
                       "gcs": (msg.get_srcSystem(), msg.get_srcComponent())}
        if msg.count == 0:
            self.mission, self.upload = [], None
            self.send(mav.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(),
                                                      mav.MAV_MISSION_ACCEPTED, 0))
            return
        self.request_next()

    def request_next(self) -> None:
        up = self.upload
        seq = len(up["items"])
        up["asked"], up["tries"] = self.now(), up["tries"] + 1
        self.send(mav.MAVLink_mission_request_int_message(*up["gcs"], seq, 0))

    def on_mission_item(self, msg) -> None:
        up = self.upload
        if up is None and self.mission and msg.seq == len(self.mission) - 1:
            # the last item again: our MISSION_ACK was lost and the GCS resent it; answer it again, as autopilots do
            self.send(mav.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(),
                                                      mav.MAV_MISSION_ACCEPTED, 0))
            return
        if up is None or msg.seq != len(up["items"]):
            return
        every = self.cfg.rerequest_every
        if every and msg.seq % every == every - 1 and msg.seq not in up["ignored"]:
            up["ignored"].add(msg.seq)  # fault: this item "lost" once, so it is re-requested
            return
        if self.cfg.flavour == PX4 and msg.frame == mav.MAV_FRAME_LOCAL_NED:
            self.send(mav.MAVLink_mission_ack_message(*up["gcs"], mav.MAV_MISSION_UNSUPPORTED_FRAME, 0))
            self.log(f"mission refused: item {msg.seq} in MAV_FRAME_LOCAL_NED")
            self.upload = None
            return
        up["items"].append(msg)
        up["tries"] = 0
        if len(up["items"]) == up["count"]:
            self.mission, self.upload = up["items"], None
            self.send(mav.MAVLink_mission_ack_message(*up["gcs"], mav.MAV_MISSION_ACCEPTED, 0))
            self.log(f"mission of {len(self.mission)} items accepted")
        else:
            self.request_next()

    def mission_timeouts(self) -> None:
        up = self.upload
        if up is None or self.now() - up["asked"] < MISSION_RETRY:
            return
        if up["tries"] >= MISSION_TRIES:
            self.send(mav.MAVLink_mission_ack_message(*up["gcs"], mav.MAV_MISSION_OPERATION_CANCELLED, 0))
            self.log("mission upload cancelled: no item after 5 requests")
            self.upload = None
            return
        self.log(f"re-requesting mission item {len(up['items'])}")
        self.request_next()

    def on_mission_request(self, msg) -> None:
        if not 0 <= msg.seq < len(self.mission):
            self.send(mav.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(),
                                                      mav.MAV_MISSION_INVALID_SEQUENCE, 0))
            return
        item = self.mission[msg.seq]
        x, y, z = item.x, item.y, item.z
        if self.cfg.flavour == ARDUPILOT and msg.seq == 0:  # ArduPilot: item 0 is home, whatever was sent
            lat, lon, alt = self.cfg.home
            x, y, z = round(lat * 1e7), round(lon * 1e7), float(alt)
        self.send(mav.MAVLink_mission_item_int_message(
            msg.get_srcSystem(), msg.get_srcComponent(), item.seq, item.frame, item.command, item.current,
            item.autocontinue, item.param1, item.param2, item.param3, item.param4, x, y, z, 0))

    # ---- kinematics ----------------------------------------------------------------------------------------
    def guidance(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Where the vehicle is being steered (position, feed-forward velocity), None on the ground."""
        if not self.armed or (self.landed and self.behaviour != TAKEOFF and not (
                self.behaviour == TRACK and self.target[2] < -0.2)):
            return None
        if self.behaviour == TRACK:
            return self.target, self.target_v
        if self.behaviour == TAKEOFF:
            return self.target, np.zeros(3)
        if self.behaviour == HOLD:
            return self.hold_at, np.zeros(3)
        if self.behaviour == LAND:
            return np.array([self.hold_at[0], self.hold_at[1], self.p[2] + 1.0]), np.array([0.0, 0.0, 0.7])
        if self.behaviour == RTL:
            if np.hypot(self.p[0], self.p[1]) > 0.5:
                return np.array([0.0, 0.0, self.hold_at[2]]), np.zeros(3)
            return np.array([0.0, 0.0, self.p[2] + 1.0]), np.array([0.0, 0.0, 0.7])
        return None

    def step(self, t: float) -> None:
        guide = self.guidance(t)
        wind = np.array([*self.cfg.wind, 0.0])
        for start, length, north, east in self.cfg.gusts:
            if start <= t - self.first_armed_at < start + length:
                wind += (north, east, 0.0)
        if guide is None:
            self.v[:] = 0.0
            self.integral[:] = 0.0
        else:
            target, feed = guide
            command = feed + 1.2 * (target - self.p)
            horizontal = math.hypot(command[0], command[1])
            if horizontal > self.cfg.max_speed:
                command[:2] *= self.cfg.max_speed / horizontal
            command[2] = min(max(command[2], -self.cfg.max_climb), self.cfg.max_climb)
            error = command - self.v
            self.integral += 0.8 * error * DT
            accel = error / 0.3 + self.integral
            a = float(np.linalg.norm(accel))
            if a > self.cfg.max_accel:
                accel *= self.cfg.max_accel / a
            accel += 0.5 * wind  # linear drag of the wind, which the velocity integrator learns to cancel
            self.v = self.v + DT * accel
            self.p = self.p + DT * self.v
            if self.p[2] >= 0.0 and self.v[2] >= 0.0:
                self.p[2], self.v[2] = 0.0, 0.0
        on_ground = self.p[2] > -0.05
        if on_ground and not self.landed and self.behaviour in (LAND, RTL):
            self.landed, self.landed_since = True, t
            self.v[:] = 0.0
            self.log("landed")
        if not on_ground:
            self.landed = False
            self.took_off = True
        if self.armed:
            self.battery = max(0.0, self.battery - 100.0 * DT / self.cfg.battery_seconds)

    def failsafes(self, t: float) -> None:
        name = mode_name(self.cfg.flavour, self.custom_mode)
        if self.armed and self.landed and not self.took_off and t - self.armed_at > 10.0:
            self.log("disarmed: armed 10 s without taking off")
            self.disarm()
        if self.armed and self.landed and self.took_off and self.behaviour in (LAND, RTL, IDLE) \
                and t - self.landed_since > 2.0:
            self.disarm()
        if not self.armed or self.landed:
            return
        if name == "OFFBOARD" and t - self.setpoint_at > 1.0:
            self.log("offboard setpoints lost (COM_OF_LOSS_T): AUTO.LOITER")
            self.enter(self.flavour_mode(HOLD))
        if name == "GUIDED" and self.behaviour == TRACK and t - self.setpoint_at > 3.0:
            self.log("guided target timed out (GUID_TIMEOUT): stopping")
            self.behaviour, self.hold_at = HOLD, self.p.copy()
        landing = name in ("AUTO.LAND", "LAND")
        if not landing and t - self.gcs_seen > self.cfg.gcs_timeout and self.gcs_seen > -math.inf:
            self.log("GCS heartbeat lost: LAND")
            self.enter(self.flavour_mode(LAND))
        elif not landing and self.battery < 10.0:
            self.log(f"battery {self.battery:.0f} %: LAND")
            self.enter(self.flavour_mode(LAND))

    # ---- messages out --------------------------------------------------------------------------------------
    def geodetic(self) -> tuple[float, float, float]:
        """lat, lon [deg], alt AMSL [m] of the true position: radii of curvature at home (flat within a few km)."""
        lat0, lon0, alt0 = self.cfg.home
        phi = math.radians(lat0)
        e2 = EARTH_F * (2.0 - EARTH_F)
        w = math.sqrt(1.0 - e2 * math.sin(phi) ** 2)
        meridian, prime = EARTH_A * (1.0 - e2) / w**3, EARTH_A / w
        return (lat0 + math.degrees(self.p[0] / meridian), lon0 + math.degrees(self.p[1] / (prime * math.cos(phi))),
                alt0 - self.p[2])

    def local_position(self, ms: int):
        seen = self.p + self.noise_rng.normal(0.0, self.cfg.noise, 3)
        return mav.MAVLink_local_position_ned_message(ms, *map(float, seen), *map(float, self.v))

    def global_position(self, ms: int):
        lat, lon, alt = self.geodetic()
        noise = self.noise_rng.normal(0.0, self.cfg.noise, 3)
        heading = math.degrees(math.atan2(self.v[1], self.v[0])) % 360.0
        return mav.MAVLink_global_position_int_message(
            ms, round((lat + noise[0] / 111_000.0) * 1e7), round((lon + noise[1] / 111_000.0) * 1e7),
            round(alt * 1000), round((-self.p[2] + noise[2]) * 1000), *(int(round(x * 100)) for x in self.v),
            int(heading * 100) % 36000)

    def attitude(self, ms: int):
        pitch, roll = -math.atan2(self.v[0], 20.0), math.atan2(self.v[1], 20.0)
        return mav.MAVLink_attitude_message(ms, roll, pitch, 0.0, 0.0, 0.0, 0.0)

    def set_interval(self, message_id: float, interval_us: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL: the interval [us] of one stream; -1 stops it, 0 restores the default."""
        key = int(message_id)
        if key not in STREAMS:
            return mav.MAV_RESULT_UNSUPPORTED
        if interval_us == 0:
            self.stream_period[key] = self.default_period
        elif interval_us < 0:
            self.stream_period[key] = math.inf
        else:
            self.stream_period[key] = max(interval_us * 1e-6, 0.01)
        self.stream_due[key] = 0.0  # due now, whatever the old period said
        return mav.MAV_RESULT_ACCEPTED

    def telemetry(self, t: float) -> None:
        ms = int(t * 1000) & 0xFFFFFFFF
        for key, period in self.stream_period.items():
            if t >= self.stream_due[key]:
                self.stream_due[key] = t + period
                self.send(getattr(self, STREAMS[key])(ms))

    def slow_telemetry(self, t: float) -> None:
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        autopilot = mav.MAV_AUTOPILOT_PX4 if self.cfg.flavour == PX4 else mav.MAV_AUTOPILOT_ARDUPILOTMEGA
        state = mav.MAV_STATE_ACTIVE if self.armed else mav.MAV_STATE_STANDBY
        self.send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR, autopilot, base, self.custom_mode, state, 3))
        volts = 14.0 + 2.8 * self.battery / 100.0
        self.send(mav.MAVLink_sys_status_message(0, 0, 0, 0, int(volts * 1000), 1000, int(self.battery),
                                                 0, 0, 0, 0, 0, 0))
        landed = mav.MAV_LANDED_STATE_ON_GROUND if self.landed else mav.MAV_LANDED_STATE_IN_AIR
        self.send(mav.MAVLink_extended_sys_state_message(mav.MAV_VTOL_STATE_MC, landed))
        lat, lon, alt = self.cfg.home
        self.send(mav.MAVLink_home_position_message(round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
                                                    0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0))
        self.send(mav.MAVLink_system_time_message(int(time.time() * 1e6), int(t * 1000) & 0xFFFFFFFF))

    def write_truth(self, t: float) -> None:
        if self.truth is None:
            return
        self.truth.writerow([f"{time.time():.4f}", int(t * 1000), *(f"{x:.4f}" for x in self.p),
                             *(f"{x:.4f}" for x in self.v), mode_name(self.cfg.flavour, self.custom_mode),
                             int(self.armed), f"{self.battery:.2f}"])

    def run(self, stop_after: float = math.inf) -> None:
        print(f"fake_vehicle: {self.cfg.flavour} listening on udp://127.0.0.1:{self.port}", flush=True)
        k = 0
        next_slow = next_truth = 0.0
        try:
            while True:
                t_step = (k + 1) * DT
                delay = t_step - self.now()
                if delay > 0:
                    time.sleep(min(delay, DT))
                    self.receive()
                    continue
                self.receive()
                self.step(t_step)
                k += 1
                self.failsafes(t_step)
                self.mission_timeouts()
                self.telemetry(t_step)
                if t_step >= next_slow:
                    self.slow_telemetry(t_step)
                    next_slow = t_step + 1.0
                if t_step >= next_truth:
                    self.write_truth(t_step)
                    next_truth = t_step + TRUTH_PERIOD
                if t_step > stop_after:
                    return
        finally:
            if self.truth is not None:
                self.truth_file.close()


def _pair(text: str) -> tuple[float, float]:
    a, b = text.split(":") if ":" in text else text.split(",")
    return float(a), float(b)


def _gust(text: str) -> tuple[float, float, float, float]:
    values = tuple(float(x) for x in text.split(":"))
    if len(values) != 4:
        raise ValueError(f"--gust: {text!r} is not START:SECONDS:NORTH:EAST")
    return values


def parse_args(argv: list[str]) -> Config:
    ap = argparse.ArgumentParser(prog="fake_vehicle", description=__doc__.splitlines()[0])
    ap.add_argument("--port", type=int, default=0, help="UDP port on 127.0.0.1 (0: any free)")
    ap.add_argument("--flavour", choices=(PX4, ARDUPILOT), default=PX4)
    ap.add_argument("--home", default="52.0,4.0,10.0", help="lat_deg,lon_deg,alt_m of home (the local NED origin)")
    ap.add_argument("--max-speed", type=float, default=5.0)
    ap.add_argument("--max-accel", type=float, default=4.0)
    ap.add_argument("--wind", default="0,0", help="north,east [m/s]")
    ap.add_argument("--noise", type=float, default=0.02, help="reported position sigma [m]")
    ap.add_argument("--loss", type=float, default=0.0, help="packet loss probability, each way")
    ap.add_argument("--link-drop", action="append", default=[], help="START:SECONDS after arming, no packets")
    ap.add_argument("--gust", action="append", default=[],
                    help="START:SECONDS:NORTH:EAST after arming, wind added [m/s]")
    ap.add_argument("--reject-modes", type=int, default=0, help="refuse the first N mode changes")
    ap.add_argument("--rerequest-every", type=int, default=0, help="ignore every N-th mission item once")
    ap.add_argument("--battery-seconds", type=float, default=900.0)
    ap.add_argument("--battery-start", type=float, default=100.0)
    ap.add_argument("--gcs-timeout", type=float, default=5.0)
    ap.add_argument("--truth-log", default="")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    home = tuple(float(x) for x in a.home.split(","))
    if len(home) != 3 or not all(math.isfinite(x) for x in home):
        ap.error("--home: give lat_deg,lon_deg,alt_m")
    if not 0.0 <= a.loss < 1.0:
        ap.error("--loss: must be in [0, 1)")
    return Config(port=a.port, flavour=a.flavour, home=home, max_speed=a.max_speed, max_accel=a.max_accel,
                  wind=_pair(a.wind), noise=a.noise, loss=a.loss, link_drops=[_pair(x) for x in a.link_drop],
                  gusts=[_gust(x) for x in a.gust],
                  reject_modes=a.reject_modes, rerequest_every=a.rerequest_every, battery_seconds=a.battery_seconds,
                  battery_start=a.battery_start, gcs_timeout=a.gcs_timeout, truth_log=a.truth_log, seed=a.seed)


def main(argv: list[str] | None = None) -> None:
    try:
        cfg = parse_args(sys.argv[1:] if argv is None else argv)
        vehicle = FakeVehicle(cfg)
    except (ValueError, OSError) as exc:
        print(f"fake_vehicle: {exc}", file=sys.stderr)
        sys.exit(2)
    try:
        vehicle.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
