"""A PX4-like multicopter on MAVLink 2 over UDP (127.0.0.1), written apart from the project from the MAVLink
specification and the PX4 user guide only, to fly the red team against something that is not its own fake.

What it follows, and where from:
- Heartbeat (mavlink.io/en/services/heartbeat.html): the autopilot (component 1, MAV_AUTOPILOT_PX4) at 1 Hz, and
  a gimbal of the same system (component 154, MAV_AUTOPILOT_INVALID) that heartbeats first: a ground station must
  take the autopilot's ids, not the first heartbeat's. custom_mode is PX4's union (px4_custom_mode.h: uint16
  reserved, uint8 main_mode, uint8 sub_mode, little-endian): main_mode << 16 | sub_mode << 24.
- Commands (mavlink.io/en/services/command.html): every COMMAND_LONG / COMMAND_INT to this system and component
  (or component 0) gets a COMMAND_ACK addressed to its sender; the `confirmation` of each is recorded (a resend
  should count it up). MAV_CMD_COMPONENT_ARM_DISARM: TEMPORARILY_REJECTED while the pre-arm checks fail (the
  first `--prearm-rejects` attempts, and the first second after boot), DENIED in AUTO.LAND / AUTO.RTL, with a
  low battery, or to disarm in the air without the force code 21196. MAV_CMD_DO_SET_MODE (param1
  MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 main mode, param3 sub mode) and SET_MODE; MAV_CMD_SET_MESSAGE_INTERVAL
  (param2 in us, -1 off, 0 default); MAV_CMD_NAV_TAKEOFF / NAV_LAND / NAV_RETURN_TO_LAUNCH;
  MAV_CMD_DO_PAUSE_CONTINUE (0: hold); MAV_CMD_REQUEST_MESSAGE. Anything else: UNSUPPORTED.
- Offboard (docs.px4.io/main/en/flight_modes/offboard.html): OFFBOARD is refused (TEMPORARILY_REJECTED) unless
  SET_POSITION_TARGET_LOCAL_NED arrives at more than 2 Hz; with none for `--offboard-loss` s (COM_OF_LOSS_T) the
  vehicle holds (AUTO.LOITER). type_mask per POSITION_TARGET_TYPEMASK (bit set = field ignored); the supported
  combinations are PX4's: position, velocity, acceleration, position + velocity (feed-forward), position +
  velocity + acceleration, each with or without yaw / yaw rate; MAV_FRAME_LOCAL_NED only.
- Mission (mavlink.io/en/services/mission.html): upload (MISSION_COUNT, MISSION_REQUEST_INT per item,
  MISSION_ITEM_INT, MISSION_ACK), an item not arriving re-requested after 250 ms (5 tries, then
  MAV_MISSION_OPERATION_CANCELLED), an item out of sequence dropped and the expected one re-requested, errors as
  MISSION_ACK results (UNSUPPORTED_FRAME for local frames, which PX4 does not fly; UNSUPPORTED for commands it
  has no use for; INVALID_PARAM5_X / 6_Y for latitudes / longitudes out of range; NO_SPACE), an upload that
  fails leaves the old mission; download (MISSION_REQUEST_LIST, MISSION_COUNT, MISSION_REQUEST_INT or
  MISSION_REQUEST, MISSION_ITEM_INT) and the ground station's closing MISSION_ACK recorded; MISSION_CLEAR_ALL.
  PX4's item 0 is the first item (no home item).

Numbers (its own, PX4-like): horizontal speed <= 6.0 m/s, acceleration <= 4.5 m/s^2; climb <= 2.2 m/s, descent
<= 1.3 m/s, vertical acceleration <= 2.5 m/s^2; a position loop of 1.6 /s over a velocity loop of 4.0 /s with an
integral of 0.8 /s^2 against a steady 0.35 m/s^2 wind; take-off to 2.5 m, landing at 0.7 m/s, disarmed 1.6 s
after landing, or 8 s after arming without taking off.

Its truth does not depend on how it is scheduled: datagrams carry the kernel's arrival time (SO_TIMESTAMPNS), the
dynamics are integrated in 5 ms steps up to each arrival before it is handled, and the state log (`--truth-log`,
40 Hz of wall-clock time) is written from that integration. `--report` writes, at exit, what the ground station
sent (commands with their confirmations, setpoint masks and frames, the mission and its download's ack) as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import select
import signal
import socket
import struct
import sys
import time
from dataclasses import dataclass, field

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mav  # noqa: E402

SYSTEM_ID = 42
AUTOPILOT_COMPONENT = 1  # MAV_COMP_ID_AUTOPILOT1
GIMBAL_COMPONENT = 154  # MAV_COMP_ID_GIMBAL
FORCE_DISARM = 21196
STEP_S = 0.005
LOG_PERIOD_S = 0.025
ITEM_TIMEOUT_S = 0.25  # the mission protocol's timeout for mission items
MISSION_RETRIES = 5
MAX_ITEMS = 400
PEER_TIMEOUT_S = 10.0  # a ground station silent this long is no longer sent to (PX4's COM_DL_LOSS_T default)
GRAVITY = 9.80665
SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)  # Linux's value; Python does not name it

# PX4 main modes and AUTO sub modes (px4_custom_mode.h)
MANUAL, ALTCTL, POSCTL, AUTO, ACRO, OFFBOARD = 1, 2, 3, 4, 5, 6
READY, TAKEOFF, LOITER, MISSION, RTL, LAND = 1, 2, 3, 4, 5, 6
MODE_NAMES = {(POSCTL, 0): "POSCTL", (OFFBOARD, 0): "OFFBOARD", (AUTO, TAKEOFF): "AUTO.TAKEOFF",
              (AUTO, LOITER): "AUTO.LOITER", (AUTO, MISSION): "AUTO.MISSION", (AUTO, RTL): "AUTO.RTL",
              (AUTO, LAND): "AUTO.LAND"}

# POSITION_TARGET_TYPEMASK: a set bit means the field is ignored
POS_BITS, VEL_BITS, ACC_BITS, FORCE_BIT, YAW_BIT, YAW_RATE_BIT = 0x007, 0x038, 0x1C0, 0x200, 0x400, 0x800
SUPPORTED_FIELDS = ({"pos"}, {"vel"}, {"acc"}, {"pos", "vel"}, {"pos", "vel", "acc"})

GLOBAL_INT_FRAMES = (mav.MAV_FRAME_GLOBAL_INT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                     mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
MISSION_COMMANDS = (mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LOITER_UNLIM, mav.MAV_CMD_NAV_LOITER_TURNS,
                    mav.MAV_CMD_NAV_LOITER_TIME, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, mav.MAV_CMD_NAV_LAND,
                    mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_DO_CHANGE_SPEED)

STREAMS = {  # message id: default interval [s] (0: not streamed until asked for)
    mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0, mav.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0, mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 0.25,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 0.25, mav.MAVLINK_MSG_ID_ATTITUDE: 0.25,
    mav.MAVLINK_MSG_ID_HOME_POSITION: 2.0, mav.MAVLINK_MSG_ID_BATTERY_STATUS: 0.0,
}


def px4_custom_mode(main: int, sub: int) -> int:
    """HEARTBEAT.custom_mode of a PX4 mode: the union's bytes 2 and 3 (little-endian)."""
    return (main << 16) | (sub << 24)


def px4_mode_of(custom_mode: int) -> tuple[int, int]:
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


def local_radii(lat_deg: float) -> tuple[float, float]:
    """WGS84 meridian and prime-vertical radii of curvature [m] at a latitude."""
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    w = math.sqrt(1 - e2 * math.sin(math.radians(lat_deg)) ** 2)
    return a * (1 - e2) / w**3, a / w


def north_east_of(lat: float, lon: float, origin: tuple[float, float]) -> tuple[float, float]:
    """Metres north and east of `origin` (lat, lon in degrees) on the local radii (a few mm at 100 m)."""
    meridian, prime = local_radii(origin[0])
    return (math.radians(lat - origin[0]) * meridian,
            math.radians(lon - origin[1]) * prime * math.cos(math.radians(origin[0])))


def geodetic_of(north: float, east: float, origin: tuple[float, float]) -> tuple[float, float]:
    meridian, prime = local_radii(origin[0])
    return (origin[0] + math.degrees(north / meridian),
            origin[1] + math.degrees(east / (prime * math.cos(math.radians(origin[0])))))


@dataclass
class Limits:
    speed_xy: float = 6.0
    accel_xy: float = 4.5
    climb: float = 2.2
    descent: float = 1.3
    accel_z: float = 2.5
    pos_gain: float = 1.6
    vel_gain: float = 4.0
    vel_integral: float = 0.8
    wind: tuple[float, float, float] = (0.25, -0.25, 0.0)  # NED disturbance acceleration [m/s^2]
    takeoff_alt: float = 2.5
    land_speed: float = 0.7
    disarm_after_land_s: float = 1.6
    disarm_preflight_s: float = 8.0


@dataclass
class Target:
    """What the position controller tracks: NED position, feed-forward velocity and acceleration (None: unused)."""
    pos: list[float | None] = field(default_factory=lambda: [None, None, None])
    vel: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    acc: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


class Airframe:
    """A point mass under a cascaded position / velocity controller with PX4-like limits, on flat ground (down 0)."""

    def __init__(self, limits: Limits) -> None:
        self.lim = limits
        self.pos = [0.0, 0.0, 0.0]
        self.vel = [0.0, 0.0, 0.0]
        self.acc = [0.0, 0.0, 0.0]
        self.integral = [0.0, 0.0, 0.0]
        self.yaw = 0.0

    @property
    def on_ground(self) -> bool:
        return self.pos[2] >= -0.02 and abs(self.vel[2]) < 0.05

    def step(self, dt: float, target: Target | None) -> None:
        if target is None:  # motors idle or off: sits on the ground
            self.vel, self.acc, self.integral = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
            self.pos[2] = 0.0
            return
        want = []
        for i in range(3):
            p = target.pos[i]
            want.append(target.vel[i] + (self.lim.pos_gain * (p - self.pos[i]) if p is not None else 0.0))
        horizontal = math.hypot(want[0], want[1])
        if horizontal > self.lim.speed_xy:
            want[0], want[1] = (w * self.lim.speed_xy / horizontal for w in want[:2])
        want[2] = min(max(want[2], -self.lim.climb), self.lim.descent)
        command = []
        for i in range(3):
            error = want[i] - self.vel[i]
            self.integral[i] = min(max(self.integral[i] + self.lim.vel_integral * error * dt, -2.0), 2.0)
            command.append(target.acc[i] + self.lim.vel_gain * error + self.integral[i])
        horizontal = math.hypot(command[0], command[1])
        if horizontal > self.lim.accel_xy:
            command[0], command[1] = (c * self.lim.accel_xy / horizontal for c in command[:2])
        command[2] = min(max(command[2], -self.lim.accel_z), self.lim.accel_z)
        self.acc = [command[i] + self.lim.wind[i] for i in range(3)]
        for i in range(3):
            self.vel[i] += self.acc[i] * dt
            self.pos[i] += self.vel[i] * dt
        if self.pos[2] > 0.0:  # the ground
            self.pos[2], self.vel[2] = 0.0, min(self.vel[2], 0.0)


class Link:
    """One UDP socket on 127.0.0.1; datagrams in with the kernel's arrival time, out to every peer heard lately."""

    def __init__(self, port: int, loss: float, rng: random.Random) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
        self.sock.bind(("127.0.0.1", port))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.loss, self.rng = loss, rng
        self.peers: dict[tuple[str, int], float] = {}

    def receive(self) -> list[tuple[float, bytes, tuple[str, int]]]:
        got = []
        while True:
            try:
                data, ancillary, _flags, addr = self.sock.recvmsg(65535, socket.CMSG_SPACE(16))
            except BlockingIOError:
                return got
            arrival = time.time()
            for level, kind, payload in ancillary:
                if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(payload) >= 16:
                    sec, nsec = struct.unpack("qq", payload[:16])
                    arrival = sec + nsec * 1e-9
            if self.rng.random() >= self.loss:
                got.append((arrival, data, addr))

    def heard(self, addr: tuple[str, int], arrival: float) -> None:
        """A MAVLink peer (only datagrams that parse as MAVLink count: other programs' packets are not answered)."""
        if addr not in self.peers:
            print(f"peer {addr[0]}:{addr[1]} heard", flush=True)
        self.peers[addr] = arrival

    def write(self, buf: bytes) -> None:
        """pymavlink's file interface: one message to every peer heard in the last PEER_TIMEOUT_S."""
        now = time.time()
        for addr, heard in list(self.peers.items()):
            if now - heard > PEER_TIMEOUT_S:
                del self.peers[addr]
                print(f"peer {addr[0]}:{addr[1]} silent for {now - heard:.1f} s: no longer sent to", flush=True)
            elif self.rng.random() >= self.loss:
                try:
                    self.sock.sendto(buf, addr)
                except OSError:
                    pass


@dataclass
class Upload:
    count: int
    mission_type: int
    peer: tuple[int, int]
    items: list = field(default_factory=list)
    deadline: float = 0.0
    tries: int = 0
    dropped: set = field(default_factory=set)


class Vehicle:
    # the ids it answers as: an ArduCopter flavour (independent_arducopter.py) gives its own
    system_id, component_id, companion_id = SYSTEM_ID, AUTOPILOT_COMPONENT, GIMBAL_COMPONENT
    # the streams it sends (message id: default interval [s]), how it refuses a bad stream request, and the
    # shortest interval it streams at [s]: PX4's here
    streams, stream_refusal, fastest_interval = STREAMS, mav.MAV_RESULT_DENIED, 0.02

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.rng = random.Random(args.seed)
        self.link = Link(args.port, args.loss, self.rng)
        self.boot = time.time()
        self.t = self.boot
        self.autopilot = mav.MAVLink(self.link, srcSystem=self.system_id, srcComponent=self.component_id)
        self.gimbal = mav.MAVLink(self.link, srcSystem=self.system_id, srcComponent=self.companion_id)
        self.parser = mav.MAVLink(None, srcSystem=self.system_id, srcComponent=self.component_id)
        self.parser.robust_parsing = True
        self.limits = Limits()
        self.frame = Airframe(self.limits)
        self.home = args.home
        self.mode = (AUTO, LOITER)
        self.armed = False
        self.armed_at = 0.0
        self.landed_at: float | None = None
        self.battery = 96.0
        self.prearm_rejects = args.prearm_rejects
        self.hold_point: list[float] | None = None
        self.setpoint: Target | None = None
        self.setpoint_times: list[float] = []
        self.mission: list = []
        self.upload: Upload | None = None
        self.drop_first = set(args.drop_first)
        self.intervals = dict(self.streams)
        self.due = {msg_id: self.boot for msg_id in self.streams}
        self.next_log = self.boot
        self.gimbal_due = self.boot
        self.log = open(args.truth_log, "w") if args.truth_log else None  # noqa: SIM115 - open until exit
        if self.log:
            self.log.write("time_s,boot_ms,north_m,east_m,down_m,vn_m_s,ve_m_s,vd_m_s,mode,armed,landed\n")
        self.report: dict = {"received": {}, "gcs_heartbeats": [], "commands": [], "setpoints": {}, "ignored": {},
                             "mission_uploads": [], "mission_downloads": [], "mission": []}

    # ---- output
    def say(self, text: str) -> None:
        print(f"[{self.t - self.boot:8.3f}] {text}", flush=True)

    def boot_ms(self) -> int:
        return int((self.t - self.boot) * 1000) & 0xFFFFFFFF

    def mode_name(self, mode: tuple[int, int] | None = None) -> str:
        mode = mode or self.mode
        return MODE_NAMES.get(mode, f"{mode[0]}.{mode[1]}")

    def set_mode(self, mode: tuple[int, int], why: str) -> None:
        if mode != self.mode:
            self.say(f"mode {self.mode_name()} -> {self.mode_name(mode)} ({why})")
        self.mode = mode
        if mode == (AUTO, LOITER):
            self.hold_point = list(self.frame.pos)
        if mode == (AUTO, TAKEOFF):
            self.hold_point = [self.frame.pos[0], self.frame.pos[1], -self.limits.takeoff_alt]

    # ---- the loop
    def run(self, stop: list[bool]) -> None:
        print(f"{type(self).__name__}: system {self.system_id}, listening on udp://127.0.0.1:{self.link.port}",
              flush=True)
        while not stop[0]:
            select.select([self.link.sock], [], [], 0.01)
            for arrival, data, addr in sorted(self.link.receive(), key=lambda d: d[0]):
                self.advance(arrival)
                for msg in self.parse(data):
                    if msg.get_type() != "BAD_DATA":
                        self.link.heard(addr, arrival)
                    self.handle(msg, addr)
            self.advance(time.time())
            self.stream()
            self.mission_timeouts()

    def parse(self, data: bytes) -> list:
        try:
            return self.parser.parse_buffer(data) or []
        except mav.MAVError as exc:
            self.say(f"undecodable datagram: {exc}")
            return []

    def advance(self, until: float) -> None:
        while self.t + STEP_S <= until:
            self.t += STEP_S
            self.failsafes()
            self.frame.step(STEP_S, self.target())
            self.after_step()
            if self.log and self.t >= self.next_log:
                self.next_log += LOG_PERIOD_S
                p, v = self.frame.pos, self.frame.vel
                self.log.write(f"{self.t:.4f},{self.boot_ms()},{p[0]:.4f},{p[1]:.4f},{p[2]:.4f},{v[0]:.4f},"
                               f"{v[1]:.4f},{v[2]:.4f},{self.mode_name()},{int(self.armed)},"
                               f"{int(self.frame.on_ground)}\n")

    def target(self) -> Target | None:
        if not self.armed:
            return None
        if self.mode == (OFFBOARD, 0) and self.setpoint is not None:
            return self.setpoint
        if self.mode == (AUTO, LAND):
            return Target(pos=[self.hold_point[0], self.hold_point[1], None], vel=[0.0, 0.0, self.limits.land_speed])
        if self.mode in ((AUTO, LOITER), (AUTO, TAKEOFF)) and self.hold_point is not None:
            if self.frame.on_ground and self.mode == (AUTO, LOITER) and self.hold_point[2] >= -0.05:
                return None  # armed on the ground in Hold: stays there
            return Target(pos=list(self.hold_point))
        if self.mode == (AUTO, RTL):
            return self.rtl_target()
        return Target(pos=list(self.frame.pos))

    def rtl_target(self) -> Target:
        climb = min(self.frame.pos[2], -8.0)
        if math.hypot(self.frame.pos[0], self.frame.pos[1]) > 0.5:
            return Target(pos=[0.0, 0.0, climb] if self.frame.pos[2] < climb + 0.5 else
                          [self.frame.pos[0], self.frame.pos[1], climb])
        self.set_mode((AUTO, LAND), "home reached")
        self.hold_point = [0.0, 0.0, 0.0]
        return Target(pos=[0.0, 0.0, None], vel=[0.0, 0.0, self.limits.land_speed])

    def after_step(self) -> None:
        if self.armed:
            self.battery = max(0.0, self.battery - 0.05 * STEP_S)
        if self.mode == (AUTO, TAKEOFF) and self.frame.pos[2] <= -self.limits.takeoff_alt + 0.1:
            self.set_mode((AUTO, LOITER), "take-off altitude reached")
        if not self.armed:
            return
        if self.frame.on_ground and self.mode == (AUTO, LAND):
            if self.landed_at is None:
                self.landed_at = self.t
                self.say("landed")
            elif self.t - self.landed_at >= self.limits.disarm_after_land_s:
                self.disarm("landed")
        elif not self.frame.on_ground:
            self.landed_at = None
            self.armed_at = self.t
        elif self.t - self.armed_at >= self.limits.disarm_preflight_s:
            self.disarm(f"no take-off within {self.limits.disarm_preflight_s:g} s")

    def failsafes(self) -> None:
        if self.mode == (OFFBOARD, 0):
            age = self.t - (self.setpoint_times[-1] if self.setpoint_times else 0.0)
            if age > self.args.offboard_loss:
                self.set_mode((AUTO, LOITER), f"offboard lost: no setpoint for {age:.2f} s")

    def disarm(self, why: str) -> None:
        self.armed = False
        self.landed_at = None
        self.say(f"disarmed ({why})")

    # ---- messages in
    def handle(self, msg, addr) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            return
        self.report["received"][kind] = self.report["received"].get(kind, 0) + 1
        name = f"{kind}:{msg.command}" if kind == "COMMAND_LONG" else kind
        if name in self.drop_first:
            self.drop_first.discard(name)
            self.say(f"dropped the first {name} (fault)")
            return
        target = (getattr(msg, "target_system", self.system_id), getattr(msg, "target_component", self.component_id))
        if target[0] not in (0, self.system_id) or target[1] not in (0, self.component_id):
            if target[1] == self.companion_id and kind in ("COMMAND_LONG", "COMMAND_INT"):
                self.companion_command(msg)
            key = f"{kind} to {target[0]}/{target[1]}"
            self.report["ignored"][key] = self.report["ignored"].get(key, 0) + 1
            return
        handler = getattr(self, f"on_{kind.lower()}", None)
        if handler is not None:
            handler(msg)

    def companion_command(self, msg) -> None:
        """A command to the gimbal: it answers, as a MAVLink component should, that it does none."""
        self.ack(msg, mav.MAV_RESULT_UNSUPPORTED, self.gimbal)

    def sender(self, msg) -> tuple[int, int]:
        return msg.get_srcSystem(), msg.get_srcComponent()

    def on_heartbeat(self, msg) -> None:
        entry = [msg.get_srcSystem(), msg.get_srcComponent(), msg.type, msg.autopilot]
        if entry not in self.report["gcs_heartbeats"]:
            self.report["gcs_heartbeats"].append(entry)

    def on_command_long(self, msg) -> None:
        self.command(msg, [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7],
                     msg.confirmation)

    def on_command_int(self, msg) -> None:
        self.command(msg, [msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z], None)

    def command(self, msg, params: list[float], confirmation: int | None) -> None:
        handlers = {mav.MAV_CMD_COMPONENT_ARM_DISARM: self.cmd_arm, mav.MAV_CMD_DO_SET_MODE: self.cmd_set_mode,
                    mav.MAV_CMD_SET_MESSAGE_INTERVAL: self.cmd_interval, mav.MAV_CMD_NAV_TAKEOFF: self.cmd_takeoff,
                    mav.MAV_CMD_NAV_LAND: lambda p: self.cmd_mode((AUTO, LAND)),
                    mav.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda p: self.cmd_mode((AUTO, RTL)),
                    mav.MAV_CMD_DO_PAUSE_CONTINUE: self.cmd_pause, mav.MAV_CMD_REQUEST_MESSAGE: self.cmd_request}
        handler = handlers.get(msg.command)
        result = handler(params) if handler else mav.MAV_RESULT_UNSUPPORTED
        self.report["commands"].append({"t": round(self.t - self.boot, 3), "command": msg.command,
                                        "params": [round(p, 3) for p in params[:3]], "confirmation": confirmation,
                                        "result": result, "from": list(self.sender(msg)),
                                        "to": [msg.target_system, msg.target_component]})
        if msg.command != mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            self.say(f"command {msg.command} {[round(p, 3) for p in params[:3]]} confirmation {confirmation}: "
                     f"result {result}")
        self.ack(msg, result, self.autopilot)

    def ack(self, msg, result: int, link: mav.MAVLink) -> None:
        link.command_ack_send(msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())

    def cmd_arm(self, params: list[float]) -> int:
        if params[0] == 1.0:
            if self.armed:
                return mav.MAV_RESULT_ACCEPTED
            if self.prearm_rejects > 0 or self.t - self.boot < 1.0:
                self.prearm_rejects = max(0, self.prearm_rejects - 1)
                self.say("arming temporarily rejected: pre-arm check (estimator not converged)")
                return mav.MAV_RESULT_TEMPORARILY_REJECTED
            if self.mode in ((AUTO, LAND), (AUTO, RTL)) or self.battery < 15.0:
                self.say(f"arming denied in {self.mode_name()} at {self.battery:.0f} %")
                return mav.MAV_RESULT_DENIED
            self.armed, self.armed_at, self.landed_at = True, self.t, None
            self.integral_reset()
            self.say(f"armed in {self.mode_name()}")
            return mav.MAV_RESULT_ACCEPTED
        if params[0] == 0.0:
            if not self.armed:
                return mav.MAV_RESULT_ACCEPTED
            if not self.frame.on_ground and params[1] != FORCE_DISARM:
                self.say("disarm denied: in the air")
                return mav.MAV_RESULT_DENIED
            self.disarm("commanded")
            return mav.MAV_RESULT_ACCEPTED
        return mav.MAV_RESULT_DENIED

    def integral_reset(self) -> None:
        self.frame.integral = [0.0, 0.0, 0.0]

    def cmd_set_mode(self, params: list[float]) -> int:
        if not int(params[0]) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            self.say(f"set mode without MAV_MODE_FLAG_CUSTOM_MODE_ENABLED (param1 {params[0]:g}) denied")
            return mav.MAV_RESULT_DENIED
        return self.cmd_mode((int(params[1]), int(params[2])))

    def cmd_mode(self, mode: tuple[int, int]) -> int:
        if mode not in MODE_NAMES:
            self.say(f"mode {mode[0]}.{mode[1]} unsupported")
            return mav.MAV_RESULT_UNSUPPORTED
        if mode == (OFFBOARD, 0) and not self.setpoint_stream():
            self.say("OFFBOARD rejected: no setpoint stream above 2 Hz")
            return mav.MAV_RESULT_TEMPORARILY_REJECTED
        if mode == (AUTO, MISSION) and not self.mission:
            return mav.MAV_RESULT_DENIED
        if mode == (AUTO, LAND):
            self.hold_point = list(self.frame.pos)
        self.set_mode(mode, "commanded")
        return mav.MAV_RESULT_ACCEPTED

    def cmd_pause(self, params: list[float]) -> int:
        return self.cmd_mode((AUTO, LOITER)) if params[0] == 0.0 else mav.MAV_RESULT_UNSUPPORTED

    def cmd_takeoff(self, params: list[float]) -> int:
        if not self.armed:
            return mav.MAV_RESULT_DENIED
        return self.cmd_mode((AUTO, TAKEOFF))

    def cmd_interval(self, params: list[float]) -> int:
        msg_id, interval_us = int(params[0]), params[1]
        if msg_id not in self.streams:
            return self.stream_refusal
        if interval_us == -1:
            self.intervals[msg_id] = 0.0
        elif interval_us == 0:
            self.intervals[msg_id] = self.streams[msg_id]
        elif interval_us > 0:
            self.intervals[msg_id] = max(interval_us * 1e-6, self.fastest_interval)
        else:
            return self.stream_refusal
        self.due[msg_id] = self.t
        return mav.MAV_RESULT_ACCEPTED

    def cmd_request(self, params: list[float]) -> int:
        msg_id = int(params[0])
        if msg_id not in self.streams:
            return self.stream_refusal
        self.send(msg_id)
        return mav.MAV_RESULT_ACCEPTED

    def setpoint_stream(self) -> bool:
        recent = [t for t in self.setpoint_times if self.t - t <= 1.0]
        return len(recent) > 2 and self.t - recent[-1] <= self.args.offboard_loss

    def on_set_position_target_local_ned(self, msg) -> None:
        key = f"frame {msg.coordinate_frame} mask 0x{msg.type_mask:04x}"
        self.report["setpoints"][key] = self.report["setpoints"].get(key, 0) + 1
        used = {name for name, bits in (("pos", POS_BITS), ("vel", VEL_BITS), ("acc", ACC_BITS))
                if msg.type_mask & bits != bits}
        if msg.coordinate_frame != mav.MAV_FRAME_LOCAL_NED or used not in SUPPORTED_FIELDS \
                or any(msg.type_mask & bits not in (0, bits) for bits in (POS_BITS, VEL_BITS, ACC_BITS)) \
                or msg.type_mask & FORCE_BIT:
            return  # not a setpoint PX4 flies, so not a sign of life either
        values = [msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz, msg.afx, msg.afy, msg.afz]
        if not all(math.isfinite(v) for v in values):
            return
        self.setpoint_times = [t for t in self.setpoint_times if self.t - t <= 1.0] + [self.t]
        self.setpoint = Target(pos=[msg.x, msg.y, msg.z] if "pos" in used else [None, None, None],
                               vel=[msg.vx, msg.vy, msg.vz] if "vel" in used else [0.0, 0.0, 0.0],
                               acc=[msg.afx, msg.afy, msg.afz] if "acc" in used else [0.0, 0.0, 0.0])
        if not msg.type_mask & YAW_BIT and math.isfinite(msg.yaw):
            self.frame.yaw = msg.yaw

    def on_set_mode(self, msg) -> None:
        if msg.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            self.cmd_mode(px4_mode_of(msg.custom_mode))

    # ---- mission protocol (server side)
    def mission_ack(self, peer: tuple[int, int], result: int, mission_type: int = 0) -> None:
        self.autopilot.mission_ack_send(peer[0], peer[1], result, mission_type)

    def request_item(self, seq: int) -> None:
        up = self.upload
        self.autopilot.mission_request_int_send(up.peer[0], up.peer[1], seq, up.mission_type)
        up.deadline = self.t + ITEM_TIMEOUT_S

    def on_mission_count(self, msg) -> None:
        peer, kind = self.sender(msg), getattr(msg, "mission_type", 0)
        if kind != mav.MAV_MISSION_TYPE_MISSION:
            self.mission_ack(peer, mav.MAV_MISSION_UNSUPPORTED, kind)
            return
        if msg.count > MAX_ITEMS:
            self.mission_ack(peer, mav.MAV_MISSION_NO_SPACE)
            return
        if msg.count == 0:
            self.mission = []
            self.mission_ack(peer, mav.MAV_MISSION_ACCEPTED)
            return
        self.upload = Upload(msg.count, kind, peer)
        self.report["mission_uploads"].append({"count": msg.count, "rerequests": 0, "out_of_sequence": 0,
                                               "result": None})
        self.request_item(0)

    def on_mission_item_int(self, msg) -> None:
        up = self.upload
        if up is None:
            done = self.report["mission_uploads"]
            if done and done[-1]["result"] == mav.MAV_MISSION_ACCEPTED and msg.seq == len(self.mission) - 1:
                self.mission_ack(self.sender(msg), mav.MAV_MISSION_ACCEPTED)  # our ACK was lost: say it again
            return
        record = self.report["mission_uploads"][-1]
        if msg.seq != len(up.items):
            record["out_of_sequence"] += 1
            self.request_item(len(up.items))
            return
        every = self.args.drop_item_every
        if every and (msg.seq + 1) % every == 0 and msg.seq not in up.dropped:
            up.dropped.add(msg.seq)  # as if lost on the way: the timeout re-requests it
            return
        error = self.item_error(msg)
        if error is not None:
            self.say(f"mission item {msg.seq} refused: result {error}")
            record["result"] = error
            self.upload = None
            self.mission_ack(up.peer, error)
            return
        up.items.append(msg)
        up.tries = 0
        if len(up.items) < up.count:
            self.request_item(len(up.items))
            return
        self.mission, self.upload = up.items, None
        record["result"] = mav.MAV_MISSION_ACCEPTED
        self.report["mission"] = [{"seq": i.seq, "frame": i.frame, "command": i.command, "x": i.x, "y": i.y,
                                   "z": i.z, "params": [i.param1, i.param2, i.param3, i.param4]}
                                  for i in self.mission]
        self.say(f"mission accepted: {len(self.mission)} items ({record['rerequests']} re-requested)")
        self.mission_ack(up.peer, mav.MAV_MISSION_ACCEPTED)

    def item_error(self, item) -> int | None:
        if getattr(item, "mission_type", 0) != self.upload.mission_type:
            return mav.MAV_MISSION_INVALID
        if item.command not in MISSION_COMMANDS:
            return mav.MAV_MISSION_UNSUPPORTED
        if item.frame in GLOBAL_INT_FRAMES:
            if not -90e7 <= item.x <= 90e7:
                return mav.MAV_MISSION_INVALID_PARAM5_X
            if not -180e7 <= item.y <= 180e7:
                return mav.MAV_MISSION_INVALID_PARAM6_Y
            return None
        if item.frame == mav.MAV_FRAME_MISSION and item.command == mav.MAV_CMD_DO_CHANGE_SPEED:
            return None
        return mav.MAV_MISSION_UNSUPPORTED_FRAME

    def mission_timeouts(self) -> None:
        up = self.upload
        if up is None or self.t < up.deadline:
            return
        up.tries += 1
        if up.tries > MISSION_RETRIES:
            self.say(f"mission upload cancelled: item {len(up.items)} never came")
            self.report["mission_uploads"][-1]["result"] = mav.MAV_MISSION_OPERATION_CANCELLED
            self.upload = None
            self.mission_ack(up.peer, mav.MAV_MISSION_OPERATION_CANCELLED)
            return
        self.report["mission_uploads"][-1]["rerequests"] += 1
        self.say(f"re-requesting mission item {len(up.items)}")
        self.request_item(len(up.items))

    def on_mission_request_list(self, msg) -> None:
        kind = getattr(msg, "mission_type", 0)
        self.report["mission_downloads"].append({"requests": [], "ack": None})
        self.autopilot.mission_count_send(msg.get_srcSystem(), msg.get_srcComponent(),
                                          len(self.mission) if kind == 0 else 0, kind)
        if self.args.stray_mission_ack:  # a late copy of the upload's ACK, as a link that repeats a datagram
            self.args.stray_mission_ack = False
            self.say("a stray MISSION_ACK (accepted) after the count (fault)")
            self.mission_ack(self.sender(msg), mav.MAV_MISSION_ACCEPTED)

    def on_mission_request_int(self, msg) -> None:
        if not self.report["mission_downloads"]:
            self.report["mission_downloads"].append({"requests": [], "ack": None})
        self.report["mission_downloads"][-1]["requests"].append(msg.seq)
        if msg.seq >= len(self.mission):
            self.mission_ack(self.sender(msg), mav.MAV_MISSION_INVALID_SEQUENCE)
            return
        i = self.mission[msg.seq]
        self.autopilot.mission_item_int_send(msg.get_srcSystem(), msg.get_srcComponent(), i.seq, i.frame, i.command,
                                             int(i.seq == 0), i.autocontinue, i.param1, i.param2, i.param3,
                                             i.param4, i.x, i.y, i.z, i.mission_type)

    on_mission_request = on_mission_request_int  # deprecated, answered as MISSION_REQUEST_INT (the spec)

    def on_mission_ack(self, msg) -> None:
        if self.report["mission_downloads"]:
            self.report["mission_downloads"][-1]["ack"] = msg.type

    def on_mission_clear_all(self, msg) -> None:
        self.mission = []
        self.mission_ack(self.sender(msg), mav.MAV_MISSION_ACCEPTED, getattr(msg, "mission_type", 0))

    # ---- messages out
    def stream(self) -> None:
        if self.link.peers and self.t >= self.gimbal_due:  # the gimbal heartbeats half a second before the autopilot
            self.gimbal_due = self.t + 1.0
            self.gimbal.heartbeat_send(mav.MAV_TYPE_GIMBAL, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)
            self.due[mav.MAVLINK_MSG_ID_HEARTBEAT] = max(self.due[mav.MAVLINK_MSG_ID_HEARTBEAT], self.t + 0.5)
        for msg_id, interval in self.intervals.items():
            if interval > 0.0 and self.t >= self.due[msg_id]:
                self.due[msg_id] = max(self.due[msg_id] + interval, self.t)
                self.send(msg_id)

    def send(self, msg_id: int) -> None:
        p, v, ap = self.frame.pos, self.frame.vel, self.autopilot
        noisy = [c + self.rng.gauss(0.0, 0.01) for c in p]
        if msg_id == mav.MAVLINK_MSG_ID_HEARTBEAT:
            ap.heartbeat_send(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, self.base_mode(),
                              px4_custom_mode(*self.mode),
                              mav.MAV_STATE_ACTIVE if self.armed else mav.MAV_STATE_STANDBY)
        elif msg_id == mav.MAVLINK_MSG_ID_SYS_STATUS:
            sensors = 0x3F
            ap.sys_status_send(sensors, sensors, sensors, 250, 15800, 900 if self.armed else 50,
                               int(self.battery), 0, 0, 0, 0, 0, 0)
        elif msg_id == mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
            landed = (mav.MAV_LANDED_STATE_LANDING if self.mode == (AUTO, LAND) and not self.frame.on_ground else
                      mav.MAV_LANDED_STATE_ON_GROUND if self.frame.on_ground else mav.MAV_LANDED_STATE_IN_AIR)
            ap.extended_sys_state_send(mav.MAV_VTOL_STATE_UNDEFINED, landed)
        elif msg_id == mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            ap.local_position_ned_send(self.boot_ms(), *noisy, *v)
        elif msg_id == mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            lat, lon = geodetic_of(noisy[0], noisy[1], self.home[:2])
            ap.global_position_int_send(self.boot_ms(), int(round(lat * 1e7)), int(round(lon * 1e7)),
                                        int(round((self.home[2] - noisy[2]) * 1000)), int(round(-noisy[2] * 1000)),
                                        *(int(round(c * 100)) for c in v),
                                        int(math.degrees(self.frame.yaw) % 360 * 100))
        elif msg_id == mav.MAVLINK_MSG_ID_ATTITUDE:
            a = self.frame.acc
            roll, pitch = math.atan2(a[1], GRAVITY), -math.atan2(a[0], GRAVITY)  # yaw 0: tilt into the acceleration
            ap.attitude_send(self.boot_ms(), roll, pitch, self.frame.yaw, 0.0, 0.0, 0.0)
        elif msg_id == mav.MAVLINK_MSG_ID_HOME_POSITION:
            ap.home_position_send(int(self.home[0] * 1e7), int(self.home[1] * 1e7), int(self.home[2] * 1000),
                                  0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0)
        elif msg_id == mav.MAVLINK_MSG_ID_BATTERY_STATUS:
            ap.battery_status_send(0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LIPO, 2500,
                                   [15800] + [65535] * 9, 900 if self.armed else 50, -1, -1, int(self.battery))

    def base_mode(self) -> int:
        flags = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
        if self.mode[0] in (AUTO, OFFBOARD):
            flags |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
        if self.mode[0] == AUTO:
            flags |= mav.MAV_MODE_FLAG_AUTO_ENABLED
        if self.armed:
            flags |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        return flags

    def close(self) -> None:
        if self.log:
            self.log.close()
        if self.args.report:
            with open(self.args.report, "w") as f:
                json.dump(self.report, f, indent=1)


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--port", type=int, default=0, help="UDP port on 127.0.0.1 (0: any free)")
    parser.add_argument("--home", default="52.1,4.3,0", help="lat,lon,alt of the local origin [deg, deg, m]")
    parser.add_argument("--truth-log", default="", help="CSV of the true state at 40 Hz")
    parser.add_argument("--report", default="", help="JSON of what the ground station sent, written at exit")
    parser.add_argument("--offboard-loss", type=float, default=1.3, help="COM_OF_LOSS_T [s]")
    parser.add_argument("--prearm-rejects", type=int, default=0, help="arming attempts refused by pre-arm checks")
    parser.add_argument("--drop-item-every", type=int, default=0, help="lose the first copy of every Nth item")
    parser.add_argument("--drop-first", action="append", default=[],
                        help="lose the first message of this type (COMMAND_LONG:N: of command N)")
    parser.add_argument("--stray-mission-ack", action="store_true",
                        help="repeat the upload's MISSION_ACK once, just after the first download's count")
    parser.add_argument("--loss", type=float, default=0.0, help="datagram loss each way [0-1]")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args(argv)
    args.home = tuple(float(v) for v in args.home.split(","))
    return args


def run_vehicle(kind: type[Vehicle], args: argparse.Namespace) -> int:
    """Run a vehicle of this kind until SIGINT or SIGTERM, then write its log and report."""
    vehicle = kind(args)
    stop = [False]

    def request_stop(*_):
        stop[0] = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    try:
        vehicle.run(stop)
    finally:
        vehicle.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_vehicle(Vehicle, parse_args(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":
    sys.exit(main())
