"""The flight's state machine and its rules, against a scripted vehicle whose telemetry the test sets."""

import math

import numpy as np
import pytest
from segame_redteam.flight import FlightConfig, Geofence, RedteamFlight, common_period, next_launch
from segame_redteam.frames import LocalFrame
from segame_redteam.path import straight_path
from segame_redteam.vehicle import (
    ACCEPTED,
    ARM,
    HOLD,
    LAND,
    MODE,
    OTHER,
    REFUSED,
    UNSUPPORTED,
    CommandAnswer,
    Telemetry,
    TruthSample,
)


class ScriptedVehicle:
    """Obeys every request at once (a perfect autopilot), and records them."""

    def __init__(self):
        self.local = LocalFrame((0.0, 0.0, 0.0))
        self.tel = Telemetry(heard_at=0.0, mode=OTHER, battery_pct=90.0)
        self.position = np.array([10.0, 10.0, 0.0])
        self.requests = []
        self.setpoints = []

    def telemetry(self):
        self.tel.truth = TruthSample(0.0, self.position.copy(), np.zeros(3), np.array([0, 0, 0, 1.0]), 0)
        return self.tel

    def needs_setpoints_before_follow(self):
        return True

    def needs_takeoff_command(self):
        return False

    def request_mode(self, mode):
        self.requests.append(mode)
        self.tel.mode = mode

    def arm(self):
        self.requests.append("arm")
        self.tel.armed = True

    def send_setpoint(self, p, v):
        self.setpoints.append((np.asarray(p).copy(), np.asarray(v).copy()))
        self.position = np.asarray(p, dtype=float).copy()  # it flies there at once


class RefusingVehicle(ScriptedVehicle):
    """Answers each arm, and each mode request in `refused_modes`, with `outcome` a moment later, and
    does nothing; the rest as ScriptedVehicle."""

    def __init__(self, outcome, refused_modes=()):
        super().__init__()
        self.outcome, self.refused_modes, self.now = outcome, refused_modes, 0.0

    def arm(self):
        self.requests.append("arm")
        self.tel.answers[ARM] = CommandAnswer(self.outcome, f"MAV_RESULT_{self.outcome.upper()}", self.now + 0.01)

    def request_mode(self, mode):
        if mode not in self.refused_modes:
            return super().request_mode(mode)
        self.requests.append(mode)
        self.tel.answers[MODE] = CommandAnswer(self.outcome, f"MAV_RESULT_{self.outcome.upper()}", self.now + 0.01)


def fly(flight, vehicle, t0, t1, dt=0.05, heard=True):
    t = t0
    while t < t1:
        vehicle.now = t
        if heard:
            vehicle.tel.heard_at = t
        flight.tick(t)
        t += dt
    return t


def make(allow_arm=True, vehicle=None, reasons=None, **kw):
    vehicle = vehicle or ScriptedVehicle()
    states = []
    reasons = [] if reasons is None else reasons
    flight = RedteamFlight(vehicle, FlightConfig(allow_arm=allow_arm, geofence=(0, 100, 0, 100), **kw),
                           on_state=lambda s, r: (states.append(s), reasons.append(r)))
    path = straight_path((10.0, 10.0), (30.0, 10.0), 20.0, 3.0)
    assert flight.set_path(path, launch=10.0) == ""
    return vehicle, flight, states


def test_flies_the_path_on_the_launch_clock():
    vehicle, flight, states = make()
    fly(flight, vehicle, 0.0, 20.0)
    assert states[:7] == ["ready", "preflight", "arming", "takeoff", "to_start", "waiting_for_launch", "following"]
    assert flight.launch == 10.0
    assert np.allclose(vehicle.position, [20.0, 10.0, 3.0], atol=0.1)  # 10 s after launch: half way


def test_nothing_arms_without_the_parameter():
    vehicle, flight, states = make(allow_arm=False)
    fly(flight, vehicle, 0.0, 15.0)
    assert set(states) == {"ready"} and "arm" not in vehicle.requests and not vehicle.setpoints
    assert "allow_arm" in flight.reason


def test_geofence_breach_holds():
    vehicle, flight, states = make()
    t = fly(flight, vehicle, 0.0, 12.0)
    vehicle.position = np.array([-6.0, 10.0, 3.0])  # 6 m outside the box, the margin is 5
    fly(flight, vehicle, t, t + 1.0)
    assert states[-1] == "hold" and vehicle.requests[-1] == HOLD


def test_link_loss_holds_then_lands_and_never_resumes():
    vehicle, flight, states = make(link_timeout=1.5, link_land_after=5.0)
    t = fly(flight, vehicle, 0.0, 12.0)
    t = fly(flight, vehicle, t, t + 3.0, heard=False)
    assert states[-1] == "link_lost_hold" and vehicle.requests[-1] == HOLD
    t = fly(flight, vehicle, t, t + 3.0, heard=False)
    assert states[-1] == "link_lost_land" and vehicle.requests[-1] == LAND
    count = len(vehicle.setpoints)
    fly(flight, vehicle, t, t + 3.0)  # the link is back: it goes on landing, the path does not resume
    assert states[-1] == "link_lost_land" and len(vehicle.setpoints) == count


def test_low_battery_lands_and_abort_is_final():
    vehicle, flight, states = make()
    t = fly(flight, vehicle, 0.0, 12.0)
    vehicle.tel.battery_pct = 20.0
    t = fly(flight, vehicle, t, t + 0.2)
    assert states[-1] == "land" and vehicle.requests[-1] == LAND
    assert flight.abort("sideways", t).startswith("action:")
    assert flight.abort("return", t) == "" and states[-1] == "return"


def test_path_outside_the_fence_is_refused():
    vehicle, flight, _ = make()
    refused = flight.set_path(straight_path((10.0, 10.0), (130.0, 10.0), 20.0, 3.0), 10.0)
    assert "waypoint 1" in refused and "geofence" in refused


def test_a_late_vehicle_waits_for_the_same_phase():
    assert next_launch(100.0, 30.0, ready=95.0) == 100.0
    assert next_launch(100.0, 30.0, ready=101.0) == 130.0
    assert next_launch(100.0, 30.0, ready=160.0) == 160.0
    assert math.isinf(next_launch(100.0, 0.0, ready=101.0))
    assert common_period([20.0, 30.0]) == pytest.approx(60.0)
    assert common_period([25.0, 25.0000001]) == pytest.approx(25.0000001)
    assert common_period([7.3, 11.9]) == pytest.approx(0.0) or common_period([7.3, 11.9]) > 80.0
    assert common_period([]) == 0.0


def test_geofence_box_margin_and_ceiling():
    fence = Geofence((0, 10, 0, 10), margin=2.0, ceiling=50.0)
    assert fence.contains([-1.9, 11.9, 3.0]) and not fence.contains([-2.1, 5.0, 3.0])
    assert not fence.contains([5.0, 5.0, 50.1])


def test_a_refused_arm_is_said_each_time_and_repeated_until_the_tries_run_out():
    reasons = []
    vehicle, flight, states = make(vehicle=RefusingVehicle(REFUSED), reasons=reasons)
    fly(flight, vehicle, 0.0, 14.0)
    refusals = [r for r in reasons if "arm refused by the vehicle (MAV_RESULT_REFUSED)" in r]
    assert vehicle.requests.count("arm") == 9 and len(refusals) == 8, reasons  # the 9th ends it first
    assert states[-1] == "failed" and "arming" in flight.reason


def test_an_unsupported_arm_fails_the_flight_at_once():
    vehicle, flight, states = make(vehicle=RefusingVehicle(UNSUPPORTED))
    fly(flight, vehicle, 0.0, 5.0)
    assert vehicle.requests.count("arm") == 1
    assert states[-1] == "failed" and "does not do arm (MAV_RESULT_UNSUPPORTED)" in flight.reason


def test_an_accepted_command_waits_for_the_heartbeat_before_a_repeat():
    vehicle, flight, _ = make(vehicle=RefusingVehicle(ACCEPTED))  # accepts, and never shows it armed
    fly(flight, vehicle, 0.0, 4.5)  # preflight (1 s of setpoints), then arm at ~1.05 s
    assert vehicle.requests.count("arm") == 2  # at ~1.05 and ~4.05 s: 3 s apart, not 1


def test_a_hold_the_vehicle_refuses_three_times_becomes_a_land():
    vehicle = RefusingVehicle(REFUSED, refused_modes=(HOLD,))
    vehicle, flight, states = make(vehicle=vehicle)
    vehicle.arm = ScriptedVehicle.arm.__get__(vehicle)  # arms at once
    t = fly(flight, vehicle, 0.0, 12.0)
    vehicle.now = t
    assert flight.abort("hold", t) == ""
    fly(flight, vehicle, t, t + 4.0)
    assert vehicle.requests.count(HOLD) == 3, vehicle.requests
    assert states[-1] == "land" and vehicle.requests[-1] == LAND and vehicle.tel.mode == LAND
    assert "hold refused by the vehicle (MAV_RESULT_REFUSED): land instead" in flight.reason
