"""home_heading and pan direction from two landmark sightings, against cameras built from known answers."""

import math

import pytest
from segame_ptz.commissioning import frame_from_landmarks, home_heading_from
from segame_ptz.driver import MountFrame


def sighting(camera, landmark, truth: MountFrame) -> tuple[tuple[float, float], float]:
    """What the crew reads: the camera's pan [deg] when it looks at `landmark`, for a camera mounted as `truth`."""
    b = math.atan2(landmark[1] - camera[1], landmark[0] - camera[0])
    deg = float(truth.to_camera(b, 180.0))
    return landmark, deg % 360.0


@pytest.mark.parametrize("home_deg", [0.0, 73.0, 181.5, -120.0])
@pytest.mark.parametrize("clockwise", [True, False])
def test_two_sightings_recover_the_mount(home_deg, clockwise):
    camera = (12.0, -4.0)
    truth = MountFrame(math.radians(home_deg), clockwise)
    marks = [(40.0, 10.0), (-5.0, 30.0)]
    found = frame_from_landmarks(camera, [sighting(camera, m, truth) for m in marks])
    assert found.clockwise == clockwise
    assert math.degrees(abs(math.remainder(found.home_heading - truth.home_heading, 2 * math.pi))) < 1e-9
    for pan in (10.0, 100.0, 300.0):  # the recovered frame maps every pan as the true one
        assert found.to_map(pan) == pytest.approx(truth.to_map(pan), abs=1e-9)


def test_contradicting_or_useless_sightings_are_refused():
    camera = (0.0, 0.0)
    with pytest.raises(ValueError, match="calibrate counts per degree"):
        frame_from_landmarks(camera, [((10.0, 0.0), 100.0), ((0.0, 10.0), 100.0 - 60.0)])  # 90 deg apart, 60 read
    with pytest.raises(ValueError, match="apart as seen from the camera"):
        frame_from_landmarks(camera, [((10.0, 0.0), 100.0), ((10.0, 0.5), 97.0)])
    with pytest.raises(ValueError, match="exactly two"):
        frame_from_landmarks(camera, [((10.0, 0.0), 100.0)])


def test_compass_heading_at_a_known_pan():
    # a clockwise camera that looks north (90 deg map heading) at pan 30 has pan 0 at heading 120 deg
    assert math.degrees(home_heading_from(math.radians(90.0), 30.0, clockwise=True)) == pytest.approx(120.0)
