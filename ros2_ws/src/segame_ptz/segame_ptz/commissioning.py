"""Where a mounted camera's pan 0 looks, and which way its pan counts, from two sightings of landmarks.

A crew aims the camera at two landmarks whose map positions are known and reads the camera's pan for
each (degrees, as the camera counts them). The bearings from the camera to the landmarks differ by
db in the map frame (CCW); the pan readings differ by dp. A camera counting clockwise shows dp = -db,
one counting counter-clockwise dp = +db (modulo 360 deg: the axis may go the long way round between
its end stops); anything else means the pan readings are not in degrees
(calibrate counts per degree first) or a landmark was misidentified. Then home_heading = bearing -
sign * pan for either sighting (sign -1 clockwise). With a compass instead: the map heading at one
known pan gives home_heading the same way, the direction taken from the camera model.
"""

from __future__ import annotations

import math

from segame_common.pan_schedule import wrap_angle

from .driver import MountFrame

MIN_SEPARATION = math.radians(10.0)  # landmarks closer in bearing than this cannot tell the direction
AGREEMENT = 0.1  # |(|dp| / |db|) - 1| beyond this: the sightings contradict each other


def bearing(camera_xy: tuple[float, float], point_xy: tuple[float, float]) -> float:
    """Map-frame bearing from the camera to a point [rad], CCW from +x."""
    return math.atan2(point_xy[1] - camera_xy[1], point_xy[0] - camera_xy[0])


def frame_from_landmarks(camera_xy: tuple[float, float],
                         sightings: list[tuple[tuple[float, float], float]]) -> MountFrame:
    """MountFrame from two (landmark x, y [m], camera pan [deg]) sightings; ValueError naming the problem."""
    if len(sightings) != 2:
        raise ValueError(f"--landmark: give exactly two sightings, got {len(sightings)}")
    (l1, p1), (l2, p2) = sightings
    b1, b2 = bearing(camera_xy, l1), bearing(camera_xy, l2)
    db = wrap_angle(b2 - b1)
    dp = math.radians(p2 - p1)
    if not MIN_SEPARATION <= abs(db) <= math.pi - MIN_SEPARATION:
        raise ValueError(f"--landmark: the landmarks are {math.degrees(abs(db)):.1f} deg apart as seen from the "
                         f"camera; pick two {math.degrees(MIN_SEPARATION):.0f}-"
                         f"{180 - math.degrees(MIN_SEPARATION):.0f} deg apart")
    # the pan may have gone the long way round (the axis cannot cross its end stops): compare modulo 360 deg
    misfit_clockwise, misfit_ccw = abs(wrap_angle(dp + db)), abs(wrap_angle(dp - db))
    if min(misfit_clockwise, misfit_ccw) > AGREEMENT * abs(db):
        raise ValueError(f"--landmark: the pan moved {math.degrees(abs(dp)):.1f} deg between landmarks "
                         f"{math.degrees(abs(db)):.1f} deg apart; calibrate counts per degree first or check "
                         "the landmarks")
    clockwise = misfit_clockwise < misfit_ccw
    return MountFrame(home_heading_from(b1, p1, clockwise), clockwise)


def home_heading_from(map_heading: float, pan_deg: float, clockwise: bool) -> float:
    """home_heading [rad] from the map heading [rad] the camera looks along at camera pan `pan_deg`."""
    sign = -1.0 if clockwise else 1.0
    return wrap_angle(map_heading - sign * math.radians(pan_deg))


def params_block(camera_id: str, frame: MountFrame, calibration_file: str) -> dict:
    """The camera's block of the driver's params file (keyed by node name = camera id)."""
    return {camera_id: {"ros__parameters": {"home_heading": float(frame.home_heading),
                                            "pan_clockwise": bool(frame.clockwise),
                                            "calibration_file": calibration_file}}}
