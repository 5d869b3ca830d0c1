"""The PTZ driver's logic without ROS: link state machine with backoff, frames, schedule tracking.

`PtzDriver.tick(now)` is called at the control rate with wall-clock time (UTC seconds, the
clock the plan's epoch is in). It (re)connects when due, reads the pan, converts it to the map
frame, lets the tracker pick a command and sends it. Any camera error drops the link and
schedules a retry with exponential backoff (jittered, capped), keeping the client and its session
(the client itself re-logs in on -6); a rejected password or a login lockout closes it and waits
much longer, so neither a wrong password nor a flaky link becomes a login storm (-105). The schedule is
absolute in time, so after a reconnect the camera is simply driven back onto it (re-phased).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from segame_common.backoff import Backoff
from segame_common.link_status import (
    LINK_AUTH_FAILED,
    LINK_CONFIG_ERROR,
    LINK_CONNECTING,
    LINK_DOWN,
    LINK_LOCKED_OUT,
    LINK_SESSIONS_FULL,
    LINK_UP,
    link_name,
)
from segame_common.pan_schedule import PanSchedule, wrap_angle

from .calibration import Calibration
from .calibration_check import CalibrationCheck
from .camera import AuthError, CameraError, ConfigError, LoginDeferred, PanCamera, RateLimited, SessionLimit
from .cue import Cue
from .stall import StallWatch
from .tracking import STOP, PanTracker

# The link state each camera error leaves (the first match; anything else is LINK_DOWN).
LINK_OF_ERROR = ((ConfigError, LINK_CONFIG_ERROR), (AuthError, LINK_AUTH_FAILED), (RateLimited, LINK_LOCKED_OUT),
                 (SessionLimit, LINK_SESSIONS_FULL))


@dataclass(frozen=True)
class MountFrame:
    """How camera degrees map to the map frame: psi = home_heading + sign * radians(pan_deg)."""

    home_heading: float  # map heading of camera pan 0 [rad]
    clockwise: bool = True  # camera pan degrees grow clockwise (Reolink "Right")

    @property
    def sign(self) -> float:
        return -1.0 if self.clockwise else 1.0

    def to_map(self, pan_deg: float) -> float:
        return wrap_angle(self.home_heading + self.sign * math.radians(pan_deg))

    def to_camera(self, psi, centre_deg: float):
        """Camera degrees of map angles, choosing the 360 deg branch nearest `centre_deg`."""
        deg = np.degrees(self.sign * (np.asarray(psi) - self.home_heading))
        return deg + 360.0 * np.round((centre_deg - deg) / 360.0)


STOP_DEADLINE = 2.0  # [s] close(): the Stop is tried again until it is answered or this has passed
STOP_RETRY_PAUSE = 0.05  # [s] between two tries when one fails at once (a refused connection)


@dataclass
class DriverState:
    link: int = LINK_CONNECTING
    detail: str = "starting"
    commanded: float = 0.0  # schedule angle now, map frame [rad]
    commanded_rate: float = 0.0  # [rad/s]
    measured: float = 0.0  # [rad], valid only if measured_valid
    measured_valid: bool = False
    measured_sigma: float = 0.0  # 1-sigma of `measured` [rad] (calibration_check.pan_sigma)
    measured_at: float = 0.0  # [s] the instant `measured` was read (its exchange's midpoint), on `tick`'s clock
    error: float = 0.0  # measured - commanded, wrapped [rad]
    plan_id: str = ""
    reachable: bool = True  # the sweep fits inside the camera's pan range
    too_fast: bool = False  # the sweep is faster than the camera's fastest calibrated level


class PtzDriver:
    def __init__(self, camera_factory: Callable[[], PanCamera], calibration: Calibration, frame: MountFrame,
                 log: Callable[[str, str], None], backoff: Backoff | None = None,
                 auth_retry: float = 60.0, session_retry: float = 15.0, nominal_calibration: bool = False,
                 clock: Callable[[], float] | None = None, stop_deadline: float = STOP_DEADLINE) -> None:
        self._factory = camera_factory
        # The wall clock `tick`'s `now` is on (None: every instant of a tick is `now`, a simulated clock). A
        # reading is timed at its exchange's midpoint, carried forward by the motion model to the instant the
        # command is chosen, and a command is recorded at its own exchange's midpoint: a tick that runs late,
        # or an exchange that is slow, then shifts nothing the tracker predicts.
        self._clock = clock
        self.stop_deadline = stop_deadline  # [s] close() keeps trying its Stop this long
        self.cal = calibration
        self.frame = frame
        self._log = log  # (level, message)
        self.backoff = backoff or Backoff()
        self.auth_retry = auth_retry  # [s] wait after a rejected password or a lockout
        self.session_retry = session_retry  # [s] least wait after a full session table (-5)
        self.tracker = PanTracker(calibration)
        self.check = CalibrationCheck(calibration, nominal_calibration)
        self.stall = StallWatch(calibration.quantum_deg)  # a move the camera dropped: sent again (stall.py)
        self.schedule: PanSchedule | None = None
        self.cue: Cue | None = None  # cue-to-track (cue.py), when the node enables it
        self._camera: PanCamera | None = None
        self._retry_at = 0.0
        self._lock = threading.Lock()  # the state snapshot, read by the publishing thread
        # Every exchange with the camera (a control tick, or close) holds `_io`: close's Stop cannot overtake a
        # tick's move. Once `_closing` is set no tick starts or sends another command, so close's Stop is the
        # last command, whenever the stop comes (inside a connect, a login, a move or a token renewal).
        self._io = threading.Lock()
        self._closing = threading.Event()
        self._state = DriverState()
        self.connects = 0
        self._last_sent: tuple[int, int] | None = None
        # [s] the time between two ticks, if known: the turn's Stop is then sent at its planned instant between
        # them (`stop_at`, on `tick`'s clock, for the caller to call timed_stop then; None: none pending)
        self.control_period: float | None = None
        self.stop_at: float | None = None
        # timed Stops sent by timed_stop, with the instant the last was planned for [s], and by a tick that came after
        # that instant (the caller's timer late)
        self.timed_stops, self.late_timed_stops = 0, 0
        self.last_timed_stop: float | None = None

    # ------------------------------------------------------------ inputs
    def set_schedule(self, schedule: PanSchedule) -> None:
        with self._lock:
            self.schedule = schedule
            self._state.plan_id = schedule.plan_id
            lo = self.frame.to_camera(schedule.psi0, self.cal.pan_range / 2) - math.degrees(abs(schedule.half_sweep))
            hi = lo + 2 * math.degrees(abs(schedule.half_sweep))
            self._state.reachable = bool(lo >= 0.0 and hi <= self.cal.pan_range)
        if not self._state.reachable:
            self._log("error", f"schedule sweeps camera pan {lo:.1f}..{hi:.1f} deg, outside 0..{self.cal.pan_range}"
                               " deg; rotate the camera's home_heading or the plan's psi0")
        planned, fastest = math.degrees(schedule.speed), max(self.cal.speeds)
        with self._lock:
            self._state.too_fast = planned > fastest
        if planned > fastest:
            self._log("warn", f"the plan pans at {planned:.2f} deg/s, faster than the camera's fastest calibrated "
                              f"level ({fastest:.2f} deg/s): it will fall behind the sweep")

    def state(self, now: float | None = None, at_reading: bool = False) -> DriverState:
        """Snapshot; with `now`, the commanded angle and rate are the schedule's at that instant (the error
        stays the one measured at the last control tick); with `at_reading` too, at the instant the measured pan
        was read instead, while it is valid (PtzState is stamped there: a reading published later is not the pan
        at the publication's instant, and a detector placing frames by the stamp would be off by the pan's motion
        since)."""
        with self._lock:
            snap = DriverState(**vars(self._state))
            sched = self.schedule
            retry_at = self._retry_at
        at = snap.measured_at if now is not None and at_reading and snap.measured_valid else now
        if at is not None and sched is not None:
            snap.commanded = wrap_angle(float(sched.angle(at)))
            snap.commanded_rate = float(sched.rate(at))
        if now is not None and snap.link != LINK_UP and retry_at > now:
            snap.detail = f"{snap.detail}; retrying in {retry_at - now:.1f} s"  # counts down as it is published
        return snap

    # ------------------------------------------------------------ control
    def _set_link(self, link: int, detail: str) -> None:
        with self._lock:
            changed = self._state.link != link
            self._state.link, self._state.detail = link, detail
            if link != LINK_UP:
                self._state.measured_valid = False
        if changed:
            self._log_link(link, detail)

    def _log_link(self, link: int, detail: str) -> None:
        failed = link in (LINK_AUTH_FAILED, LINK_CONFIG_ERROR, LINK_LOCKED_OUT)
        level = "info" if link == LINK_UP else ("error" if failed else "warn")
        self._log(level, f"link {link_name(link)}: {detail}")

    def _drop(self, now: float, exc: Exception) -> None:
        """Link failure. First, while the session still works, Stop: a camera left panning runs into its end
        stop. A transport error then keeps the client and its session (no new login: repeated logins trip
        the camera's -105 lockout); rejected credentials, a lockout or a bad configuration close it and wait.
        The state says the link is down from the failure on, also while Stop is being sent again."""
        link = next((state for kind, state in LINK_OF_ERROR if isinstance(exc, kind)), LINK_DOWN)
        with self._lock:
            was_link = self._state.link
            self._state.link, self._state.detail, self._state.measured_valid = link, f"{exc}; sending Stop", False
        if self._camera is not None and self._last_sent not in (None, STOP):
            tries, failure = self._halt_until(self._camera, time.monotonic() + self.stop_deadline)
            if failure is None:
                self._log("warn", f"link lost ({type(exc).__name__}): Stop sent on the current session"
                                  + (f" at try {tries}" if tries > 1 else ""))
            else:
                self._log("error", f"link lost and Stop could not be sent in {tries} tries ({failure}): the camera "
                                   "may still be panning")
        hard = isinstance(exc, AuthError | RateLimited | ConfigError)
        if hard and self._camera is not None:
            try:
                self._camera.close()
            except Exception:  # noqa: BLE001 - closing a broken link must not raise
                pass
            self._camera = None
        self.tracker.reset()
        self.stall.reset()
        self._last_sent = None
        floor = self.auth_retry if hard else (self.session_retry if isinstance(exc, SessionLimit) else 0.0)
        if isinstance(exc, LoginDeferred):
            floor = exc.retry_after
        delay = self.backoff.next_delay(floor)
        self._retry_at = now + delay
        detail = f"{exc}; backing off {delay:.1f} s"
        with self._lock:
            self._state.detail = detail
        if link != was_link:
            self._log_link(link, detail)

    def tick(self, now: float) -> None:
        """One control step at wall time `now` [s, UTC]; nothing once close() has begun. The Stop the last tick timed
        (`stop_at`) goes before the next decision: a tick that comes before its instant does nothing (the caller's
        timer sends it; a control loop that runs late has its next tick ready first, which would take back every
        timed Stop), one that comes after sends it first."""
        with self._io:
            if self._closing.is_set() or (self.stop_at is not None and now < self.stop_at):
                return
            if self.stop_at is not None and self._send_timed_stop(now):
                self.late_timed_stops += 1
            self._tick(now)

    def _tick(self, now: float) -> None:
        self.stop_at = None  # every decision replaces a Stop still pending
        sched = self.schedule
        if sched is not None:
            with self._lock:
                self._state.commanded = wrap_angle(float(sched.angle(now)))
                self._state.commanded_rate = float(sched.rate(now))
        if now < self._retry_at:
            return
        if self._camera is None:
            self._set_link(LINK_CONNECTING, "connecting")
            try:
                cam = self._factory()
                cam.connect()
            except CameraError as exc:
                self._drop(now, exc)
                return
            self._camera = cam
            if self._closing.is_set():  # close() is waiting: it stops the camera on this session
                return
        try:
            asked = self._instant(now)
            pan_deg = self.cal.degrees(self._camera.position())
            answered = self._instant(now)
            read_at, half_exchange = 0.5 * (asked + answered), 0.5 * (answered - asked)
            if not math.isfinite(pan_deg):
                raise CameraError("camera reported a non-finite pan position")
            if self._state.link != LINK_UP:
                self.connects += 1
                self.backoff.reset()
                self._set_link(LINK_UP, "connected; re-phasing onto the schedule" if self.connects > 1 else "connected")
            motion = self.tracker.motion
            self.check.observe(read_at, pan_deg, self.tracker.velocity_at)
            resend = self.stall.observe(read_at, pan_deg, self.tracker.velocity_at)
            if resend:
                self._take_stall(pan_deg)
            measured = self.frame.to_map(pan_deg)
            speed = self.cal.speeds[motion.level_index] if motion.direction else 0.0
            sigma = math.radians(self.check.pan_sigma(pan_deg, speed, half_exchange))
            with self._lock:
                self._state.measured, self._state.measured_valid = measured, True
                self._state.measured_sigma, self._state.measured_at = sigma, read_at
                if sched is not None:
                    self._state.error = wrap_angle(measured - self._state.commanded)
            if sched is None:
                command = STOP
            else:
                centre = float(self.frame.to_camera(sched.psi0, self.cal.pan_range / 2))
                axis = (measured, self.frame.sign * math.radians(self.tracker.velocity_at(read_at)))
                cued = self.cue.reference(now, sched.period, axis) if self.cue else None
                angle = cued or sched.angle

                def target(t: np.ndarray) -> np.ndarray:
                    return np.clip(self.frame.to_camera(angle(t), centre), 0.0, self.cal.pan_range)

                decide_at = max(self._instant(now), read_at)
                position = pan_deg + self.tracker.travel(read_at, decide_at)
                command = self.tracker.choose(decide_at, position, target, self.control_period, cued is not None)
            if (command != self._last_sent or resend) and not self._closing.is_set():
                self._send(now, command)
            if command == self._last_sent and command != STOP:
                self.stop_at = self.tracker.stop_at
        except CameraError as exc:
            self._drop(now, exc)

    def timed_stop(self, now: float) -> None:
        """Send the Stop the last tick timed (`stop_at`), at wall time `now`: nothing if a later decision, a lost
        link or close() came first (close's Stop stays the last command)."""
        with self._io:
            planned = self.stop_at
            if not self._closing.is_set() and self._send_timed_stop(now):
                self.timed_stops, self.last_timed_stop = self.timed_stops + 1, planned

    def _send_timed_stop(self, now: float) -> bool:
        """Send the pending timed Stop (holding `_io`); whether it was sent."""
        if self.stop_at is None or self._camera is None:
            return False
        self.stop_at = None
        try:
            self._send(now, STOP)
            return True
        except CameraError as exc:
            self._drop(now, exc)
            return False

    def _send(self, now: float, command: tuple[int, int]) -> None:
        """Send `command` (STOP or (direction, level index)) and tell the tracker when it went: the midpoint of the
        request on the camera's clock."""
        before = self._instant(now)
        if command == STOP:
            self._camera.stop()
        else:
            self._camera.move(command[0], self.cal.levels[command[1]])
        self.tracker.sent(0.5 * (before + self._instant(now)), command)
        self._last_sent = command

    def _take_stall(self, pan_deg: float) -> None:
        """The readings say the axis is still while the model has it moving: the camera is not doing what was
        last sent. The model takes the truth (stopped), and this tick sends its choice whatever was sent last."""
        self._log("warn", f"pan still at {pan_deg:.2f} deg while the last command ({self._last_sent}) should move "
                          f"it: sending the command again (resend {self.stall.resends})")
        self.tracker.reset()

    def _instant(self, now: float) -> float:
        return self._clock() if self._clock is not None else now

    def close(self, deadline: float | None = None) -> None:
        """Stop the camera and log out; no command follows this Stop. Within `deadline` [s] in all
        (`stop_deadline` by default): it waits for a tick inside an exchange (each bounded by the request
        deadline) to end first, so that its move cannot land after the Stop (past the deadline the Stop is sent
        beside it), then sends Stop, again and again while it fails (a lost or timed-out Stop leaves the camera
        panning), until one is answered or the deadline has passed."""
        deadline = self.stop_deadline if deadline is None else deadline
        end = time.monotonic() + deadline
        self._closing.set()
        held = self._io.acquire(timeout=deadline)
        try:
            if not held:
                self._log("error", f"a control tick is still inside a camera exchange after {deadline:.1f} s: "
                                   "sending Stop beside it")
            camera, self._camera = self._camera, None
            if camera is None:
                return
            tries, failure = self._halt_until(camera, end)
            if failure is not None:
                self._log("error", f"stopping: Stop could not be sent in {tries} tries ({failure}): the camera may "
                                   "still be panning")
            elif tries > 1:
                self._log("warn", f"stopping: Stop answered at try {tries}")
            try:
                camera.close()
            except Exception:  # noqa: BLE001 - logging out of a broken link must not raise
                pass
        finally:
            if held:
                self._io.release()

    def _halt_until(self, camera: PanCamera, end: float) -> tuple[int, Exception | None]:
        """Stop on the session as it is (no token renewal, a new login only if it has ended), tried until one is
        answered; no try starts after `end` [s, time.monotonic] but the first. (tries, the last failure or None)."""
        tries = 0
        while True:
            tries += 1
            started = time.monotonic()
            try:
                camera.halt()
                return tries, None
            except Exception as exc:  # noqa: BLE001 - any failure of a Stop is a reason to send it again
                if time.monotonic() + STOP_RETRY_PAUSE >= end:
                    return tries, exc
                if time.monotonic() - started < STOP_RETRY_PAUSE:
                    time.sleep(STOP_RETRY_PAUSE)
