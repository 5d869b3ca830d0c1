"""The sim's drone as one of its processes holds it (the node, the truth process, each camera process).

The sim node decides what the drone flies; every other process flies its own copy, told what the node was
told: each new path with the instant the node switched to it, each new flight's limits, each vehicle sample.
A Flight is a pure function of those (world/flight.py), so every copy is the one trajectory.
"""

from __future__ import annotations

import math

import numpy as np

from .flight import Flight, FlightLimits, TimedPath
from .objects import Drone
from .vehicle_track import VehicleTrack

HEADING_MIN_SPEED = 0.05  # [m/s] slower than this the drone is drawn facing east (its heading is noise)


class DroneCopy:
    """No drone, a Flight told (path, instant) pairs, or a VehicleTrack of the vehicle's samples."""

    def __init__(self, limits: FlightLimits, flight: Flight | VehicleTrack | None = None,
                 track: VehicleTrack | None = None) -> None:
        self.limits = limits
        self.flight = flight
        self.track = track  # the vehicle's samples (drone_source redteam_truth), flown from the first one

    def new_flight(self, limits: FlightLimits) -> None:
        """The sim's next flight: no drone until its first path, flown with `limits` from the path's start."""
        self.limits, self.flight = limits, None

    def tell(self, path: TimedPath, at: float) -> None:
        """The drone flies `path` from the instant `at` [s] on (from its first point if it had none)."""
        if self.flight is None:
            self.flight = Flight(path, self.limits)
        else:
            self.flight.set_path(path, at=at)

    def add_sample(self, t: float, position, velocity) -> None:
        """One of the vehicle's samples (already accepted by the node): the drone is the vehicle from the first."""
        if self.track is None:
            self.track = VehicleTrack()
        first = self.track.empty
        if self.track.add(t, position, velocity) and first:
            self.flight = self.track

    def drone_at(self, t: float) -> Drone | None:
        """The drone to draw at `t` [s]: its position and its heading along its velocity."""
        if self.flight is None:
            return None
        if self.limits.drawn_from_launch and isinstance(self.flight, Flight) and t < self.flight.launch:
            return None
        p, v = self.flight.state(t)
        yaw = math.atan2(v[1], v[0]) if np.hypot(v[0], v[1]) > HEADING_MIN_SPEED else 0.0
        return Drone(p, yaw)
