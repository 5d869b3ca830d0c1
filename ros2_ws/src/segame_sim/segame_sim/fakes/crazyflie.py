"""`fake_crazyflie`: a Crazyflie 2.1 on 127.0.0.1 as cflib's UDP link reaches a simulated one: one CRTP packet
per datagram (header byte port << 4 | 0b11 << 2 | channel, then up to 30 bytes), written from the CRTP
documentation and the firmware's behaviour, not from any client of it.

- Link (port 15): a null packet (0xFF) is answered with one, as the radio's ack would; the link service's
  source channel (1) answers "Bitcraze Crazyflie", as firmware that speaks versioned CRTP does.
- Platform (port 13): channel 1 GET_PROTOCOL_VERSION -> PROTOCOL_VERSION (12: with the supervisor port),
  GET_FIRMWARE_VERSION -> FIRMWARE.
- Memories (port 4, channel 0): CMD_INFO_NBR -> none (no decks, no trajectory memory).
- Parameters (port 2): the TOC (channel 0, as the log's, V2), READ (channel 1: id -> id, status 0, value)
  and WRITE (channel 2: id, value -> id, value) of PARAMS; writing posCtlPid.xyVelMax / zVelMax changes the
  position controller's limits, as on board.
- Logging (port 5): the TOC (channel 0: CMD_TOC_INFO_V2 -> count, CRC, max packets and operations;
  CMD_TOC_ITEM_V2 -> index, type, group, name), blocks (channel 1: CREATE_BLOCK_V2, START_BLOCK with a
  period in 10 ms, STOP, DELETE, RESET; each answered [command, block, error]) and their data (channel 2:
  block id, a 24-bit millisecond timestamp, the variables in the block's order).
- Commander (port 3): an RPYT setpoint; zero thrust stops the motors (what cflib's close_link sends, a fall
  if the link is closed in the air).
- Generic commander (port 7, channel 0): STOP (0), FULL_STATE (6: int16 mm, mm/s, mm/s^2, a compressed
  quaternion, int16 mrad/s) and POSITION (7: floats, yaw in degrees); channel 1: NOTIFY_SETPOINT_STOP.
  The commander's watchdog: no setpoint for 0.5 s levels the vehicle (it coasts to a stop, drifting with
  the wind), for 2 s cuts the motors (it falls).
- High-level commander (port 8): TAKEOFF_2 (7), LAND_2 (8), STOP (3), GO_TO_2 (12), flown on board as
  smooth moves of the given duration (the watchdog does not apply to it).
- Arming: the supervisor's ARM_SYSTEM (port 9, channel 1: [1, arm]) or the older platform request (port 13,
  channel 0: [1, arm]). supervisor.info's bits: 0 can be armed,
  1 is armed, 3 can fly, 4 is flying.
- Kinematics (10 ms steps): the PID position controller with velocity feed-forward, its velocity limits
  (posCtlPid.xyVelMax, zVelMax: 1 m/s by default), an acceleration limit, wind, estimate noise; battery
  from 4.2 V to 3.0 V over `battery_seconds` of flight.
Faults: packet loss both ways (`loss`), link drops (`link_drop START:SECONDS`). Truth (no noise) to a CSV
at 50 Hz, in the Crazyflie's frame (x, y, z up from where it starts).
"""

from __future__ import annotations

import argparse
import csv
import math
import random
import socket
import struct
import sys
import time
from dataclasses import dataclass, field

import numpy as np

DT = 0.01
TRUTH_PERIOD = 0.02
PORT_PARAM, PORT_RPYT, PORT_MEM, PORT_SUPERVISOR = 2, 3, 4, 9
PORT_LINK, PORT_LOG, PORT_SETPOINT, PORT_HL, PORT_PLATFORM = 15, 5, 7, 8, 13
PROTOCOL_VERSION, FIRMWARE = 12, b"2025.02"
PARAM_FLOAT = 0x06
PARAMS = [("posCtlPid", "xyVelMax"), ("posCtlPid", "zVelMax")]  # floats, read-write
PARAMS_CRC = 0x2B41C9E7
LOG_UINT8, LOG_UINT16, LOG_FLOAT = 1, 2, 7
# (group, name, type): the TOC this fake serves
TOC = [("stateEstimate", "x", LOG_FLOAT), ("stateEstimate", "y", LOG_FLOAT), ("stateEstimate", "z", LOG_FLOAT),
       ("stateEstimate", "vx", LOG_FLOAT), ("stateEstimate", "vy", LOG_FLOAT), ("stateEstimate", "vz", LOG_FLOAT),
       ("stabilizer", "roll", LOG_FLOAT), ("stabilizer", "pitch", LOG_FLOAT), ("stabilizer", "yaw", LOG_FLOAT),
       ("pm", "vbat", LOG_FLOAT), ("supervisor", "info", LOG_UINT16), ("radio", "rssi", LOG_UINT8)]
TOC_CRC = 0x5E6A3C21
LOG_FORMATS = {LOG_UINT8: "<B", LOG_UINT16: "<H", LOG_FLOAT: "<f"}
WATCHDOG_LEVEL, WATCHDOG_SHUTDOWN = 0.5, 2.0  # [s] COMMANDER_WDT_TIMEOUT_STABILIZE / _SHUTDOWN


def header(port: int, channel: int) -> int:
    return ((port & 0x0F) << 4) | (0b11 << 2) | (channel & 0x03)


@dataclass
class Config:
    port: int = 0
    xy_vel_max: float = 1.0  # [m/s]
    z_vel_max: float = 1.0
    max_accel: float = 5.0
    wind: tuple[float, float] = (0.0, 0.0)
    noise: float = 0.005  # [m] the estimate's noise (Lighthouse-like)
    loss: float = 0.0
    link_drops: list[tuple[float, float]] = field(default_factory=list)
    battery_seconds: float = 420.0
    truth_log: str = ""
    seed: int = 0


@dataclass
class Move:
    """A high-level commander move: from (p0, t0) to p1 by t0 + duration, smooth (cubic, rest to rest)."""

    p0: np.ndarray
    p1: np.ndarray
    t0: float
    duration: float
    then_off: bool = False  # a landing: motors off at the end

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        s = min(max((t - self.t0) / self.duration, 0.0), 1.0)
        shape, rate = 3 * s * s - 2 * s**3, (6 * s - 6 * s * s) / self.duration
        return self.p0 + shape * (self.p1 - self.p0), rate * (self.p1 - self.p0)


class FakeCrazyflie:
    def __init__(self, cfg: Config) -> None:
        self.cfg = cfg
        self.rng = random.Random(cfg.seed)
        self.noise = np.random.default_rng(cfg.seed)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", cfg.port))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.peer = None
        self.boot = time.monotonic()
        self.p, self.v, self.integral = np.zeros(3), np.zeros(3), np.zeros(3)
        self.armed = False
        self.motors = False
        self.target = self.target_v = None
        self.setpoint_at = -math.inf
        self.move: Move | None = None
        self.battery_used = 0.0
        self.blocks: dict[int, dict] = {}  # id -> {"vars": [toc ids], "period": s, "next": t, "running": bool}
        self.truth = None
        if cfg.truth_log:
            self.truth_file = open(cfg.truth_log, "w", newline="")
            self.truth = csv.writer(self.truth_file)
            self.truth.writerow(["time_s", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "armed", "flying"])

    def now(self) -> float:
        return time.monotonic() - self.boot

    def log(self, text: str) -> None:
        print(f"fake_crazyflie: t={self.now():.2f} {text}", flush=True)

    def link_down(self) -> bool:
        t = self.now()
        return any(a <= t < a + d for a, d in self.cfg.link_drops)

    def send(self, port: int, channel: int, payload: bytes) -> None:
        if self.peer is None or self.link_down() or self.rng.random() < self.cfg.loss:
            return
        try:
            self.sock.sendto(bytes([header(port, channel)]) + payload[:30], self.peer)
        except OSError:
            pass

    def receive(self) -> None:
        while True:
            try:
                data, addr = self.sock.recvfrom(64)
            except (BlockingIOError, InterruptedError, OSError):
                return
            if not data or self.link_down() or self.rng.random() < self.cfg.loss:
                continue
            self.peer = addr
            self.handle(data[0] >> 4, data[0] & 0x03, data[1:])

    # ---- CRTP in -------------------------------------------------------------------------------------------
    def handle(self, port: int, channel: int, data: bytes) -> None:
        if port == PORT_LINK:
            if channel == 1:  # link service source: the firmware's identity, which versioned clients look for
                self.send(PORT_LINK, 1, b"Bitcraze Crazyflie")
            elif self.peer is not None and not self.link_down():
                self.sock.sendto(b"\xff", self.peer)
        elif port == PORT_PLATFORM and channel == 1 and data:
            self.send(PORT_PLATFORM, 1, bytes([0, PROTOCOL_VERSION]) if data[0] == 0 else bytes([1]) + FIRMWARE)
        elif port == PORT_MEM and channel == 0 and data[:1] == b"\x01":  # CMD_INFO_NBR
            self.send(PORT_MEM, 0, bytes([1, 0]))
        elif port == PORT_PARAM:
            self.on_param(channel, data)
        elif port == PORT_RPYT and len(data) >= 14 and struct.unpack_from("<H", data, 12)[0] == 0:
            if self.motors:
                self.log("zero-thrust setpoint: motors off")
            self.motors, self.target, self.move = False, None, None
        elif port == PORT_LOG:
            self.on_log(channel, data)
        elif port == PORT_SETPOINT:
            self.on_setpoint(channel, data)
        elif port == PORT_HL:
            self.on_high_level(data)
        elif port in (PORT_PLATFORM, PORT_SUPERVISOR) and channel == (0 if port == PORT_PLATFORM else 1) \
                and len(data) >= 2 and data[0] == 1:
            if data[1] and not self.armed:
                self.log("armed")
            self.armed = bool(data[1])
            if not self.armed:
                self.motors = False
            self.send(port, channel, bytes([1, int(self.armed)]))

    def on_log(self, channel: int, data: bytes) -> None:
        if not data:
            return
        if channel == 0 and data[0] == 3:  # CMD_TOC_INFO_V2
            self.send(PORT_LOG, 0, struct.pack("<BHIBB", 3, len(TOC), TOC_CRC, 16, 128))
        elif channel == 0 and data[0] == 2 and len(data) >= 3:  # CMD_TOC_ITEM_V2
            index = struct.unpack_from("<H", data, 1)[0]
            if index < len(TOC):
                group, name, kind = TOC[index]
                self.send(PORT_LOG, 0, struct.pack("<BHB", 2, index, kind) + group.encode() + b"\0" + name.encode()
                          + b"\0")
        elif channel == 1:
            self.on_log_control(data)

    def param_value(self, index: int) -> float:
        return self.cfg.xy_vel_max if PARAMS[index][1] == "xyVelMax" else self.cfg.z_vel_max

    def on_param(self, channel: int, data: bytes) -> None:
        if channel == 0 and data[:1] == b"\x03":  # CMD_TOC_INFO_V2
            self.send(PORT_PARAM, 0, struct.pack("<BHI", 3, len(PARAMS), PARAMS_CRC))
        elif channel == 0 and data[:1] == b"\x02" and len(data) >= 3:  # CMD_TOC_ITEM_V2
            index = struct.unpack_from("<H", data, 1)[0]
            if index < len(PARAMS):
                group, name = PARAMS[index]
                self.send(PORT_PARAM, 0, struct.pack("<BHB", 2, index, PARAM_FLOAT) + group.encode() + b"\0"
                          + name.encode() + b"\0")
        elif channel in (1, 2) and len(data) >= 2:
            index = struct.unpack_from("<H", data, 0)[0]
            if index >= len(PARAMS):
                return
            if channel == 2 and len(data) >= 6:
                value = struct.unpack_from("<f", data, 2)[0]
                if math.isfinite(value) and value > 0.0:
                    if PARAMS[index][1] == "xyVelMax":
                        self.cfg.xy_vel_max = value
                    else:
                        self.cfg.z_vel_max = value
                    self.log(f"param {'.'.join(PARAMS[index])} = {value:g}")
            status = b"\x00" if channel == 1 else b""
            self.send(PORT_PARAM, channel, data[:2] + status + struct.pack("<f", self.param_value(index)))

    def on_log_control(self, data: bytes) -> None:
        command, block = data[0], data[1] if len(data) > 1 else 0
        error = 0
        if command == 6:  # CREATE_BLOCK_V2: (storage/fetch byte, toc id u16) per variable
            variables = []
            for i in range(2, len(data) - 2, 3):
                toc_id = struct.unpack_from("<H", data, i + 1)[0]
                if toc_id >= len(TOC):
                    error = 2  # ENOENT
                variables.append(toc_id)
            if block in self.blocks:
                error = 17  # EEXIST
            elif not error:
                size = sum(struct.calcsize(LOG_FORMATS[TOC[i][2]]) for i in variables)
                if size > 26:
                    error = 7  # E2BIG
                else:
                    self.blocks[block] = {"vars": variables, "period": 0.1, "next": 0.0, "running": False}
        elif command == 3:  # START_BLOCK, period in 10 ms
            if block not in self.blocks or len(data) < 3 or data[2] == 0:
                error = 2
            else:
                self.blocks[block].update(period=data[2] * 0.01, running=True, next=self.now())
        elif command == 4:  # STOP_BLOCK
            if block in self.blocks:
                self.blocks[block]["running"] = False
        elif command == 2:  # DELETE_BLOCK
            self.blocks.pop(block, None)
        elif command == 5:  # RESET
            self.blocks.clear()
        self.send(PORT_LOG, 1, bytes([command, block, error]))

    def on_setpoint(self, channel: int, data: bytes) -> None:
        if channel == 1 and data[:1] == b"\x00":  # NOTIFY_SETPOINT_STOP: hand over to the high-level commander
            self.setpoint_at = -math.inf
            return
        if channel != 0 or not data:
            return
        kind = data[0]
        if kind == 0:  # STOP: motors off
            self.motors, self.target = False, None
            return
        if kind == 7 and len(data) >= 17:
            x, y, z, _ = struct.unpack_from("<ffff", data, 1)
            target, velocity = np.array([x, y, z]), np.zeros(3)
        elif kind == 6 and len(data) >= 29:
            values = struct.unpack_from("<hhhhhhhhhIhhh", data, 1)
            target, velocity = np.array(values[0:3]) / 1000.0, np.array(values[3:6]) / 1000.0
        else:
            return
        if not (np.all(np.isfinite(target)) and self.armed):
            return
        self.target, self.target_v, self.setpoint_at, self.move = target, velocity, self.now(), None
        self.motors = True

    def on_high_level(self, data: bytes) -> None:
        if not data or not self.armed:
            return
        t, command = self.now(), data[0]
        if command == 12 and len(data) >= 24:  # GO_TO_2: group, relative, linear, x, y, z, yaw, duration
            _, relative, _, x, y, z, _, duration = struct.unpack_from("<BBBfffff", data, 1)
            goal = np.array([x, y, z]) + (self.p if relative else 0.0)
            self.move = Move(self.p.copy(), goal, t, max(duration, 0.1))
        elif command == 8 and len(data) >= 15:  # LAND_2: group, height, yaw, use current yaw, duration
            _, height, _, _, duration = struct.unpack_from("<Bff?f", data, 1)
            self.move = Move(self.p.copy(), np.array([self.p[0], self.p[1], height]), t, max(duration, 0.1), True)
        elif command == 7 and len(data) >= 15:  # TAKEOFF_2
            _, height, _, _, duration = struct.unpack_from("<Bff?f", data, 1)
            self.move = Move(self.p.copy(), np.array([self.p[0], self.p[1], height]), t, max(duration, 0.1))
        elif command == 3:  # STOP: motors off
            self.move, self.motors = None, False
            return
        else:
            return
        self.motors, self.setpoint_at, self.target = True, -math.inf, None
        self.log(f"high-level command {command}")

    # ---- flight --------------------------------------------------------------------------------------------
    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        if not (self.armed and self.motors):
            return None
        if self.move is not None:
            p, v = self.move.at(t)
            if self.move.then_off and t >= self.move.t0 + self.move.duration:
                self.log("landed (high-level)")
                self.move, self.motors = None, False
                return None
            return p, v
        if self.target is None:
            return None
        age = t - self.setpoint_at
        if age > WATCHDOG_SHUTDOWN:
            self.log("commander watchdog: no setpoint for 2 s, motors off")
            self.motors, self.target = False, None
            return None
        if age > WATCHDOG_LEVEL:
            return self.p.copy(), np.zeros(3)  # level attitude: no position correction, it coasts to rest
        return self.target, self.target_v

    def step(self, t: float) -> None:
        ref = self.reference(t)
        wind = np.array([*self.cfg.wind, 0.0])
        if ref is None:
            self.integral[:] = 0.0
            if self.p[2] > 0.0:  # motors off in the air: it falls
                self.v[2] -= 9.81 * DT
                self.p += DT * self.v
            if self.p[2] <= 0.0:
                self.p[2], self.v[:] = 0.0, 0.0
            return
        target, feed = ref
        command = feed + 2.0 * (target - self.p)  # posCtlPid.xKp = 2
        horizontal = math.hypot(command[0], command[1])
        if horizontal > self.cfg.xy_vel_max:
            command[:2] *= self.cfg.xy_vel_max / horizontal
        command[2] = min(max(command[2], -self.cfg.z_vel_max), self.cfg.z_vel_max)
        error = command - self.v
        self.integral += 1.0 * error * DT
        accel = error / 0.2 + self.integral
        a = float(np.linalg.norm(accel))
        if a > self.cfg.max_accel:
            accel *= self.cfg.max_accel / a
        accel += 0.4 * wind
        self.v = self.v + DT * accel
        self.p = self.p + DT * self.v
        if self.p[2] < 0.0:
            self.p[2], self.v[2] = 0.0, max(self.v[2], 0.0)
        self.battery_used += DT / self.cfg.battery_seconds

    def supervisor_info(self) -> int:
        flying = self.motors and self.p[2] > 0.02
        return 0b1 | (0b10 if self.armed else 0) | 0b1000 | (0b10000 if flying else 0)

    def value(self, toc_id: int) -> bytes:
        group, name, kind = TOC[toc_id]
        fmt = LOG_FORMATS[kind]
        if group == "stateEstimate":
            index = "x y z vx vy vz".split().index(name)
            seen = self.p[index] + self.noise.normal(0.0, self.cfg.noise) if index < 3 else self.v[index - 3]
            return struct.pack(fmt, float(seen))
        if group == "stabilizer":
            attitude = {"roll": -math.degrees(math.atan2(self.v[1], 20.0)),
                        "pitch": math.degrees(math.atan2(self.v[0], 20.0)), "yaw": 0.0}
            return struct.pack(fmt, attitude[name])
        if name == "vbat":
            return struct.pack(fmt, 4.2 - 1.2 * min(self.battery_used, 1.0))
        if name == "info":
            return struct.pack(fmt, self.supervisor_info())
        return struct.pack(fmt, 40)

    def send_logs(self, t: float) -> None:
        stamp = int(t * 1000) & 0xFFFFFF
        for block, b in self.blocks.items():
            if b["running"] and t >= b["next"]:
                b["next"] += b["period"]
                payload = bytes([block]) + stamp.to_bytes(3, "little") + b"".join(self.value(i) for i in b["vars"])
                self.send(PORT_LOG, 2, payload)

    def run(self) -> None:
        print(f"fake_crazyflie: listening on udp://127.0.0.1:{self.port}", flush=True)
        k, next_truth = 0, 0.0
        try:
            while True:
                t_step = (k + 1) * DT
                delay = t_step - self.now()
                self.receive()
                if delay > 0:
                    time.sleep(min(delay, DT))
                    continue
                self.step(t_step)
                k += 1
                self.send_logs(t_step)
                if self.truth is not None and t_step >= next_truth:
                    next_truth = t_step + TRUTH_PERIOD
                    self.truth.writerow([f"{time.time():.4f}", *(f"{x:.4f}" for x in self.p),
                                         *(f"{x:.4f}" for x in self.v), int(self.armed),
                                         int(bool(self.supervisor_info() & 0b10000))])
        finally:
            if self.truth is not None:
                self.truth_file.close()


def _pair(text: str) -> tuple[float, float]:
    a, b = text.split(":")
    return float(a), float(b)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="fake_crazyflie", description=__doc__.splitlines()[0])
    ap.add_argument("--port", type=int, default=0, help="UDP port on 127.0.0.1 (cflib scans 19850-19859; 0: any)")
    ap.add_argument("--xy-vel-max", type=float, default=1.0, help="posCtlPid.xyVelMax [m/s]")
    ap.add_argument("--wind", default="0:0", help="x:y [m/s]")
    ap.add_argument("--noise", type=float, default=0.005)
    ap.add_argument("--loss", type=float, default=0.0)
    ap.add_argument("--link-drop", action="append", default=[], help="START:SECONDS after boot")
    ap.add_argument("--truth-log", default="")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        if not 0.0 <= a.loss < 1.0:
            raise ValueError("--loss: must be in [0, 1)")
        fake = FakeCrazyflie(Config(port=a.port, xy_vel_max=a.xy_vel_max, wind=_pair(a.wind), noise=a.noise,
                                    loss=a.loss, link_drops=[_pair(x) for x in a.link_drop],
                                    truth_log=a.truth_log, seed=a.seed))
    except (ValueError, OSError) as exc:
        print(f"fake_crazyflie: {exc}", file=sys.stderr)
        sys.exit(2)
    try:
        fake.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
