"""The red-team flight as a state machine, without ROS: arm, take off to the path's altitude, wait at z_0 for
the launch (the plan's, or the next instant in the same phase of the sweep), fly the path so that the
vehicle is at z_k at t_k, and keep the range officer's rules at every tick.

    waiting_for_link -> ready -> preflight -> arming -> takeoff -> to_start -> waiting_for_launch
        -> following -> done (hold, or land)
    any airborne state -> hold | land | return (abort), hold (geofence), link_lost_hold -> link_lost_land,
        land (low battery); failed (a command refused too often, or refused for good: the vehicle is told to
        hold); a hold or return the vehicle refuses becomes a land

Rules: nothing is armed unless `allow_arm`; a path that leaves the geofence is refused before anything
flies; outside the fence the vehicle holds; a link silent (no message at all) for `link_timeout` holds, and after
`link_land_after` lands (the vehicle's own failsafe does the same when it stops hearing the ground
station); battery below `low_battery_pct` lands. Aborts and safety states are final: the path never
resumes by itself. Every state change goes to `on_state` with the reason, and so does each refusal the vehicle
answers a command with (MAVLink's COMMAND_ACK, read by the client into Telemetry.answers).

`tick(now)` runs at the setpoint rate (10-20 Hz) on the wall clock; the vehicle is anything with the
methods of mavlink_vehicle.MavlinkVehicle that the core calls (the Crazyflie backend has them too).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .path import FlightPath
from .vehicle import ACCEPTED, ARM, FOLLOW, HOLD, IN_PROGRESS, LAND, MODE, REFUSED, RETURN, TAKEOFF_COMMAND, UNSUPPORTED

WAITING_FOR_LINK, READY, PREFLIGHT, ARMING, TAKEOFF = "waiting_for_link", "ready", "preflight", "arming", "takeoff"
TO_START, WAITING_FOR_LAUNCH, FOLLOWING, DONE = "to_start", "waiting_for_launch", "following", "done"
HOLDING, LANDING, RETURNING = "hold", "land", "return"
LINK_LOST_HOLD, LINK_LOST_LAND, FAILED = "link_lost_hold", "link_lost_land", "failed"
ABORT_STATES = {HOLD: HOLDING, LAND: LANDING, RETURN: RETURNING}
SAFETY_STATES = (HOLDING, LANDING, RETURNING, LINK_LOST_HOLD, LINK_LOST_LAND, FAILED)
RESEND_PERIOD = 1.0  # [s] between repeats of a command the heartbeat does not yet show
MAX_TRIES = 8  # repeats of one command before the flight fails
# [s] a command the vehicle answered as taken (its heartbeat, at 1 Hz, shows the result) or as being worked on
# is not sent again before this
ANSWERED_WAIT = {ACCEPTED: 3.0, IN_PROGRESS: 5.0}
SAFETY_REFUSALS = 3  # a hold or return refused this often (or once for good): land instead
SAFETY_FALLBACK = {HOLD: LAND, RETURN: LAND}


@dataclass(frozen=True)
class FlightConfig:
    allow_arm: bool = False  # the range officer's switch: without it nothing arms
    altitude_tolerance: float = 0.3  # [m] take-off done within this of the path's first height
    start_tolerance: float = 0.5  # [m] at z_0 within this before the launch may be taken
    launch_lead: float = 1.0  # [s] at z_0 at least this long before the launch, else the next phase
    sweep_period: float = 0.0  # [s] the plan's common sweep period (0: none, a late vehicle is refused)
    geofence: tuple[float, float, float, float] = (-math.inf, math.inf, -math.inf, math.inf)  # map box [m]
    geofence_margin: float = 5.0  # [m] added to the box on every side
    ceiling: float = 120.0  # [m] map height
    link_timeout: float = 1.5  # [s] without a message from the vehicle: hold
    link_land_after: float = 5.0  # [s] after the link was lost: land
    low_battery_pct: float = 25.0
    end_action: str = "land"  # at the path's end: hold | land


class Geofence:
    """The site's map box grown by the margin, up to the ceiling."""

    def __init__(self, box: tuple[float, float, float, float], margin: float, ceiling: float) -> None:
        x0, x1, y0, y1 = box
        self.box = (x0 - margin, x1 + margin, y0 - margin, y1 + margin)
        self.ceiling = ceiling

    def contains(self, p) -> bool:
        x0, x1, y0, y1 = self.box
        return x0 <= p[0] <= x1 and y0 <= p[1] <= y1 and p[2] <= self.ceiling

    def first_outside(self, path: FlightPath) -> int | None:
        """Index of the first waypoint outside the fence (a straight segment between two inside stays inside)."""
        for i, p in enumerate(path.points):
            if not self.contains(p):
                return i
        return None


def common_period(periods, tolerance: float = 1e-3, limit: float = 3600.0) -> float:
    """The shortest time after which every sweep is back in its phase (a common multiple of the periods
    within `tolerance` [s]); 0 when there is none below `limit` or no period."""
    periods = [p for p in periods if p > 0.0]
    if not periods:
        return 0.0
    base = max(periods)
    k = 1
    while base * k <= limit:
        candidate = base * k
        if all(abs(candidate / p - round(candidate / p)) * p <= tolerance for p in periods):
            return candidate
        k += 1
    return 0.0


def next_launch(launch: float, period: float, ready: float) -> float:
    """The launch time itself when `ready` is before it, else the first launch + k period after `ready`
    (the same phase of every camera's sweep); inf when late without a period."""
    if ready <= launch:
        return launch
    if period <= 0.0:
        return math.inf
    return launch + math.ceil((ready - launch) / period) * period


class RedteamFlight:
    def __init__(self, vehicle, config: FlightConfig, on_state: Callable[[str, str], None] = lambda s, r: None,
                 on_setpoint: Callable[[float, np.ndarray, np.ndarray], None] = lambda t, p, v: None) -> None:
        self.vehicle, self.config = vehicle, config
        self.fence = Geofence(config.geofence, config.geofence_margin, config.ceiling)
        self.on_state, self.on_setpoint = on_state, on_setpoint
        self.state, self.reason = WAITING_FOR_LINK, "no message from the vehicle yet"
        self.path: FlightPath | None = None
        self.launch = math.nan  # [s] wall clock of z_0
        self.planned_launch = math.nan
        self._entered = 0.0
        self._sent_at = -math.inf
        self._tries = 0
        self._refusals = 0  # refusals of the command this state sends
        self._told_at = -math.inf  # [s] arrival of the last refusal put in the reason
        self._hold_at: np.ndarray | None = None
        self._link_lost_at = math.nan

    # ---- inputs ---------------------------------------------------------------------------------------------
    def set_path(self, path: FlightPath, launch: float) -> str:
        """A path and its launch time [s]; '' when taken, else why not (the old path stays)."""
        refused = self.fence_problem(path)
        if refused:
            return refused
        if self.state in (FOLLOWING, DONE, *SAFETY_STATES):
            return f"path: not taken in state {self.state}"
        self.path, self.launch, self.planned_launch = path, launch, launch
        return ""

    def fence_problem(self, path: FlightPath) -> str:
        outside = self.fence.first_outside(path)
        if outside is None:
            return ""
        return f"path: waypoint {outside} {path.points[outside].round(2).tolist()} is outside the geofence"

    def abort(self, action: str, now: float) -> str:
        """hold | land | return: '' when taken, else why not."""
        if action not in ABORT_STATES:
            return f"action: {action!r} is not hold, land or return"
        self._enter(ABORT_STATES[action], now, f"abort requested: {action}")
        self._command_safety(now, force=True)
        return ""

    # ---- the clock ------------------------------------------------------------------------------------------
    def _enter(self, state: str, now: float, reason: str) -> None:
        if state == self.state:
            return
        self.state, self.reason, self._entered = state, reason, now
        self._sent_at, self._tries, self._refusals = -math.inf, 0, 0
        self._hold_at = None
        self.on_state(state, reason)

    def _due(self, now: float, tel, command: str) -> bool:
        """True when `command` should be (re)sent now; counts the tries. The vehicle's answer to the last one
        decides first: taken or being worked on, wait (ANSWERED_WAIT); refused for good, the flight fails."""
        answer = self._answer(now, tel, command)
        if answer is not None and answer.outcome == UNSUPPORTED:
            self._enter(FAILED, now, f"{self.state}: the vehicle does not do {command} ({answer.name})")
            return False
        wait = ANSWERED_WAIT.get(answer.outcome, RESEND_PERIOD) if answer is not None else RESEND_PERIOD
        if now - self._sent_at < wait:
            return False
        self._sent_at, self._tries = now, self._tries + 1
        return True

    def _answer(self, now: float, tel, command: str):
        """The vehicle's answer to `command` since this state began and last sent it (None without one); each
        new refusal is counted and said in the reason."""
        answer = tel.answers.get(command)
        if answer is None or answer.at < max(self._sent_at, self._entered):
            return None
        if answer.outcome in (REFUSED, UNSUPPORTED) and answer.at != self._told_at:
            self._told_at, self._refusals = answer.at, self._refusals + 1
            self.reason = f"{self.state}: {command} refused by the vehicle ({answer.name}), refusal {self._refusals}"
            self.on_state(self.state, self.reason)
        return answer

    def tick(self, now: float) -> None:
        tel = self.vehicle.telemetry()
        truth = tel.truth
        if not self._check_link(now, tel):
            return
        if self.state == WAITING_FOR_LINK:
            self._enter(READY, now, "vehicle heard")
        if tel.armed and truth is not None and self.state not in SAFETY_STATES:
            self._safety(now, tel)
        if self.state in SAFETY_STATES:
            self._command_safety(now)
            return
        if self._tries > MAX_TRIES:
            self._enter(FAILED, now, f"{self.state}: vehicle did not follow after {MAX_TRIES} commands")
            return
        getattr(self, f"_tick_{self.state}")(now, tel)

    def _check_link(self, now: float, tel) -> bool:
        silent = now - tel.heard_at
        if silent <= self.config.link_timeout:
            if self.state in (LINK_LOST_HOLD, LINK_LOST_LAND):
                self._link_lost_land(now)
                self._command_safety(now)  # link back: hold, then land; never resume the path
                return False
            return True
        if self.state in (WAITING_FOR_LINK, READY):
            return False
        if self.state not in (LINK_LOST_HOLD, LINK_LOST_LAND):
            self._enter(LINK_LOST_HOLD, now, f"no message for {silent:.1f} s")
        self._link_lost_land(now)
        self._command_safety(now)
        return False

    def _link_lost_land(self, now: float) -> None:
        """Hold, then land `link_land_after` after the link went silent, whether or not it came back."""
        lost_for = now - self._entered + self.config.link_timeout
        if self.state == LINK_LOST_HOLD and lost_for > self.config.link_land_after:
            self._enter(LINK_LOST_LAND, now, f"link lost {lost_for:.1f} s ago: land")

    def _safety(self, now: float, tel) -> None:
        p = tel.truth.position
        if not self.fence.contains(p):
            self._enter(HOLDING, now, f"geofence breach at {np.round(p, 2).tolist()}")
        elif math.isfinite(tel.battery_pct) and tel.battery_pct < self.config.low_battery_pct:
            self._enter(LANDING, now, f"battery {tel.battery_pct:.0f} % < {self.config.low_battery_pct:.0f} %")

    def _command_safety(self, now: float, force: bool = False) -> None:
        wanted = {HOLDING: HOLD, LINK_LOST_HOLD: HOLD, FAILED: HOLD, LANDING: LAND, LINK_LOST_LAND: LAND,
                  RETURNING: RETURN}[self.state]
        tel = self.vehicle.telemetry()
        if tel.mode == wanted or not tel.armed:
            return
        answer = self._answer(now, tel, MODE)
        refused_for_good = answer is not None and answer.outcome == UNSUPPORTED
        if wanted in SAFETY_FALLBACK and (refused_for_good or self._refusals >= SAFETY_REFUSALS):
            self._enter(LANDING, now, f"{wanted} refused by the vehicle ({answer.name if answer else 'no answer'})"
                        f": {SAFETY_FALLBACK[wanted]} instead")
            self._command_safety(now, force=True)
            return
        if force or now - self._sent_at >= RESEND_PERIOD:
            self._sent_at = now
            self.vehicle.request_mode(wanted)

    # ---- one method per state -------------------------------------------------------------------------------
    def _setpoint(self, now: float, p, v) -> None:
        self.vehicle.send_setpoint(p, v)
        self.on_setpoint(now, np.asarray(p), np.asarray(v))

    def _here(self, tel) -> np.ndarray:
        if self._hold_at is None:
            self._hold_at = tel.truth.position.copy() if tel.truth is not None else np.zeros(3)
        return self._hold_at

    def _tick_ready(self, now: float, tel) -> None:
        if self.path is None or tel.truth is None:
            return
        if not self.config.allow_arm:
            if self.reason != "arming not allowed (allow_arm is false)":
                self.reason = "arming not allowed (allow_arm is false)"
                self.on_state(self.state, self.reason)
            return
        self._enter(PREFLIGHT, now, "path and telemetry; arming allowed")

    def _tick_preflight(self, now: float, tel) -> None:
        if self.vehicle.needs_setpoints_before_follow():
            self._setpoint(now, self._here(tel), np.zeros(3))
            if now - self._entered < 1.0:
                return
        if tel.mode == FOLLOW:
            self._enter(ARMING, now, f"mode {tel.mode_name}")
        elif self._due(now, tel, MODE):
            self.vehicle.request_mode(FOLLOW)

    def _tick_arming(self, now: float, tel) -> None:
        if self.vehicle.needs_setpoints_before_follow():
            self._setpoint(now, self._here(tel), np.zeros(3))
        if tel.armed:
            self._enter(TAKEOFF, now, "armed")
        elif tel.mode != FOLLOW:
            self._enter(PREFLIGHT, now, f"mode changed to {tel.mode_name} before arming")
        elif self._due(now, tel, ARM):
            self.vehicle.arm()

    def _tick_takeoff(self, now: float, tel) -> None:
        here = self._here(tel)
        z = float(self.path.points[0][2])
        top = np.array([here[0], here[1], z])
        if self.vehicle.needs_takeoff_command():
            if tel.truth.position[2] - here[2] < 0.5 and self._due(now, tel, TAKEOFF_COMMAND):
                self.vehicle.takeoff(z - self.vehicle.local.origin[2])
        else:
            self._setpoint(now, top, np.zeros(3))
        if not tel.armed:
            self._enter(FAILED, now, "disarmed during take-off")
        elif abs(tel.truth.position[2] - z) < self.config.altitude_tolerance:
            self._enter(TO_START, now, f"at {z:.1f} m")

    def _tick_to_start(self, now: float, tel) -> None:
        start = self.path.points[0]
        self._setpoint(now, start, np.zeros(3))
        if np.linalg.norm(tel.truth.position - start) < self.config.start_tolerance:
            launch = next_launch(self.planned_launch, self.config.sweep_period, now + self.config.launch_lead)
            if not math.isfinite(launch):
                self._enter(HOLDING, now, f"at z_0 {now - self.planned_launch:.1f} s after the launch and no sweep "
                            "period to wait for")
                return
            self.launch = launch
            self._enter(WAITING_FOR_LAUNCH, now, f"at z_0; launch at {launch:.3f} "
                        f"({(launch - self.planned_launch):.1f} s after the plan's)")

    def _tick_waiting_for_launch(self, now: float, tel) -> None:
        if now >= self.launch:
            self._enter(FOLLOWING, now, "launch")
            self._tick_following(now, tel)
            return
        self._setpoint(now, self.path.points[0], np.zeros(3))

    def _tick_following(self, now: float, tel) -> None:
        t = now - self.launch
        p, v = self.path.sample(t)
        self._setpoint(now, p, v)
        if t > self.path.duration:
            self._enter(DONE, now, "end of the path")

    def _tick_done(self, now: float, tel) -> None:
        if self.config.end_action == "land":
            self._enter(LANDING, now, "end of the path: land")
            return
        self._setpoint(now, self.path.points[-1], np.zeros(3))
