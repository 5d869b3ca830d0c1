"""The flight's state machine and its rules, against a scripted vehicle whose telemetry the test sets."""

import math

import numpy as np
import pytest
from segame_redteam.flight import FlightConfig, Geofence, RedteamFlight, common_period, next_launch
from segame_redteam.frames import LocalFrame
from segame_redteam.path import straight_path
from segame_redteam.vehicle import HOLD, LAND, OTHER, Telemetry, TruthSample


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


def fly(flight, vehicle, t0, t1, dt=0.05, heard=True):
    t = t0
    while t < t1:
        if heard:
            vehicle.tel.heard_at = t
        flight.tick(t)
        t += dt
    return t


def make(allow_arm=True, **kw):
    vehicle = ScriptedVehicle()
    states = []
    flight = RedteamFlight(vehicle, FlightConfig(allow_arm=allow_arm, geofence=(0, 100, 0, 100), **kw),
                           on_state=lambda s, r: states.append(s))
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
