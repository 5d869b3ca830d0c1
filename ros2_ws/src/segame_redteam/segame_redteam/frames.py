"""Map frame (ENU, REP 103/105) to the vehicle's frames, used only inside the vehicle clients.

- Local NED: MAVLink's MAV_FRAME_LOCAL_NED, x north, y east, z down, from the vehicle's local origin
  (its EKF origin, normally where it was armed), whose map position is `origin`.
- WGS84: when the site gives its `geodetic_origin` (the latitude, longitude and ellipsoidal height of the
  map origin, map x east and y north at it), through ECEF: exact on the ellipsoid, not a flat-earth
  approximation, so a kilometre-sized site is as right as a small one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

WGS84_A = 6378137.0  # [m] semi-major axis
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


def enu_to_ned(v) -> np.ndarray:
    """(east, north, up) -> (north, east, down); the same swap converts back."""
    e, n, u = np.asarray(v, dtype=float)
    return np.array([n, e, -u])


ned_to_enu = enu_to_ned


@dataclass(frozen=True)
class LocalFrame:
    """The vehicle's local NED frame, whose origin sits at `origin` [m] in the map frame."""

    origin: tuple[float, float, float]

    def to_ned(self, p_map) -> np.ndarray:
        return enu_to_ned(np.asarray(p_map, dtype=float) - np.asarray(self.origin))

    def velocity_to_ned(self, v_map) -> np.ndarray:
        return enu_to_ned(v_map)

    def to_map(self, p_ned) -> np.ndarray:
        return ned_to_enu(p_ned) + np.asarray(self.origin)

    def velocity_to_map(self, v_ned) -> np.ndarray:
        return ned_to_enu(v_ned)


def geodetic_to_ecef(lat_deg: float, lon_deg: float, height: float) -> np.ndarray:
    phi, lam = math.radians(lat_deg), math.radians(lon_deg)
    n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * math.sin(phi) ** 2)
    return np.array([(n + height) * math.cos(phi) * math.cos(lam), (n + height) * math.cos(phi) * math.sin(lam),
                     (n * (1.0 - WGS84_E2) + height) * math.sin(phi)])


def ecef_to_geodetic(xyz) -> tuple[float, float, float]:
    """lat [deg], lon [deg], ellipsoidal height [m]; fixed-point iteration on the latitude (converges to
    below a micrometre in a handful of rounds anywhere but the poles' axis)."""
    x, y, z = (float(c) for c in xyz)
    lam = math.atan2(y, x)
    p = math.hypot(x, y)
    phi = math.atan2(z, p * (1.0 - WGS84_E2))
    height = 0.0
    for _ in range(10):
        n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * math.sin(phi) ** 2)
        height = p / math.cos(phi) - n
        phi = math.atan2(z, p * (1.0 - WGS84_E2 * n / (n + height)))
    return math.degrees(phi), math.degrees(lam), height


def _enu_rotation(lat_deg: float, lon_deg: float) -> np.ndarray:
    """Rows: the east, north and up unit vectors at (lat, lon) in ECEF."""
    phi, lam = math.radians(lat_deg), math.radians(lon_deg)
    sp, cp, sl, cl = math.sin(phi), math.cos(phi), math.sin(lam), math.cos(lam)
    return np.array([[-sl, cl, 0.0], [-sp * cl, -sp * sl, cp], [cp * cl, cp * sl, sp]])


@dataclass(frozen=True)
class GeodeticFrame:
    """The map frame anchored on WGS84: map (0, 0, 0) is (lat, lon, height), x east, y north, z up."""

    lat_deg: float
    lon_deg: float
    height: float = 0.0

    def __post_init__(self) -> None:
        if not (-90.0 < self.lat_deg < 90.0 and -180.0 <= self.lon_deg <= 180.0 and math.isfinite(self.height)):
            raise ValueError(f"geodetic_origin: ({self.lat_deg}, {self.lon_deg}, {self.height}) is not a "
                             "latitude in (-90, 90), a longitude in [-180, 180] and a finite height")

    def to_geodetic(self, p_map) -> tuple[float, float, float]:
        origin = geodetic_to_ecef(self.lat_deg, self.lon_deg, self.height)
        rot = _enu_rotation(self.lat_deg, self.lon_deg)
        return ecef_to_geodetic(origin + rot.T @ np.asarray(p_map, dtype=float))

    def to_map(self, lat_deg: float, lon_deg: float, height: float) -> np.ndarray:
        origin = geodetic_to_ecef(self.lat_deg, self.lon_deg, self.height)
        rot = _enu_rotation(self.lat_deg, self.lon_deg)
        return rot @ (geodetic_to_ecef(lat_deg, lon_deg, height) - origin)
