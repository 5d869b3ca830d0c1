"""The sim's drone from a vehicle's telemetry: interpolation, a short carry-on, then held."""

import numpy as np
from segame_sim.world.vehicle_track import EXTRAPOLATE_AT_MOST, VehicleTrack


def test_interpolates_extrapolates_briefly_and_holds():
    track = VehicleTrack()
    assert track.add(10.0, (0.0, 0.0, 2.0), (1.0, 0.0, 0.0))
    assert track.add(10.04, (0.04, 0.0, 2.0), (1.0, 0.0, 0.0))
    assert not track.add(10.02, (9.0, 9.0, 9.0), (0.0, 0.0, 0.0))  # out of order: ignored
    assert not track.add(11.0, (float("nan"), 0.0, 0.0), (0.0, 0.0, 0.0))
    p, v = track.state(10.01)
    assert np.allclose(p, [0.01, 0.0, 2.0]) and np.allclose(v, [1.0, 0.0, 0.0])
    assert np.allclose(track.state(10.14)[0], [0.14, 0.0, 2.0])
    assert np.allclose(track.state(20.0)[0], [0.04 + EXTRAPOLATE_AT_MOST, 0.0, 2.0])
    assert np.allclose(track.state(5.0)[0], [0.0, 0.0, 2.0])
