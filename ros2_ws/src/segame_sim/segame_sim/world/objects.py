"""The objects of the simulated world as the cameras see them, without ROS: buildings in 3-D, the drone, and clutter.

Everything that moves is a pure function of time and the seed, so two runs with one seed give the
same world at the same instant whichever frames are asked for (no state advanced frame by frame).
Units: metres, seconds, radians, map frame (x east, y north, z up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# Crazyflie 2.1: 92 mm rotor to rotor (diagonal), 27 g, dark body; propellers 45 mm across.
CRAZYFLIE_SPAN = 0.092  # [m] rotor centre to rotor centre, diagonal
CRAZYFLIE_ROTOR_RADIUS = 0.0225  # [m]
CRAZYFLIE_BODY_RADIUS = 0.016  # [m]
CRAZYFLIE_ARM_WIDTH = 0.007  # [m]


@dataclass(frozen=True)
class Prism:
    """A building: convex footprint (counter-clockwise, (n, 2) [m]) extruded from the ground to `height`."""

    footprint: np.ndarray
    height: float  # [m]

    def __post_init__(self) -> None:
        f = np.asarray(self.footprint, dtype=float)
        area2 = float(np.sum(f[:, 0] * np.roll(f[:, 1], -1) - np.roll(f[:, 0], -1) * f[:, 1]))
        object.__setattr__(self, "footprint", f if area2 > 0 else f[::-1].copy())  # counter-clockwise

    def faces(self) -> list[tuple[np.ndarray, np.ndarray, str]]:
        """(vertices (k, 3), outward normal (3,), kind) for each wall and the roof (computed once)."""
        cached = self.__dict__.get("_faces")
        if cached is None:
            f, h = self.footprint, self.height
            cached = []
            for i in range(len(f)):
                a, b = f[i], f[(i + 1) % len(f)]
                cached.append((np.array([[*a, 0.0], [*b, 0.0], [*b, h], [*a, h]]),
                               np.array([b[1] - a[1], a[0] - b[0], 0.0]), "wall"))
            cached.append((np.column_stack([f, np.full(len(f), h)]), np.array([0.0, 0.0, 1.0]), "roof"))
            object.__setattr__(self, "_faces", cached)
        return cached

    def blocks(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Does the segment a -> b (3-D) pass through this prism? (Cyrus-Beck clip on the footprint.)"""
        d = b[:2] - a[:2]
        t0, t1 = 0.0, 1.0
        f = self.footprint
        for i in range(len(f)):
            edge = f[(i + 1) % len(f)] - f[i]
            normal = np.array([edge[1], -edge[0]])  # outward for a counter-clockwise polygon
            num = float(normal @ (f[i] - a[:2]))
            den = float(normal @ d)
            if abs(den) < 1e-12:
                if num < 0.0:
                    return False
                continue
            t = num / den
            if den < 0.0:
                t0 = max(t0, t)
            else:
                t1 = min(t1, t)
            if t0 >= t1 - 1e-9:
                return False
        z0, z1 = a[2] + t0 * (b[2] - a[2]), a[2] + t1 * (b[2] - a[2])
        return min(z0, z1) < self.height


WALL_TOLERANCE = 0.5  # [m] a camera this near a building's boundary, inside or out, is mounted on that wall


@dataclass(frozen=True)
class WallMount:
    """Where a camera mounted on a building's wall sees from, for that building alone: its position moved onto
    the wall's outer face. The housing may sit a little inside the footprint (a mount given to a few cm), and
    a ray leaving through the wall it is on must not count its own building as blocking it."""

    building: int  # index of the camera's building in the list the renderer is given
    origin: np.ndarray  # (3,) [m] on the wall's outer face, at the camera's height


def wall_mount(buildings: list[Prism], position, tolerance: float = WALL_TOLERANCE) -> WallMount | None:
    """The wall the camera at `position` is on: the nearest boundary point of any building within `tolerance`."""
    eye = np.asarray(position, dtype=float)
    best: tuple[float, int, np.ndarray] | None = None
    for k, b in enumerate(buildings):
        f = b.footprint
        for i in range(len(f)):
            a, edge = f[i], f[(i + 1) % len(f)] - f[i]
            s = float(np.clip((eye[:2] - a) @ edge / max(float(edge @ edge), 1e-18), 0.0, 1.0))
            foot = a + s * edge
            distance = float(np.linalg.norm(eye[:2] - foot))
            if distance <= tolerance and (best is None or distance < best[0]):
                outward = np.array([edge[1], -edge[0]]) / max(float(np.linalg.norm(edge)), 1e-18)
                best = (distance, k, np.array([*(foot + 1e-6 * outward), eye[2]]))
    return None if best is None else WallMount(best[1], best[2])


@dataclass(frozen=True)
class Drone:
    """The attacker's body at one instant: centre [m] and heading [rad]."""

    position: np.ndarray
    yaw: float = 0.0

    def parts(self) -> list[tuple[np.ndarray, float]]:
        """(centre (3,), radius [m]) of the body and the four rotors (an X frame)."""
        half = 0.5 * CRAZYFLIE_SPAN
        rotors = [(self.position + half * np.array([math.cos(self.yaw + a), math.sin(self.yaw + a), 0.0]),
                   CRAZYFLIE_ROTOR_RADIUS) for a in (math.pi / 4, 3 * math.pi / 4, 5 * math.pi / 4, 7 * math.pi / 4)]
        return [(self.position, CRAZYFLIE_BODY_RADIUS), *rotors]


@dataclass(frozen=True)
class Clutter:
    """Seeded clutter a field camera sees; `at(t)` gives where everything is at time t [s]."""

    seed: int = 0
    clouds: int = 6
    flocks: int = 3
    birds_per_flock: int = 4
    trees: int = 8
    wind: float = 3.0  # [m/s] drives clouds and foliage
    area: tuple[float, float, float, float] = (0.0, 100.0, 0.0, 100.0)  # x0, x1, y0, y1 [m]
    _p: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        rng = np.random.default_rng([self.seed, 7321])
        x0, x1, y0, y1 = self.area
        self._p.update(
            cloud_az=rng.uniform(-math.pi, math.pi, self.clouds), cloud_el=rng.uniform(0.08, 0.45, self.clouds),
            cloud_size=rng.uniform(0.06, 0.2, self.clouds), cloud_rate=rng.uniform(0.3, 1.0, self.clouds),
            flock_centre=np.column_stack([rng.uniform(x0, x1, self.flocks), rng.uniform(y0, y1, self.flocks),
                                          rng.uniform(8.0, 50.0, self.flocks)]),
            flock_heading=rng.uniform(-math.pi, math.pi, self.flocks),
            flock_speed=rng.uniform(5.0, 15.0, self.flocks),
            flock_turn=rng.uniform(-0.15, 0.15, self.flocks),
            bird_offset=rng.normal(0.0, 2.5, (self.flocks, self.birds_per_flock, 3)),
            bird_flap=rng.uniform(3.0, 8.0, (self.flocks, self.birds_per_flock)),
            bird_phase=rng.uniform(0.0, 2 * math.pi, (self.flocks, self.birds_per_flock)),
            tree_xy=np.column_stack([rng.uniform(x0, x1, self.trees), rng.uniform(y0, y1, self.trees)]),
            tree_height=rng.uniform(4.0, 10.0, self.trees), tree_phase=rng.uniform(0.0, 2 * math.pi, self.trees),
            gain_phase=rng.uniform(0.0, 2 * math.pi, 2),
        )

    def clouds_at(self, t: float) -> np.ndarray:
        """(n, 3): azimuth [rad], elevation [rad], angular radius [rad] of each cloud."""
        p = self._p
        az = p["cloud_az"] + t * self.wind * p["cloud_rate"] / 2000.0  # 2 km away: wind in angle
        return np.column_stack([az, p["cloud_el"], p["cloud_size"]])

    def birds_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Bird positions (n, 3) [m] (flocks on curving paths) and wing angles (n,) [rad]."""
        p = self._p
        heading = p["flock_heading"] + p["flock_turn"] * t
        # the integral of a constant turn rate: an arc (a straight line where the turn is ~0)
        turn = np.where(np.abs(p["flock_turn"]) > 1e-9, p["flock_turn"], 1e-9)
        dx = p["flock_speed"] / turn * (np.sin(heading) - np.sin(p["flock_heading"]))
        dy = -p["flock_speed"] / turn * (np.cos(heading) - np.cos(p["flock_heading"]))
        centres = p["flock_centre"] + np.column_stack([dx, dy, np.zeros(self.flocks)])
        positions = centres[:, None, :] + p["bird_offset"]
        wings = 0.6 * np.sin(2 * math.pi * p["bird_flap"] * t + p["bird_phase"])
        return positions.reshape(-1, 3), wings.ravel()

    def trees_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tree bases (n, 2) [m], heights (n,) [m], crown sway (n,) [m] in the wind."""
        p = self._p
        sway = 0.02 * self.wind * p["tree_height"] * np.sin(1.3 * t + p["tree_phase"])
        return p["tree_xy"], p["tree_height"], sway

    def gain_at(self, t: float) -> float:
        """Exposure gain (auto-exposure hunting, sun behind clouds): 0.8-1.15."""
        a, b = self._p["gain_phase"]
        return 1.0 + 0.1 * math.sin(0.05 * t + a) + 0.05 * math.sin(0.31 * t + b)
