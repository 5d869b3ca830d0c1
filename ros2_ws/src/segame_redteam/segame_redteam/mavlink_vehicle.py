"""The ground-station side of one MAVLink 2 vehicle (pymavlink), without ROS: telemetry, commands, setpoints,
and the mission protocol. Everything outside speaks the map frame (ENU, m, rad); NED, WGS84 and the
autopilot's mode numbers exist only in here.

One thread reads the link: it keeps the newest telemetry (thread-safe snapshot), hands truth samples to a
callback and command acknowledgements and mission messages to waiting callers. A second sends the GCS
heartbeat at 1 Hz (the vehicle's datalink-loss failsafe listens for it). Commands are sent without
waiting (the flight core re-sends while the heartbeat does not show the wanted state, and reads each
COMMAND_ACK's result as the vehicle's answer: refused, refused for good, or still working); the mission
transfer waits, with a deadline per message and a bounded number of tries (the protocol's 1.5 s, 5).
Flavours: `px4` (custom_mode = main << 16 | sub << 24, OFFBOARD to follow setpoints, AUTO.LOITER to hold)
and `ardupilot` (ArduCopter's mode numbers, GUIDED to follow, BRAKE to hold, mission item 0 = home).
"""

from __future__ import annotations

import math
import os
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .frames import GeodeticFrame, LocalFrame
from .vehicle import (
    ACCEPTED,
    ARM,
    FOLLOW,
    HOLD,
    IN_PROGRESS,
    LAND,
    MODE,
    OTHER,
    REFUSED,
    RETURN,
    TAKEOFF_COMMAND,
    UNSUPPORTED,
    ClockOffset,
    CommandAnswer,
    Telemetry,
    TruthSample,
)

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402

PX4, ARDUPILOT = "px4", "ardupilot"
# PX4 (main, sub) and ArduCopter mode numbers of each way the core steers the vehicle
PX4_MODES = {FOLLOW: (6, 0), HOLD: (4, 3), LAND: (4, 6), RETURN: (4, 5)}
ARDUCOPTER_MODES = {FOLLOW: 4, HOLD: 17, LAND: 9, RETURN: 6}
ARDUCOPTER_ALSO_HOLD = (5,)  # LOITER holds too
TELEMETRY_STREAMS = ((mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 25.0), (mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 25.0),
                     (mav.MAVLINK_MSG_ID_ATTITUDE, 25.0), (mav.MAVLINK_MSG_ID_SYS_STATUS, 1.0),
                     (mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 1.0))  # (message id, rate [Hz])
# the core's commands by their MAV_CMD, and MAV_RESULT in the core's terms (mavlink.io/en/services/command.html:
# TEMPORARILY_REJECTED and DENIED may pass later, FAILED and CANCELLED may pass on a retry, UNSUPPORTED never does)
CORE_COMMANDS = {mav.MAV_CMD_DO_SET_MODE: MODE, mav.MAV_CMD_COMPONENT_ARM_DISARM: ARM,
                 mav.MAV_CMD_NAV_TAKEOFF: TAKEOFF_COMMAND}
RESULT_OUTCOMES = {mav.MAV_RESULT_ACCEPTED: ACCEPTED, mav.MAV_RESULT_IN_PROGRESS: IN_PROGRESS,
                   mav.MAV_RESULT_UNSUPPORTED: UNSUPPORTED}
MISSION_TIMEOUT, MISSION_TRIES = 1.5, 5  # [s] per message, tries (the mission protocol's defaults)
# a global frame and its *_INT twin are one frame (MAV_FRAME: the *_INT ones are superseded by their twins)
SAME_FRAME = {mav.MAV_FRAME_GLOBAL_INT: mav.MAV_FRAME_GLOBAL,
              mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: mav.MAV_FRAME_GLOBAL_RELATIVE_ALT,
              mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: mav.MAV_FRAME_GLOBAL_TERRAIN_ALT}
READ_BACK_HEIGHT_TOLERANCE = 0.01  # [m] ArduPilot keeps a mission item's height in whole centimetres
RESEND_WINDOW = 3.0  # [s] the same command sent again within this is a resend: its confirmation counts up
POSITION_VELOCITY_MASK = (mav.POSITION_TARGET_TYPEMASK_AX_IGNORE | mav.POSITION_TARGET_TYPEMASK_AY_IGNORE
                          | mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE | mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)
R_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
R_FRD_FLU = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class MissionItem:
    """One waypoint of the preview mission, in the map frame; command is a MAV_CMD."""

    command: int
    position: tuple[float, float, float]
    hold_s: float = 0.0


class MissionError(RuntimeError):
    pass


def mission_result(result: int) -> str:
    """A MAV_MISSION_RESULT by its name (the number when it has none)."""
    entry = mav.enums["MAV_MISSION_RESULT"].get(result)
    return entry.name if entry else str(result)


def orientation_in_map(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """MAVLink ATTITUDE (FRD body in NED, ZYX Euler) -> quaternion (x, y, z, w) of the FLU body in ENU."""
    r_ned_frd = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()
    return Rotation.from_matrix(R_ENU_NED @ r_ned_frd @ R_FRD_FLU).as_quat()


class MavlinkVehicle:
    """One vehicle at `url` (pymavlink connection string, e.g. udpout:127.0.0.1:14540)."""

    def __init__(self, url: str, flavour: str, local: LocalFrame, geodetic: GeodeticFrame | None = None,
                 on_truth: Callable[[TruthSample], None] | None = None, system: int = 255,
                 component: int = mav.MAV_COMP_ID_MISSIONPLANNER, target_system: int = 0,
                 target_component: int = 0) -> None:
        if flavour not in (PX4, ARDUPILOT):
            raise ValueError(f"flavour: {flavour!r} is not px4 or ardupilot")
        self.flavour, self.local, self.geodetic = flavour, local, geodetic
        self.on_truth = on_truth
        # 0: the system and component of the first autopilot heartbeat heard
        self.target: tuple[int, int] | None = (target_system, target_component) if target_system else None
        self.conn = mavutil.mavlink_connection(url, source_system=system, source_component=component,
                                               dialect="common", autoreconnect=True)
        self.conn.mav.robust_parsing = True
        self._send_lock = threading.Lock()
        self._resends: dict[tuple, tuple[int, float]] = {}  # command and params: (confirmation, when sent)
        self._state_lock = threading.Lock()
        self._telemetry = Telemetry()
        self._mission: queue.Queue = queue.Queue(maxsize=256)
        self._clock = ClockOffset()
        self._attitude = (0.0, 0.0, 0.0)
        self._global: np.ndarray | None = None
        self._stop = threading.Event()
        self._start = time.monotonic()
        self._threads = [threading.Thread(target=self._read, daemon=True, name="mavlink-read"),
                         threading.Thread(target=self._heartbeat, daemon=True, name="mavlink-heartbeat")]
        for thread in self._threads:
            thread.start()

    # ---- link ----------------------------------------------------------------------------------------------
    def close(self) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self.conn.close()

    def _send(self, msg) -> None:
        with self._send_lock:
            try:
                self.conn.mav.send(msg)
            except OSError:
                pass  # the link is down: the flight core sees the heartbeat stop

    def _heartbeat(self) -> None:
        beats = 0
        while not self._stop.wait(1.0):
            self._send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                                     mav.MAV_STATE_ACTIVE, 3))
            beats += 1
            truth = self.telemetry().truth
            if self.target is not None and beats % 3 == 1 and (truth is None or time.time() - truth.t > 2.0):
                self._request_streams()

    def _request_streams(self) -> None:
        """SET_MESSAGE_INTERVAL for the telemetry the core reads (ArduPilot sends it only when asked)."""
        for message_id, rate in TELEMETRY_STREAMS:
            self.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, message_id, 1e6 / rate)

    def _read(self) -> None:
        self._send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                                 mav.MAV_STATE_ACTIVE, 3))
        while not self._stop.is_set():
            try:
                msg = self.conn.recv_match(blocking=True, timeout=0.1)
            except (OSError, mav.MAVError):
                time.sleep(0.05)
                continue
            if msg is None or not self._from_target(msg):
                continue
            try:
                self._dispatch(msg, time.time())
            except (ValueError, ArithmeticError):
                continue  # a field out of its range: the sample is dropped, the link goes on

    def _from_target(self, msg) -> bool:
        if self.target is None and msg.get_type() == "HEARTBEAT" and msg.type != mav.MAV_TYPE_GCS \
                and msg.autopilot != mav.MAV_AUTOPILOT_INVALID:
            self.target = (msg.get_srcSystem(), msg.get_srcComponent())
            self._request_streams()
        return self.target is not None and msg.get_srcSystem() == self.target[0]

    def _dispatch(self, msg, arrival: float) -> None:
        kind = msg.get_type()
        with self._state_lock:
            self._telemetry.heard_at = arrival
        if kind == "HEARTBEAT" and msg.get_srcComponent() == self.target[1]:
            mode, name = self.decode_mode(msg.custom_mode)
            with self._state_lock:
                t = self._telemetry
                t.mode, t.mode_name = mode, name
                t.armed = bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        elif kind == "SYS_STATUS":
            with self._state_lock:
                self._telemetry.battery_pct = msg.battery_remaining if msg.battery_remaining >= 0 else math.nan
        elif kind == "EXTENDED_SYS_STATE":
            with self._state_lock:
                self._telemetry.landed = msg.landed_state == mav.MAV_LANDED_STATE_ON_GROUND
        elif kind == "COMMAND_ACK" and msg.command in CORE_COMMANDS:
            entry = mav.enums["MAV_RESULT"].get(msg.result)
            answer = CommandAnswer(RESULT_OUTCOMES.get(msg.result, REFUSED), entry.name if entry else str(msg.result),
                                   arrival)
            with self._state_lock:
                self._telemetry.answers[CORE_COMMANDS[msg.command]] = answer
        elif kind == "ATTITUDE":
            self._attitude = (msg.roll, msg.pitch, msg.yaw)
        elif kind == "GLOBAL_POSITION_INT" and self.geodetic is not None:
            # relative_alt is above home, and home is the local frame's origin
            z = self.local.origin[2] + msg.relative_alt * 1e-3
            p = self.geodetic.to_map(msg.lat * 1e-7, msg.lon * 1e-7, self.geodetic.height + z)
            self._global = np.array([p[0], p[1], z])
        elif kind == "LOCAL_POSITION_NED":
            self._on_local(msg, arrival)
        elif kind.startswith("MISSION_"):
            try:
                self._mission.put_nowait(msg)
            except queue.Full:
                pass

    def _on_local(self, msg, arrival: float) -> None:
        values = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz)
        if not all(math.isfinite(v) for v in values):
            raise ValueError("LOCAL_POSITION_NED: non-finite")
        sample = TruthSample(t=self._clock.stamp(msg.time_boot_ms, arrival),
                             position=self.local.to_map(values[:3]), velocity=self.local.velocity_to_map(values[3:]),
                             orientation=orientation_in_map(*self._attitude), boot_ms=msg.time_boot_ms,
                             geodetic_position=self._global)
        with self._state_lock:
            self._telemetry.truth = sample
        if self.on_truth is not None:
            self.on_truth(sample)

    def telemetry(self) -> Telemetry:
        with self._state_lock:
            t = self._telemetry
            return Telemetry(t.heard_at, t.armed, t.mode, t.mode_name, t.battery_pct, t.landed, t.truth,
                             dict(t.answers))

    # ---- modes and commands --------------------------------------------------------------------------------
    def decode_mode(self, custom: int) -> tuple[str, str]:
        if self.flavour == PX4:
            main, sub = (custom >> 16) & 0xFF, (custom >> 24) & 0xFF
            for mode, pair in PX4_MODES.items():
                if pair == (main, sub) or (mode == FOLLOW and main == pair[0]):
                    return mode, f"px4 {main}.{sub}"
            return OTHER, f"px4 {main}.{sub}"
        for mode, number in ARDUCOPTER_MODES.items():
            if number == custom:
                return mode, f"ardupilot {custom}"
        return (HOLD if custom in ARDUCOPTER_ALSO_HOLD else OTHER), f"ardupilot {custom}"

    def command(self, command: int, *params: float) -> None:
        """COMMAND_LONG; the same command and params again within RESEND_WINDOW is a resend, and the command
        protocol has a resend count its `confirmation` up (mavlink.io/en/services/command.html)."""
        p = [*params, *([0.0] * (7 - len(params)))]
        key, now = (command, *(round(float(v), 6) if math.isfinite(v) else str(v) for v in p)), time.monotonic()
        with self._send_lock:
            self._resends = {k: v for k, v in self._resends.items() if now - v[1] <= RESEND_WINDOW}
            confirmation = min(self._resends[key][0] + 1, 255) if key in self._resends else 0
            self._resends[key] = (confirmation, now)
        self._send(mav.MAVLink_command_long_message(*self.target, command, confirmation, *p))

    def request_mode(self, mode: str) -> None:
        if self.flavour == PX4:
            main, sub = PX4_MODES[mode]
            self.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)
        else:
            self.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ARDUCOPTER_MODES[mode])

    def arm(self) -> None:
        self.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)

    def takeoff(self, height_above_origin: float) -> None:
        """NAV_TAKEOFF to `height_above_origin` [m] above the local origin (ArduPilot's GUIDED take-off)."""
        self.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, height_above_origin)

    def needs_takeoff_command(self) -> bool:
        """ArduPilot ignores GUIDED targets on the ground; PX4 climbs on an OFFBOARD setpoint."""
        return self.flavour == ARDUPILOT

    def needs_setpoints_before_follow(self) -> bool:
        """PX4 refuses OFFBOARD unless setpoints are already streaming."""
        return self.flavour == PX4

    def send_setpoint(self, position, velocity, yaw: float = math.nan) -> None:
        """Position [m] and velocity [m/s] in the map frame; yaw [rad] CCW from east (NaN: keep heading)."""
        ned, vel = self.local.to_ned(position), self.local.velocity_to_ned(velocity)
        yaw_ned = math.pi / 2.0 - yaw if math.isfinite(yaw) else 0.0
        mask = POSITION_VELOCITY_MASK | (0 if math.isfinite(yaw) else mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE)
        ms = int((time.monotonic() - self._start) * 1000) & 0xFFFFFFFF
        self._send(mav.MAVLink_set_position_target_local_ned_message(
            ms, *self.target, mav.MAV_FRAME_LOCAL_NED, mask, *map(float, ned), *map(float, vel), 0.0, 0.0, 0.0,
            yaw_ned, 0.0))

    # ---- mission protocol ----------------------------------------------------------------------------------
    def first_item_is_home(self) -> bool:
        return self.flavour == ARDUPILOT

    def mission_messages(self, items: list[MissionItem]) -> list:
        """MISSION_ITEM_INT of each item: global (relative altitude) with a geodetic origin, local NED else."""
        out = []
        for seq, item in enumerate(items):
            p = np.asarray(item.position, dtype=float)
            if self.geodetic is not None:
                lat, lon, _ = self.geodetic.to_geodetic(p)
                frame, x, y, z = (mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, round(lat * 1e7), round(lon * 1e7),
                                  float(p[2] - self.local.origin[2]))
            else:
                n, e, d = self.local.to_ned(p)
                frame, x, y, z = mav.MAV_FRAME_LOCAL_NED, round(n * 1e4), round(e * 1e4), float(d)
            out.append(mav.MAVLink_mission_item_int_message(
                *self.target, seq, frame, item.command, 0, 1, item.hold_s, 0.0, 0.0, math.nan, x, y, z,
                mav.MAV_MISSION_TYPE_MISSION))
        return out

    def _drain_mission(self) -> None:
        while not self._mission.empty():
            self._mission.get_nowait()

    def _await(self, kinds: tuple[str, ...], timeout: float):
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            try:
                msg = self._mission.get(timeout=left)
            except queue.Empty:
                return None
            if msg.get_type() in kinds:
                return msg
        return None

    def upload_mission(self, items: list[MissionItem], log: Callable[[str], None] = lambda s: None) -> int:
        """Send the mission item by item as the vehicle asks; returns how many requests were repeats."""
        messages = self.mission_messages(items)
        self._drain_mission()
        count = mav.MAVLink_mission_count_message(*self.target, len(messages), mav.MAV_MISSION_TYPE_MISSION)
        last_sent, tries, repeats, served = count, 0, 0, set()
        self._send(count)
        while True:
            msg = self._await(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), MISSION_TIMEOUT)
            if msg is None:
                tries += 1
                if tries >= MISSION_TRIES:
                    raise MissionError(f"mission upload: no answer after {MISSION_TRIES} tries")
                self._send(last_sent)
                continue
            if msg.get_type() == "MISSION_ACK":
                if msg.type == mav.MAV_MISSION_ACCEPTED:
                    if len(served) == len(messages):
                        return repeats
                    continue  # a late copy of an earlier transfer's ACK: not an error code, so not an end
                raise MissionError(f"mission upload refused: {mission_result(msg.type)}")
            if not 0 <= msg.seq < len(messages):
                raise MissionError(f"mission upload: vehicle asked for item {msg.seq} of {len(messages)}")
            if msg.seq in served:
                repeats += 1
                log(f"mission item {msg.seq} requested again")
            served.add(msg.seq)
            last_sent, tries = messages[msg.seq], 0
            self._send(last_sent)

    def download_mission(self) -> list:
        """Read the mission back item by item (MISSION_REQUEST_LIST, then MISSION_REQUEST_INT per seq)."""
        self._drain_mission()
        request = mav.MAVLink_mission_request_list_message(*self.target, mav.MAV_MISSION_TYPE_MISSION)
        count = self._ask(request, ("MISSION_COUNT",), lambda m: True)
        items = []
        for seq in range(count.count):
            ask = mav.MAVLink_mission_request_int_message(*self.target, seq, mav.MAV_MISSION_TYPE_MISSION)
            items.append(self._ask(ask, ("MISSION_ITEM_INT",), lambda m, s=seq: m.seq == s))
        self._send(mav.MAVLink_mission_ack_message(*self.target, mav.MAV_MISSION_ACCEPTED,
                                                   mav.MAV_MISSION_TYPE_MISSION))
        return items

    def _ask(self, request, kinds: tuple[str, ...], wanted: Callable) -> object:
        for _ in range(MISSION_TRIES):
            self._send(request)
            deadline = time.monotonic() + MISSION_TIMEOUT
            while (left := deadline - time.monotonic()) > 0:
                msg = self._await((*kinds, "MISSION_ACK"), left)
                if msg is None:
                    break
                if msg.get_type() == "MISSION_ACK":
                    if msg.type == mav.MAV_MISSION_ACCEPTED:
                        continue  # the upload's ACK again (its last item came twice): only an error code ends this
                    raise MissionError(f"mission read-back refused: {mission_result(msg.type)}")
                if wanted(msg):
                    return msg
        raise MissionError(f"mission read-back: no {kinds[0]} after {MISSION_TRIES} tries")

    def item_matches(self, sent, got) -> str:
        """'' when a read-back item is the one sent, else what differs. A frame reads back as its synonym (the
        common set makes each *_INT global frame the same as its float twin; ArduPilot stores a relative-altitude
        flag, not the number) and a height to the centimetre ArduPilot keeps."""
        if SAME_FRAME.get(sent.frame, sent.frame) != SAME_FRAME.get(got.frame, got.frame):
            return f"item {sent.seq}: frame sent {sent.frame}, read back {got.frame}"
        for name in ("seq", "command", "x", "y"):
            if getattr(sent, name) != getattr(got, name):
                return f"item {sent.seq}: {name} sent {getattr(sent, name)}, read back {getattr(got, name)}"
        if abs(sent.z - got.z) > READ_BACK_HEIGHT_TOLERANCE:
            return f"item {sent.seq}: z sent {sent.z}, read back {got.z}"
        return ""
