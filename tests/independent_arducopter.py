"""An ArduCopter-like multicopter on MAVLink 2 over UDP (127.0.0.1), the ArduPilot flavour of independent_vehicle.py:
written apart from the project from the MAVLink specification and ArduPilot's documentation only (ardupilot.org:
"Copter Commands in Guided Mode", "Get and Set FlightMode", "Requesting Data From The Autopilot", "Arming and
Disarming", the Copter parameter list and failsafe pages), with numbers of its own.

What it follows, and where from:
- Heartbeat: system 9 (SYSID_THISMAV set to 9), the autopilot at component 1 as MAV_TYPE_QUADROTOR /
  MAV_AUTOPILOT_ARDUPILOTMEGA, custom_mode the Copter flight-mode number (FLTMODE1's list: STABILIZE 0, GUIDED 4,
  LOITER 5, RTL 6, LAND 9, POSHOLD 16, BRAKE 17, SMART_RTL 21), booting in STABILIZE; a companion computer of the same
  system (component 191, MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID) heartbeats first and answers no
  commands.
- Telemetry: nothing but HEARTBEAT until asked for, by MAV_CMD_SET_MESSAGE_INTERVAL (one message; -1 off, 0 its
  default, here off), REQUEST_DATA_STREAM (groups: EXTENDED_STATUS, POSITION, EXTRA1, EXTRA3, ALL; rate in Hz,
  start_stop 0 stops) or MAV_CMD_REQUEST_MESSAGE (once); HOME_POSITION also on MAV_CMD_GET_HOME_POSITION.
- Commands: every COMMAND_LONG / COMMAND_INT gets a COMMAND_ACK; refusals are MAV_RESULT_FAILED with a STATUSTEXT
  saying why, as ArduPilot gives them: arming while a pre-arm check fails (the first 2.5 s after boot and
  `--prearm-rejects` attempts: "PreArm: ..."; param2 21196 forces), in a mode that cannot arm (LAND, RTL, BRAKE,
  AUTO), or a disarm in the air without 21196; a mode it cannot enter (STABILIZE in the air: no pilot here) or does
  not simulate (AUTO, ACRO, ALT_HOLD, CIRCLE and the rest; SMART_RTL is flown as RTL, its fall-back); a take-off when
  not armed, not landed, not in a mode with a take-off, or not upwards. Unknown commands: MAV_RESULT_UNSUPPORTED.
  SET_MODE (message 11) is answered with a COMMAND_ACK whose command is 11. MAV_CMD_DO_SET_MODE: param1
  MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 the mode number. MAV_CMD_NAV_TAKEOFF param7 is the height above home [m];
  NAV_LAND, NAV_RETURN_TO_LAUNCH, NAV_LOITER_UNLIM change mode; DO_PAUSE_CONTINUE 0 stops a GUIDED vehicle where it
  is.
- GUIDED: SET_POSITION_TARGET_LOCAL_NED is taken only in GUIDED, in MAV_FRAME_LOCAL_NED (from the EKF origin, here
  where it booted), LOCAL_OFFSET_NED, BODY_NED or BODY_OFFSET_NED, with the type_mask combinations ArduPilot
  documents (position, velocity, acceleration, position + velocity, position + velocity + acceleration; all three
  axes of each); a target while the vehicle is landed (armed but no MAV_CMD_NAV_TAKEOFF yet, or landed again) is
  not flown. A target is a moving point: its position (where the vehicle is, if it has none) advances with its
  velocity and acceleration until the next one. GUID_TIMEOUT (`--guid-timeout`, 3 s) after the last target with a
  velocity or acceleration, those are dropped and the point stops; a position target alone has no timeout.
- Failsafes: GCS failsafe (FS_GCS_ENABLE, `--fs-gcs-enable`: 0 off (ArduPilot's default), 1 RTL, 3 SmartRTL or RTL,
  4 SmartRTL or LAND, 5 LAND) when no HEARTBEAT from system SYSID_MYGCS (255) for FS_GCS_TIMEOUT (5 s), only once a
  GCS has been heard; landed it disarms; it stays in the failsafe's mode when the GCS returns. Auto-disarm
  DISARM_DELAY (10 s) after arming or landing without flying; LAND disarms 1 s after touching down.
- Mission: item 0 is home. An upload's item 0 is taken and dropped (the home of the plan does not move the
  vehicle's); a download's item 0 is the vehicle's home (MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL, altitude above
  mean sea level). Items are kept as ArduPilot keeps a location: latitude and longitude in 1e-7 degrees, altitude
  in whole centimetres, a relative / terrain / absolute flag, so they come back in MAV_FRAME_GLOBAL_RELATIVE_ALT (3),
  GLOBAL_TERRAIN_ALT (10) or GLOBAL (0), which the MAVLink common set makes the synonyms of the *_INT frames it
  supersedes. The vehicle asks with MISSION_REQUEST_INT, again each second an item does not come, and cancels
  (MAV_MISSION_OPERATION_CANCELLED) 8 s after the last; an item out of sequence is dropped and the expected one
  asked for; local frames are MAV_MISSION_UNSUPPORTED_FRAME. Home is where it boots, and where it arms.

Numbers (its own, ArduCopter-like): horizontal speed <= 5.0 m/s, acceleration <= 3.5 m/s^2; climb <= 2.5 m/s,
descent <= 1.5 m/s, vertical acceleration <= 2.0 m/s^2; a position loop of 1.0 /s over a velocity loop of 2.0 /s
with an integral of 1.0 /s^2 (PSC_POSXY_P, PSC_VELXY_P / _I defaults) against a steady wind of (-0.3, 0.2, 0)
m/s^2; LAND at 0.5 m/s (LAND_SPEED) below 10 m; RTL at 15 m (RTL_ALT).

The loop, the clock (kernel arrival times), the 40 Hz state log and the `--report` JSON are independent_vehicle.py's;
the report adds the STATUSTEXTs sent and the GUIDED targets not flown, by reason.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field

import independent_vehicle as base
from independent_vehicle import ACC_BITS, POS_BITS, VEL_BITS, YAW_BIT, Airframe, Limits, Target, mav

SYSTEM_ID = 9
AUTOPILOT_COMPONENT = 1  # MAV_COMP_ID_AUTOPILOT1
COMPANION_COMPONENT = 191  # MAV_COMP_ID_ONBOARD_COMPUTER
FORCE = 21196
PREARM_AFTER_BOOT_S = 2.5
ITEM_RETRY_S = 1.0
UPLOAD_TIMEOUT_S = 8.0
MAX_ITEMS = 700
LAND_DETECT_S = 1.0
LAND_ALT_LOW = 10.0
RTL_ALT = 15.0

STABILIZE, ACRO, ALT_HOLD, AUTO, GUIDED, LOITER, RTL, CIRCLE, LAND = 0, 1, 2, 3, 4, 5, 6, 7, 9
POSHOLD, BRAKE, SMART_RTL = 16, 17, 21
MODE_NAMES = {STABILIZE: "STABILIZE", ACRO: "ACRO", ALT_HOLD: "ALT_HOLD", AUTO: "AUTO", GUIDED: "GUIDED",
              LOITER: "LOITER", RTL: "RTL", CIRCLE: "CIRCLE", LAND: "LAND", POSHOLD: "POSHOLD", BRAKE: "BRAKE",
              SMART_RTL: "SMART_RTL"}
SIMULATED = {STABILIZE, GUIDED, LOITER, RTL, LAND, POSHOLD, BRAKE, SMART_RTL}
ARMABLE = {STABILIZE, ALT_HOLD, ACRO, GUIDED, LOITER, POSHOLD}
WITH_TAKEOFF = {GUIDED, LOITER, POSHOLD}
HOLDING = {LOITER, POSHOLD, BRAKE}

LOCAL_FRAMES = (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_OFFSET_NED, mav.MAV_FRAME_BODY_NED,
                mav.MAV_FRAME_BODY_OFFSET_NED)
TARGET_FIELDS = ({"pos"}, {"vel"}, {"acc"}, {"pos", "vel"}, {"pos", "vel", "acc"})
RELATIVE, TERRAIN, ABSOLUTE = "relative", "terrain", "absolute"
FRAME_KIND = {mav.MAV_FRAME_GLOBAL: ABSOLUTE, mav.MAV_FRAME_GLOBAL_INT: ABSOLUTE,
              mav.MAV_FRAME_GLOBAL_RELATIVE_ALT: RELATIVE, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: RELATIVE,
              mav.MAV_FRAME_GLOBAL_TERRAIN_ALT: TERRAIN, mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: TERRAIN}
FRAME_OF_KIND = {ABSOLUTE: mav.MAV_FRAME_GLOBAL, RELATIVE: mav.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                 TERRAIN: mav.MAV_FRAME_GLOBAL_TERRAIN_ALT}
MISSION_COMMANDS = (mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LOITER_UNLIM, mav.MAV_CMD_NAV_LOITER_TURNS,
                    mav.MAV_CMD_NAV_LOITER_TIME, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, mav.MAV_CMD_NAV_LAND,
                    mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_SPLINE_WAYPOINT, mav.MAV_CMD_DO_CHANGE_SPEED,
                    mav.MAV_CMD_CONDITION_DELAY, mav.MAV_CMD_CONDITION_YAW, mav.MAV_CMD_DO_JUMP)

M = mav  # message ids
STREAM_GROUPS = {
    mav.MAV_DATA_STREAM_EXTENDED_STATUS: (M.MAVLINK_MSG_ID_SYS_STATUS,),
    mav.MAV_DATA_STREAM_POSITION: (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED),
    mav.MAV_DATA_STREAM_EXTRA1: (M.MAVLINK_MSG_ID_ATTITUDE,),
    mav.MAV_DATA_STREAM_EXTRA3: (M.MAVLINK_MSG_ID_BATTERY_STATUS, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE),
}
STREAMS = {M.MAVLINK_MSG_ID_HEARTBEAT: 1.0, M.MAVLINK_MSG_ID_SYS_STATUS: 0.0,
           M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 0.0, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 0.0,
           M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 0.0, M.MAVLINK_MSG_ID_ATTITUDE: 0.0,
           M.MAVLINK_MSG_ID_HOME_POSITION: 0.0, M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.0,
           M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: 0.0}
CAPABILITIES = (mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2)


def copter_limits() -> Limits:
    return Limits(speed_xy=5.0, accel_xy=3.5, climb=2.5, descent=1.5, accel_z=2.0, pos_gain=1.0, vel_gain=2.0,
                  vel_integral=1.0, wind=(-0.3, 0.2, 0.0), takeoff_alt=0.0, land_speed=0.5,
                  disarm_after_land_s=LAND_DETECT_S, disarm_preflight_s=10.0)


@dataclass
class GuidedTarget:
    """A GUIDED target in the EKF origin's NED frame: a point moving with its velocity and acceleration."""
    pos: list[float]
    vel: list[float]
    acc: list[float]
    received: float
    timed_out: bool = False


@dataclass
class Item:
    """A mission item as ArduPilot stores it: integer location, altitude in cm, what the altitude is above."""
    command: int
    kind: str  # relative | terrain | absolute | mission
    lat: int
    lon: int
    alt_cm: int
    params: list[float] = field(default_factory=list)
    autocontinue: int = 1


class ArduCopter(base.Vehicle):
    system_id, component_id, companion_id = SYSTEM_ID, AUTOPILOT_COMPONENT, COMPANION_COMPONENT
    streams, stream_refusal, fastest_interval = STREAMS, mav.MAV_RESULT_FAILED, 0.0025

    def __init__(self, args: argparse.Namespace) -> None:
        super().__init__(args)
        self.limits = copter_limits()
        self.frame = Airframe(self.limits)
        self.mode = STABILIZE
        self.flying = False  # ArduPilot's "not land_complete"
        self.airborne = False
        self.landed_since = self.boot
        self.takeoff_alt: float | None = None
        self.guided: GuidedTarget | None = None
        self.paused = False
        self.rtl_phase = ""
        self.items: list[Item] = []  # the mission after home
        self.upload_items: list[Item] = []
        self.last_item_at = 0.0
        self.mygcs_heard: float | None = None
        self.gcs_failsafe = False
        self.report.update({"statustext": [], "targets_not_flown": {}, "mode_changes": []})

    # ---- names and output
    def mode_name(self, mode: int | None = None) -> str:
        mode = self.mode if mode is None else mode
        return MODE_NAMES.get(mode, f"MODE{mode}")

    def statustext(self, severity: int, text: str) -> None:
        self.say(f"STATUSTEXT {text}")
        self.report["statustext"].append(text)
        self.autopilot.statustext_send(severity, text.encode()[:50])

    def set_mode(self, mode: int, why: str) -> None:
        if mode != self.mode:
            self.say(f"mode {self.mode_name()} -> {self.mode_name(mode)} ({why})")
            self.report["mode_changes"].append([round(self.t - self.boot, 3), self.mode_name(mode), why])
        self.mode = mode
        self.paused = False
        self.guided = None
        if mode in HOLDING or mode in (GUIDED, LAND):
            self.hold_point = list(self.frame.pos)
        if mode == RTL:
            self.rtl_phase = "climb"

    # ---- the flight
    def target(self) -> Target | None:
        if not self.armed or not self.flying:
            return None  # landed: motors at idle, nothing flown
        if self.mode == GUIDED:
            return self.guided_target()
        if self.mode in HOLDING:
            return Target(pos=list(self.hold_point))
        if self.mode == LAND:
            speed = self.limits.descent if -self.frame.pos[2] > LAND_ALT_LOW else self.limits.land_speed
            return Target(pos=[self.hold_point[0], self.hold_point[1], None], vel=[0.0, 0.0, speed])
        if self.mode in (RTL, SMART_RTL):
            return self.rtl_target()
        return Target(pos=list(self.frame.pos))

    def guided_target(self) -> Target:
        if self.takeoff_alt is not None:
            return Target(pos=[self.hold_point[0], self.hold_point[1], -self.takeoff_alt])
        g = self.guided
        if g is None or self.paused:
            return Target(pos=list(self.hold_point))
        moving = any(v != 0.0 for v in g.vel + g.acc)
        age = self.t - g.received
        if moving and age > self.args.guid_timeout and not g.timed_out:
            g.timed_out = True
            self.say(f"GUIDED target {age:.2f} s old (GUID_TIMEOUT {self.args.guid_timeout:g} s): stopping")
            timeout = self.args.guid_timeout
            g.pos = [g.pos[i] + g.vel[i] * timeout + 0.5 * g.acc[i] * timeout**2 for i in range(3)]
            g.vel, g.acc = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        if g.timed_out:
            return Target(pos=list(g.pos))
        moved = [g.pos[i] + g.vel[i] * age + 0.5 * g.acc[i] * age * age for i in range(3)]
        vel = [g.vel[i] + g.acc[i] * age for i in range(3)]
        return Target(pos=moved, vel=vel, acc=list(g.acc))

    def rtl_target(self) -> Target:
        p = self.frame.pos
        climb_to = -max(RTL_ALT, -p[2])
        if self.rtl_phase == "climb":
            if p[2] <= climb_to + 0.2:
                self.rtl_phase = "return"
            return Target(pos=[p[0] if self.hold_point is None else self.hold_point[0],
                               p[1] if self.hold_point is None else self.hold_point[1], climb_to])
        if self.rtl_phase == "return":
            if math.hypot(p[0], p[1]) < 0.5:
                self.rtl_phase = "land"
                self.hold_point = [0.0, 0.0, p[2]]
            return Target(pos=[0.0, 0.0, climb_to])
        speed = self.limits.descent if -p[2] > LAND_ALT_LOW else self.limits.land_speed
        return Target(pos=[0.0, 0.0, None], vel=[0.0, 0.0, speed])

    def after_step(self) -> None:
        if not self.armed:
            return
        self.battery = max(0.0, self.battery - 0.04 * base.STEP_S)
        if self.takeoff_alt is not None and -self.frame.pos[2] >= self.takeoff_alt - 0.1:
            self.say(f"take-off to {self.takeoff_alt:g} m complete")
            self.hold_point = [self.frame.pos[0], self.frame.pos[1], -self.takeoff_alt]
            self.takeoff_alt = None
        if self.flying:
            if not self.frame.on_ground:
                self.airborne, self.landed_since = True, self.t
            elif self.airborne and self.t - self.landed_since >= LAND_DETECT_S:
                self.flying = self.airborne = False
                self.say("landed")
                if self.mode in (LAND, RTL, SMART_RTL):
                    self.disarm("landed in " + self.mode_name())
            return
        if self.t - self.landed_since >= self.limits.disarm_preflight_s:
            self.disarm(f"landed for DISARM_DELAY {self.limits.disarm_preflight_s:g} s")

    def failsafes(self) -> None:
        if self.args.fs_gcs_enable == 0 or self.mygcs_heard is None or self.gcs_failsafe:
            return
        silent = self.t - self.mygcs_heard
        if silent <= self.args.fs_gcs_timeout:
            return
        self.gcs_failsafe = True
        self.statustext(mav.MAV_SEVERITY_CRITICAL, "GCS Failsafe")
        if not self.armed:
            return
        if not self.flying:
            self.disarm("GCS failsafe while landed")
            return
        action = {1: RTL, 3: RTL, 4: LAND, 5: LAND}.get(self.args.fs_gcs_enable, LAND)
        self.set_mode(action, f"GCS failsafe: no heartbeat from {self.args.sysid_mygcs} for {silent:.1f} s")

    def disarm(self, why: str) -> None:
        super().disarm(why)
        self.flying = self.airborne = False
        self.takeoff_alt, self.guided = None, None
        self.landed_since = self.t
        self.statustext(mav.MAV_SEVERITY_INFO, "Disarming motors")

    # ---- messages in
    def on_heartbeat(self, msg) -> None:
        super().on_heartbeat(msg)
        if msg.get_srcSystem() == self.args.sysid_mygcs:
            self.mygcs_heard = self.t
            if self.gcs_failsafe:
                self.gcs_failsafe = False
                self.statustext(mav.MAV_SEVERITY_INFO, "GCS Failsafe Cleared")

    def companion_command(self, msg) -> None:
        """The companion computer runs no command handler: nothing answers (a ground station must not wait on it)."""

    def command(self, msg, params: list[float], confirmation: int | None) -> None:
        handlers = {mav.MAV_CMD_COMPONENT_ARM_DISARM: self.cmd_arm, mav.MAV_CMD_DO_SET_MODE: self.cmd_set_mode,
                    mav.MAV_CMD_SET_MESSAGE_INTERVAL: self.cmd_interval, mav.MAV_CMD_NAV_TAKEOFF: self.cmd_takeoff,
                    mav.MAV_CMD_NAV_LAND: lambda p: self.cmd_mode(LAND),
                    mav.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda p: self.cmd_mode(RTL),
                    mav.MAV_CMD_NAV_LOITER_UNLIM: lambda p: self.cmd_mode(LOITER),
                    mav.MAV_CMD_DO_PAUSE_CONTINUE: self.cmd_pause, mav.MAV_CMD_REQUEST_MESSAGE: self.cmd_request,
                    mav.MAV_CMD_GET_HOME_POSITION: lambda p: self.cmd_request([M.MAVLINK_MSG_ID_HOME_POSITION]),
                    mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                        lambda p: self.cmd_request([M.MAVLINK_MSG_ID_AUTOPILOT_VERSION]),
                    mav.MAV_CMD_DO_SET_HOME: self.cmd_set_home}
        handler = handlers.get(msg.command)
        result = handler(params) if handler else mav.MAV_RESULT_UNSUPPORTED
        self.record_command(msg.command, params, confirmation, result, msg)
        self.autopilot.command_ack_send(msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())

    def record_command(self, command: int, params: list[float], confirmation: int | None, result: int, msg) -> None:
        shown = [round(p, 3) if math.isfinite(p) else str(p) for p in params]
        self.report["commands"].append({"t": round(self.t - self.boot, 3), "command": command, "params": shown[:3],
                                        "param7": shown[6] if len(shown) > 6 else None,
                                        "confirmation": confirmation, "result": result,
                                        "from": list(self.sender(msg)),
                                        "to": [getattr(msg, "target_system", 0), getattr(msg, "target_component", 0)]})
        if command != mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            self.say(f"command {command} {shown[:3]} p7 {shown[6] if len(shown) > 6 else '-'} "
                     f"confirmation {confirmation}: result {result}")

    def cmd_arm(self, params: list[float]) -> int:
        if params[0] == 1.0:
            if self.armed:
                return mav.MAV_RESULT_ACCEPTED
            if params[1] != FORCE and (self.prearm_rejects > 0 or self.t - self.boot < PREARM_AFTER_BOOT_S):
                self.prearm_rejects = max(0, self.prearm_rejects - 1)
                self.statustext(mav.MAV_SEVERITY_CRITICAL, "PreArm: EKF3 waiting for GPS config data")
                return mav.MAV_RESULT_FAILED
            if self.mode not in ARMABLE:
                self.statustext(mav.MAV_SEVERITY_CRITICAL, "Arm: Mode not armable")
                return mav.MAV_RESULT_FAILED
            self.armed, self.landed_since, self.flying, self.airborne = True, self.t, False, False
            self.home = (*base.geodetic_of(self.frame.pos[0], self.frame.pos[1], self.home[:2]),
                         self.home[2] - self.frame.pos[2])
            self.integral_reset()
            self.say(f"armed in {self.mode_name()}")
            self.statustext(mav.MAV_SEVERITY_INFO, "Arming motors")
            return mav.MAV_RESULT_ACCEPTED
        if params[0] == 0.0:
            if not self.armed:
                return mav.MAV_RESULT_ACCEPTED
            if self.flying and params[1] != FORCE:
                self.statustext(mav.MAV_SEVERITY_CRITICAL, "Disarm: not landed")
                return mav.MAV_RESULT_FAILED
            self.disarm("commanded")
            return mav.MAV_RESULT_ACCEPTED
        return mav.MAV_RESULT_DENIED

    def cmd_set_mode(self, params: list[float]) -> int:
        if not int(params[0]) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return mav.MAV_RESULT_UNSUPPORTED
        return self.cmd_mode(int(params[1]))

    def cmd_mode(self, mode: int) -> int:
        if mode not in SIMULATED:
            self.statustext(mav.MAV_SEVERITY_WARNING, f"Mode change to {self.mode_name(mode)} failed: not simulated")
            return mav.MAV_RESULT_FAILED
        if mode == STABILIZE and self.flying:
            self.statustext(mav.MAV_SEVERITY_WARNING, "Mode change to STABILIZE failed: no pilot here")
            return mav.MAV_RESULT_FAILED
        if mode == SMART_RTL:
            mode = RTL  # no path kept: SmartRTL's documented fall-back
        if mode != self.mode:
            self.set_mode(mode, "commanded")
        return mav.MAV_RESULT_ACCEPTED

    def cmd_takeoff(self, params: list[float]) -> int:
        alt = params[6]
        if not self.armed or self.flying or self.mode not in WITH_TAKEOFF or not math.isfinite(alt) \
                or alt <= -self.frame.pos[2]:
            self.say(f"take-off refused: armed {self.armed}, flying {self.flying}, {self.mode_name()}, to {alt}")
            return mav.MAV_RESULT_FAILED
        self.flying, self.airborne, self.takeoff_alt = True, False, alt
        self.hold_point = list(self.frame.pos)
        self.guided = None
        return mav.MAV_RESULT_ACCEPTED

    def cmd_pause(self, params: list[float]) -> int:
        if self.mode != GUIDED or params[0] not in (0.0, 1.0):
            return mav.MAV_RESULT_FAILED
        if params[0] == 0.0:
            self.paused, self.guided, self.hold_point = True, None, list(self.frame.pos)
        else:
            self.paused = False
        return mav.MAV_RESULT_ACCEPTED

    def cmd_set_home(self, params: list[float]) -> int:
        if params[0] == 1.0:
            self.home = (*base.geodetic_of(self.frame.pos[0], self.frame.pos[1], self.home[:2]),
                         self.home[2] - self.frame.pos[2])
            return mav.MAV_RESULT_ACCEPTED
        return mav.MAV_RESULT_FAILED  # a given location: not simulated

    def on_set_mode(self, msg) -> None:
        result = (self.cmd_mode(msg.custom_mode) if msg.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                  else mav.MAV_RESULT_UNSUPPORTED)
        self.record_command(M.MAVLINK_MSG_ID_SET_MODE, [float(msg.base_mode), float(msg.custom_mode)], None,
                            result, msg)
        self.autopilot.command_ack_send(M.MAVLINK_MSG_ID_SET_MODE, result, 0, 0, msg.get_srcSystem(),
                                        msg.get_srcComponent())

    def on_request_data_stream(self, msg) -> None:
        groups = list(STREAM_GROUPS) if msg.req_stream_id == mav.MAV_DATA_STREAM_ALL else [msg.req_stream_id]
        for group in groups:
            for msg_id in STREAM_GROUPS.get(group, ()):
                on = msg.start_stop and msg.req_message_rate > 0
                self.intervals[msg_id] = 1.0 / msg.req_message_rate if on else 0.0
                self.due[msg_id] = self.t
        self.report.setdefault("data_streams", []).append([msg.req_stream_id, msg.req_message_rate, msg.start_stop])

    def not_flown(self, why: str) -> None:
        self.report["targets_not_flown"][why] = self.report["targets_not_flown"].get(why, 0) + 1

    def on_set_position_target_local_ned(self, msg) -> None:
        key = f"frame {msg.coordinate_frame} mask 0x{msg.type_mask:04x}"
        self.report["setpoints"][key] = self.report["setpoints"].get(key, 0) + 1
        if self.mode != GUIDED:
            return self.not_flown(f"in {self.mode_name()}")
        used = {name for name, bits in (("pos", POS_BITS), ("vel", VEL_BITS), ("acc", ACC_BITS))
                if msg.type_mask & bits != bits}
        if msg.coordinate_frame not in LOCAL_FRAMES:
            return self.not_flown(f"frame {msg.coordinate_frame}")
        if used not in TARGET_FIELDS or any(msg.type_mask & bits not in (0, bits) for bits in (POS_BITS, VEL_BITS,
                                                                                                  ACC_BITS)):
            return self.not_flown(f"mask 0x{msg.type_mask:04x}")
        if not self.armed or not self.flying:
            return self.not_flown("landed")
        if self.paused:
            return self.not_flown("paused")
        values = [msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz, msg.afx, msg.afy, msg.afz]
        if not all(math.isfinite(v) for v in values):
            return self.not_flown("not finite")
        pos, vel, acc = [msg.x, msg.y, msg.z], [msg.vx, msg.vy, msg.vz], [msg.afx, msg.afy, msg.afz]
        if msg.coordinate_frame in (mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED):
            c, s = math.cos(self.frame.yaw), math.sin(self.frame.yaw)
            vel = [c * vel[0] - s * vel[1], s * vel[0] + c * vel[1], vel[2]]
            acc = [c * acc[0] - s * acc[1], s * acc[0] + c * acc[1], acc[2]]
            if msg.coordinate_frame == mav.MAV_FRAME_BODY_OFFSET_NED:
                pos = [c * pos[0] - s * pos[1], s * pos[0] + c * pos[1], pos[2]]
        if msg.coordinate_frame in (mav.MAV_FRAME_LOCAL_OFFSET_NED, mav.MAV_FRAME_BODY_OFFSET_NED):
            pos = [pos[i] + self.frame.pos[i] for i in range(3)]
        self.takeoff_alt = None  # a target replaces the take-off
        # without a position, the moving point starts where the vehicle is
        self.guided = GuidedTarget(pos=pos if "pos" in used else list(self.frame.pos),
                                   vel=vel if "vel" in used else [0.0] * 3,
                                   acc=acc if "acc" in used else [0.0] * 3, received=self.t)
        if not msg.type_mask & YAW_BIT and math.isfinite(msg.yaw):
            self.frame.yaw = msg.yaw

    # ---- mission protocol: item 0 is home
    def on_mission_count(self, msg) -> None:
        peer, kind = self.sender(msg), getattr(msg, "mission_type", 0)
        if kind != mav.MAV_MISSION_TYPE_MISSION:
            return self.mission_ack(peer, mav.MAV_MISSION_UNSUPPORTED, kind)
        if msg.count > MAX_ITEMS:
            return self.mission_ack(peer, mav.MAV_MISSION_NO_SPACE)
        if msg.count <= 1:  # nothing, or home alone: no mission
            self.items = []
            return self.mission_ack(peer, mav.MAV_MISSION_ACCEPTED)
        self.upload = base.Upload(msg.count, kind, peer)
        self.upload_items, self.last_item_at = [], self.t
        self.report["mission_uploads"].append({"count": msg.count, "rerequests": 0, "out_of_sequence": 0,
                                               "result": None})
        self.request_item(0)

    def request_item(self, seq: int) -> None:
        up = self.upload
        self.autopilot.mission_request_int_send(up.peer[0], up.peer[1], seq, up.mission_type)
        up.deadline = self.t + ITEM_RETRY_S

    def on_mission_item_int(self, msg) -> None:
        up = self.upload
        if up is None:
            done = self.report["mission_uploads"]
            if done and done[-1]["result"] == mav.MAV_MISSION_ACCEPTED and msg.seq == len(self.items):
                self.mission_ack(self.sender(msg), mav.MAV_MISSION_ACCEPTED)  # the last item again: our ACK was lost
            return
        record = self.report["mission_uploads"][-1]
        if msg.seq != len(up.items):
            record["out_of_sequence"] += 1
            return self.request_item(len(up.items))
        every = self.args.drop_item_every
        if every and (msg.seq + 1) % every == 0 and msg.seq not in up.dropped:
            up.dropped.add(msg.seq)  # lost on the way: the vehicle asks again after ITEM_RETRY_S
            return
        item, error = self.stored(msg)
        if error is not None:
            self.statustext(mav.MAV_SEVERITY_WARNING, f"Mission: item {msg.seq} refused ({error})")
            record["result"] = error
            self.upload = None
            return self.mission_ack(up.peer, error)
        up.items.append(msg)
        self.last_item_at = self.t
        if msg.seq > 0:
            self.upload_items.append(item)
        if len(up.items) < up.count:
            return self.request_item(len(up.items))
        self.items, self.upload = self.upload_items, None
        record["result"] = mav.MAV_MISSION_ACCEPTED
        self.report["mission"] = [{"seq": i.seq, "frame": i.frame, "command": i.command, "x": i.x, "y": i.y,
                                   "z": i.z, "params": [i.param1, i.param2, i.param3, i.param4]} for i in up.items]
        self.say(f"mission accepted: home + {len(self.items)} items ({record['rerequests']} re-requested)")
        self.mission_ack(up.peer, mav.MAV_MISSION_ACCEPTED)

    def stored(self, msg) -> tuple[Item | None, int | None]:
        if getattr(msg, "mission_type", 0) != self.upload.mission_type:
            return None, mav.MAV_MISSION_INVALID
        if msg.seq == 0:
            return None, None  # the home slot: taken, and dropped
        if msg.command not in MISSION_COMMANDS:
            return None, mav.MAV_MISSION_UNSUPPORTED
        params = [msg.param1, msg.param2, msg.param3, msg.param4]
        if msg.frame == mav.MAV_FRAME_MISSION:
            return Item(msg.command, "mission", msg.x, msg.y, round(msg.z * 100), params, msg.autocontinue), None
        if msg.frame not in FRAME_KIND:
            return None, mav.MAV_MISSION_UNSUPPORTED_FRAME
        if not -90e7 <= msg.x <= 90e7:
            return None, mav.MAV_MISSION_INVALID_PARAM5_X
        if not -180e7 <= msg.y <= 180e7:
            return None, mav.MAV_MISSION_INVALID_PARAM6_Y
        if not math.isfinite(msg.z) or abs(msg.z) > 8e4:
            return None, mav.MAV_MISSION_INVALID_PARAM7
        return Item(msg.command, FRAME_KIND[msg.frame], msg.x, msg.y, round(msg.z * 100), params,
                    msg.autocontinue), None

    def mission_timeouts(self) -> None:
        up = self.upload
        if up is None or self.t < up.deadline:
            return
        if self.t - self.last_item_at > UPLOAD_TIMEOUT_S:
            self.statustext(mav.MAV_SEVERITY_WARNING, "Mission upload timeout")
            self.report["mission_uploads"][-1]["result"] = mav.MAV_MISSION_OPERATION_CANCELLED
            self.upload = None
            return self.mission_ack(up.peer, mav.MAV_MISSION_OPERATION_CANCELLED)
        self.report["mission_uploads"][-1]["rerequests"] += 1
        self.say(f"re-requesting mission item {len(up.items)}")
        self.request_item(len(up.items))

    def on_mission_request_list(self, msg) -> None:
        kind = getattr(msg, "mission_type", 0)
        self.report["mission_downloads"].append({"requests": [], "ack": None})
        self.autopilot.mission_count_send(msg.get_srcSystem(), msg.get_srcComponent(),
                                          1 + len(self.items) if kind == 0 else 0, kind)

    def item_out(self, seq: int) -> tuple:
        """(frame, command, params, x, y, z, autocontinue) of download item `seq`; 0 is the vehicle's home."""
        if seq == 0:
            return (mav.MAV_FRAME_GLOBAL, mav.MAV_CMD_NAV_WAYPOINT, [0.0] * 4, int(round(self.home[0] * 1e7)),
                    int(round(self.home[1] * 1e7)), float(self.home[2]), 1)
        i = self.items[seq - 1]
        frame = mav.MAV_FRAME_MISSION if i.kind == "mission" else FRAME_OF_KIND[i.kind]
        return frame, i.command, i.params, i.lat, i.lon, i.alt_cm / 100.0, i.autocontinue

    def on_mission_request_int(self, msg, as_int: bool = True) -> None:
        if not self.report["mission_downloads"]:
            self.report["mission_downloads"].append({"requests": [], "ack": None})
        self.report["mission_downloads"][-1]["requests"].append(msg.seq)
        if msg.seq > len(self.items):
            return self.mission_ack(self.sender(msg), mav.MAV_MISSION_INVALID_SEQUENCE)
        frame, command, p, x, y, z, cont = self.item_out(msg.seq)
        to = (msg.get_srcSystem(), msg.get_srcComponent())
        if as_int:
            self.autopilot.mission_item_int_send(*to, msg.seq, frame, command, 0, cont, *p, x, y, z, 0)
        else:  # the deprecated float item, answered in kind
            self.autopilot.mission_item_send(*to, msg.seq, frame, command, 0, cont, *p, x * 1e-7, y * 1e-7, z, 0)

    def on_mission_request(self, msg) -> None:
        self.on_mission_request_int(msg, as_int=False)

    def on_mission_clear_all(self, msg) -> None:
        self.items = []
        self.mission_ack(self.sender(msg), mav.MAV_MISSION_ACCEPTED, getattr(msg, "mission_type", 0))

    # ---- messages out
    def stream(self) -> None:
        if self.link.peers and self.t >= self.gimbal_due:  # the companion heartbeats 0.3 s before the autopilot
            self.gimbal_due = self.t + 1.0
            self.gimbal.heartbeat_send(mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                       mav.MAV_STATE_ACTIVE)
            self.due[M.MAVLINK_MSG_ID_HEARTBEAT] = max(self.due[M.MAVLINK_MSG_ID_HEARTBEAT], self.t + 0.3)
        for msg_id, interval in self.intervals.items():
            if interval > 0.0 and self.t >= self.due[msg_id]:
                self.due[msg_id] = max(self.due[msg_id] + interval, self.t)
                self.send(msg_id)

    def send(self, msg_id: int) -> None:
        ap = self.autopilot
        if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
            ap.heartbeat_send(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, self.base_mode(), self.mode,
                              mav.MAV_STATE_ACTIVE if self.armed else mav.MAV_STATE_STANDBY)
        elif msg_id == M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
            landed = (mav.MAV_LANDED_STATE_IN_AIR if self.flying and self.mode != LAND else
                      mav.MAV_LANDED_STATE_LANDING if self.flying else mav.MAV_LANDED_STATE_ON_GROUND)
            ap.extended_sys_state_send(mav.MAV_VTOL_STATE_UNDEFINED, landed)
        elif msg_id == M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            p, v = [c + self.rng.gauss(0.0, 0.015) for c in self.frame.pos], self.frame.vel
            origin = self.args.home
            lat, lon = base.geodetic_of(p[0], p[1], origin[:2])
            ap.global_position_int_send(self.boot_ms(), int(round(lat * 1e7)), int(round(lon * 1e7)),
                                        int(round((origin[2] - p[2]) * 1000)),
                                        int(round((origin[2] - p[2] - self.home[2]) * 1000)),
                                        *(int(round(c * 100)) for c in v),
                                        int(math.degrees(self.frame.yaw) % 360 * 100))
        elif msg_id == M.MAVLINK_MSG_ID_HOME_POSITION:
            north, east = base.north_east_of(self.home[0], self.home[1], self.args.home[:2])
            ap.home_position_send(int(round(self.home[0] * 1e7)), int(round(self.home[1] * 1e7)),
                                  int(round(self.home[2] * 1000)), north, east, self.args.home[2] - self.home[2],
                                  [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0)
        elif msg_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            ap.autopilot_version_send(CAPABILITIES, 0x04060300, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0)
        else:
            super().send(msg_id)

    def base_mode(self) -> int:
        flags = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
        if self.mode in (GUIDED, AUTO, RTL, LAND, LOITER, POSHOLD, BRAKE, SMART_RTL):
            flags |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
        if self.mode == AUTO:
            flags |= mav.MAV_MODE_FLAG_AUTO_ENABLED
        if self.armed:
            flags |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        return flags


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--port", type=int, default=0, help="UDP port on 127.0.0.1 (0: any free)")
    parser.add_argument("--home", default="52.1,4.3,0", help="lat,lon,alt where it boots (EKF origin) [deg, deg, m]")
    parser.add_argument("--truth-log", default="", help="CSV of the true state at 40 Hz")
    parser.add_argument("--report", default="", help="JSON of what the ground station sent, written at exit")
    parser.add_argument("--guid-timeout", type=float, default=3.0, help="GUID_TIMEOUT [s]")
    parser.add_argument("--fs-gcs-enable", type=int, default=0, choices=(0, 1, 3, 4, 5), help="FS_GCS_ENABLE")
    parser.add_argument("--fs-gcs-timeout", type=float, default=5.0, help="FS_GCS_TIMEOUT [s]")
    parser.add_argument("--sysid-mygcs", type=int, default=255, help="SYSID_MYGCS")
    parser.add_argument("--prearm-rejects", type=int, default=0, help="arming attempts refused by pre-arm checks")
    parser.add_argument("--drop-item-every", type=int, default=0, help="lose the first copy of every Nth item")
    parser.add_argument("--drop-first", action="append", default=[],
                        help="lose the first message of this type (COMMAND_LONG:N: of command N)")
    parser.add_argument("--loss", type=float, default=0.0, help="datagram loss each way [0-1]")
    parser.add_argument("--seed", type=int, default=11)
    args = parser.parse_args(argv)
    args.home = tuple(float(v) for v in args.home.split(","))
    args.stray_mission_ack = False
    return args


def main(argv: list[str] | None = None) -> int:
    return base.run_vehicle(ArduCopter, parse_args(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":
    sys.exit(main())
