"""Frame conversions against closed forms that do not go through ECEF."""

import math

import numpy as np
import pytest
from segame_redteam.frames import GeodeticFrame, LocalFrame, enu_to_ned, geodetic_to_ecef


def test_enu_ned_swap_and_local_origin():
    assert enu_to_ned([1.0, 2.0, 3.0]).tolist() == [2.0, 1.0, -3.0]
    frame = LocalFrame(origin=(10.0, 20.0, 0.5))
    ned = frame.to_ned([13.0, 24.0, 5.5])  # 3 m east, 4 m north, 5 m up of the origin
    assert ned.tolist() == [4.0, 3.0, -5.0]
    assert np.allclose(frame.to_map(ned), [13.0, 24.0, 5.5])


def test_north_offset_matches_meridian_arc():
    # meridian radius of curvature M = a (1 - e2) / (1 - e2 sin^2 phi)^1.5: 100 m north is 100 / M rad
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    lat = 52.0
    m = a * (1 - e2) / (1 - e2 * math.sin(math.radians(lat)) ** 2) ** 1.5
    frame = GeodeticFrame(lat, 4.0, 0.0)
    lat2, lon2, h2 = frame.to_geodetic([0.0, 100.0, 0.0])
    assert lat2 - lat == pytest.approx(math.degrees(100.0 / m), rel=1e-6)
    assert lon2 == pytest.approx(4.0, abs=1e-12)
    assert h2 == pytest.approx(100.0**2 / (2 * m), rel=0.01)  # the tangent plane rises above the curved earth


def test_east_offset_matches_parallel_circle():
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    lat = -33.0
    n = a / math.sqrt(1 - e2 * math.sin(math.radians(lat)) ** 2)
    frame = GeodeticFrame(lat, 151.0, 20.0)
    _, lon2, _ = frame.to_geodetic([50.0, 0.0, 0.0])
    assert lon2 - 151.0 == pytest.approx(math.degrees(50.0 / ((n + 20.0) * math.cos(math.radians(lat)))), rel=1e-6)


def test_round_trip_and_ecef_of_equator():
    assert np.allclose(geodetic_to_ecef(0.0, 0.0, 0.0), [6378137.0, 0.0, 0.0])
    frame = GeodeticFrame(47.3, 8.5, 400.0)
    for p in ([0.0, 0.0, 0.0], [1200.0, -800.0, 35.0], [-3.0, 7.0, 120.0]):
        assert np.allclose(frame.to_map(*frame.to_geodetic(p)), p, atol=1e-6)


def test_bad_origin_refused():
    with pytest.raises(ValueError, match="geodetic_origin"):
        GeodeticFrame(95.0, 0.0)
