"""record_proposals.py --sim-wall: the plain wall stands behind the near drone on its ray, never between it and
the camera (a wall in front would hide the drone and label a blank wall as the drone)."""

import math

import numpy as np
import pytest
from harness import load_bench


@pytest.fixture(scope="module")
def rp():
    return load_bench("record_proposals")


@pytest.mark.parametrize("index", [208, 210, 214])
def test_the_wall_is_behind_the_drone_across_its_ray(rp, index):
    spec = rp.nearer(rp.bd.encounter_spec(index, 1280, 720, "hover"), index, (1.5, 8.0), True, (320, 180, 30))
    wall = rp.wall_behind(spec, index)
    corners = np.asarray(wall.footprint) - np.asarray(spec.mount[:2])
    distances = np.hypot(corners[:, 0], corners[:, 1])
    assert distances.min() > spec.drone.range + 3.0, (distances, spec.drone.range)
    centre = corners.mean(axis=0)
    off = math.remainder(math.atan2(centre[1], centre[0]) - spec.drone.bearing, math.tau)
    assert abs(off) < 1e-9
    assert wall.height >= spec.drone.altitude + 2.0  # it fills the view behind the drone, not just below it
