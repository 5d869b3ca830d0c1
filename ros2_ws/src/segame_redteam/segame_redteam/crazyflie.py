"""A Crazyflie 2.1 over CRTP on UDP (the link cflib's `udp://host:port` driver speaks: one CRTP packet per
datagram), without ROS, with the methods the flight core calls on any vehicle.

cflib itself is not used: every release pins packaging~=25.0 and the project's environment has 26; this
client speaks the documented protocol directly, the part the red team needs:
- logging (port 5): the log TOC read item by item, two blocks started at 20 ms (stateEstimate.x/y/z/vx/vy/vz;
  stabilizer.roll/pitch/yaw, pm.vbat, supervisor.info): the truth at 50 Hz;
- the generic commander (port 7): FULL_STATE setpoints (position, velocity feed-forward; int16 mm, so within
  +-32.767 m of the Crazyflie's origin), and NOTIFY_SETPOINT_STOP before a high-level command;
- the high-level commander (port 8), which flies on board without the link: GO_TO_2 to hold, LAND_2 to land,
  GO_TO_2 home then LAND_2 to return;
- the platform's arming request (port 13).
The Crazyflie's frame is x, y, z up from its origin, axes along the map's (`local.origin` is its map
position; no NED here). Its firmware's commander watchdog levels it 0.5 s after the last setpoint and cuts
the motors after 2 s: a lost link is a fall unless a high-level command was sent before (docs/redteam.md).
"""

from __future__ import annotations

import math
import socket
import struct
import threading
import time
from collections.abc import Callable
from urllib.parse import urlparse

import numpy as np
from scipy.spatial.transform import Rotation

from .frames import LocalFrame
from .vehicle import FOLLOW, HOLD, LAND, OTHER, RETURN, ClockOffset, Telemetry, TruthSample

PORT_LOG, PORT_SETPOINT, PORT_HL, PORT_PLATFORM = 5, 7, 8, 13
LOG_FORMATS = {1: "<B", 2: "<H", 3: "<I", 4: "<b", 5: "<h", 6: "<i", 7: "<f"}
STATE_BLOCK = ["stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stateEstimate.vx", "stateEstimate.vy",
               "stateEstimate.vz"]
STATUS_BLOCK = ["stabilizer.roll", "stabilizer.pitch", "stabilizer.yaw", "pm.vbat", "supervisor.info"]
LOG_PERIOD_10MS = 2  # 50 Hz
ASK_TIMEOUT, ASK_TRIES = 0.25, 20
HANDOVER_COPIES = 3
INT16_MAX_M = 32.767
BATTERY_EMPTY, BATTERY_FULL = 3.0, 4.2  # [V] one LiPo cell


def crtp_header(port: int, channel: int) -> int:
    return ((port & 0x0F) << 4) | (0b11 << 2) | (channel & 0x03)


def go_to(goal, duration: float) -> bytes:
    """High-level GO_TO_2: group mask 0 (all), absolute, smooth (not linear), x, y, z [m], yaw [rad], duration [s]."""
    return struct.pack("<BBBBfffff", 12, 0, 0, 0, *(float(x) for x in goal), 0.0, duration)


def land(height: float) -> bytes:
    """High-level LAND_2 from `height` [m]: to 0 m at 0.5 m/s (at least 1 s), keeping the current yaw."""
    return struct.pack("<BBff?f", 8, 0, 0.0, 0.0, True, max(float(height) / 0.5, 1.0))


class CrazyflieError(RuntimeError):
    pass


class CrazyflieVehicle:
    """One Crazyflie at `url` (udp://127.0.0.1:19850)."""

    def __init__(self, url: str, local: LocalFrame, on_truth: Callable[[TruthSample], None] | None = None) -> None:
        parsed = urlparse(url)
        if parsed.scheme != "udp" or not parsed.hostname or not parsed.port:
            raise ValueError(f"url: {url!r} is not udp://host:port")
        self.local, self.on_truth = local, on_truth
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect((parsed.hostname, parsed.port))
        self.sock.settimeout(0.1)
        self._lock = threading.Lock()
        self._telemetry = Telemetry(mode=OTHER, mode_name="crazyflie")
        self._replies: dict[tuple[int, int, int], bytes] = {}  # (port, channel, command) -> reply
        self._reply_event = threading.Condition()
        self._toc: dict[str, tuple[int, int]] = {}  # name -> (id, type)
        self._blocks: dict[int, list[str]] = {}
        self._values: dict[str, float] = {}
        self._clock = ClockOffset()
        self._stop = threading.Event()
        self._mode = OTHER
        self._home: np.ndarray | None = None
        self._land_at = math.inf  # [s] monotonic: RETURN lands when its move is over
        self._reader = threading.Thread(target=self._read, daemon=True, name="crtp-read")
        self._reader.start()
        self._setup = threading.Thread(target=self._set_up_logging, daemon=True, name="crtp-setup")
        self._setup.start()

    # ---- link ----------------------------------------------------------------------------------------------
    def _send(self, port: int, channel: int, payload: bytes) -> None:
        try:
            self.sock.send(bytes([crtp_header(port, channel)]) + payload[:30])
        except OSError:
            pass

    def close(self) -> None:
        self._stop.set()
        self._reader.join(timeout=2.0)
        self._setup.join(timeout=2.0)
        self.sock.close()

    def _read(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(64)
            except TimeoutError:
                continue
            except OSError:
                time.sleep(0.05)
                continue
            if not data:
                continue
            self._land_when_returned()
            arrival = time.time()
            with self._lock:
                self._telemetry.heard_at = arrival
            port, channel, payload = data[0] >> 4, data[0] & 0x03, data[1:]
            if port == PORT_LOG and channel == 2:
                self._on_log_data(payload, arrival)
            elif port in (PORT_LOG, PORT_PLATFORM) and payload:
                with self._reply_event:
                    self._replies[(port, channel, payload[0])] = payload
                    self._reply_event.notify_all()

    def _land_when_returned(self) -> None:
        """RETURN's second half: land over home once the move there is over (the mode stays RETURN)."""
        if time.monotonic() >= self._land_at:
            self._land_at = math.inf
            tel = self.telemetry()
            self._hand_over(land(tel.truth.position[2] - self.local.origin[2] if tel.truth is not None else 1.0))

    def _ask(self, port: int, channel: int, payload: bytes, accept: Callable[[bytes], bool]) -> bytes:
        """Send until a reply on (port, channel) starting with the same command byte is accepted."""
        key = (port, channel, payload[0])
        for _ in range(ASK_TRIES):
            if self._stop.is_set():
                break
            with self._reply_event:
                self._replies.pop(key, None)
            self._send(port, channel, payload)
            deadline = time.monotonic() + ASK_TIMEOUT
            with self._reply_event:
                while (left := deadline - time.monotonic()) > 0:
                    reply = self._replies.get(key)
                    if reply is not None and accept(reply):
                        return reply
                    self._reply_event.wait(left)
        raise CrazyflieError(f"no answer on port {port} channel {channel} to command {payload[0]}")

    # ---- logging -------------------------------------------------------------------------------------------
    def _set_up_logging(self) -> None:
        try:
            info = self._ask(PORT_LOG, 0, bytes([3]), lambda r: len(r) >= 7)  # CMD_TOC_INFO_V2
            count = struct.unpack_from("<H", info, 1)[0]
            for index in range(count):
                item = self._ask(PORT_LOG, 0, struct.pack("<BH", 2, index),
                                 lambda r, i=index: len(r) >= 4 and struct.unpack_from("<H", r, 1)[0] == i)
                group, name = item[4:].split(b"\0")[:2]
                self._toc[f"{group.decode()}.{name.decode()}"] = (index, item[3] & 0x0F)
            self._ask(PORT_LOG, 1, bytes([5]), lambda r: True)  # RESET: no blocks from an earlier session
            for block, names in ((1, STATE_BLOCK), (2, STATUS_BLOCK)):
                missing = [n for n in names if n not in self._toc]
                if missing:
                    raise CrazyflieError(f"log TOC lacks {missing}")
                spec = b"".join(struct.pack("<BH", self._toc[n][1], self._toc[n][0]) for n in names)
                self._check(self._ask(PORT_LOG, 1, bytes([6, block]) + spec, lambda r, b=block: r[1:2] == bytes([b])))
                self._blocks[block] = names
                self._check(self._ask(PORT_LOG, 1, bytes([3, block, LOG_PERIOD_10MS]),
                                      lambda r, b=block: r[1:2] == bytes([b])))
        except (CrazyflieError, ValueError, struct.error, UnicodeDecodeError) as exc:
            with self._lock:
                self._telemetry.mode_name = f"crazyflie: logging not set up: {exc}"

    @staticmethod
    def _check(reply: bytes) -> None:
        if len(reply) < 3 or reply[2] != 0:
            raise CrazyflieError(f"log block command {reply[0]} refused: error {reply[2] if len(reply) > 2 else '?'}")

    def _on_log_data(self, payload: bytes, arrival: float) -> None:
        names = self._blocks.get(payload[0]) if payload else None
        if names is None or len(payload) < 4:
            return
        stamp_ms = int.from_bytes(payload[1:4], "little")
        offset = 4
        try:
            for name in names:
                fmt = LOG_FORMATS[self._toc[name][1]]
                self._values[name] = struct.unpack_from(fmt, payload, offset)[0]
                offset += struct.calcsize(fmt)
        except (struct.error, KeyError):
            return
        if payload[0] == 2:
            self._on_status()
        elif payload[0] == 1:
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

    def arm(self) -> None:
        self._send(PORT_PLATFORM, 0, bytes([1, 1]))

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
            self._hand_over(go_to(here, 1.0))
        elif mode == LAND:
            self._hand_over(land(here[2]))
        elif mode == RETURN:
            home = self._home if self._home is not None else np.zeros(3)
            goal = np.array([home[0], home[1], here[2]])
            duration = max(float(np.linalg.norm(goal - here)) / 0.5, 1.0)
            self._hand_over(go_to(goal, duration))
            self._land_at = time.monotonic() + duration + 0.5
        self._mode = mode

    def _hand_over(self, command: bytes) -> None:
        """The high-level command, then NOTIFY_SETPOINT_STOP (the low-level stream yields to it), each sent
        HANDOVER_COPIES times: CRTP over UDP has no link-layer retries, and a stop without the command that
        follows it leaves the Crazyflie with no setpoint at all, which stops its motors."""
        for _ in range(HANDOVER_COPIES):
            self._send(PORT_HL, 0, command)
        for _ in range(HANDOVER_COPIES):
            self._send(PORT_SETPOINT, 1, struct.pack("<BI", 0, 0))

    def send_setpoint(self, position, velocity, yaw: float = math.nan) -> None:
        """FULL_STATE: position [mm] and velocity [mm/s] as int16, level attitude, no rates."""
        if self._mode != FOLLOW:
            return
        p, v = self._crazyflie_frame(position), np.asarray(velocity, dtype=float)
        if np.any(np.abs(p) > INT16_MAX_M) or np.any(np.abs(v) > INT16_MAX_M):
            raise ValueError(f"setpoint {np.round(p, 2).tolist()} is beyond +-{INT16_MAX_M} m of the Crazyflie's "
                             "origin (FULL_STATE carries int16 millimetres)")
        mm = [int(round(x * 1000.0)) for x in (*p, *v)]
        self._send(PORT_SETPOINT, 0, struct.pack("<BhhhhhhhhhIhhh", 6, *mm, 0, 0, 0, 0, 0, 0, 0))
