"""A mount lies on its building's boundary: the solver's contract, and how it keeps it.

The defender's NLPs place sensors on the smoothed boundary R(x) = 0 (paper eq. 21), which lies
inside the polygon near its corners, by up to eps ln 2 at a right angle (0.35 m at eps = 0.5 m).
A camera mounted there would sit inside its own building. So every defender response ends on the
polygon itself: each mount is moved to the nearest point of its building's edges (exactly, to
rounding), and a mount the move shifted is then re-optimised along the exact boundary, where J is
smooth on each edge and has kinks at the vertices (`polish_on_boundary`). Its first-order test is
`boundary_stationarity`: the derivative along the edge, or at a vertex the ascent along either edge
leaving it. Every mount returned is checked against BOUNDARY_TOLERANCE (`check_on_boundary`).
"""

from __future__ import annotations

import numpy as np

from .model import SensorConstants, hazard_per_sensor, mounts_of
from .mounting import BOUNDARY_TOLERANCE, free_direction
from .site import Building, Site

VERTEX_TOLERANCE = 1e-9  # a mount this close to a vertex (in arc length) is at the vertex [m]
POLISH_SHIFT = 1e-5  # a mount the snap moved further than this is re-optimised along the polygon [m]
ROOT_STEPS = 8  # regula falsi steps for a slope's zero along an edge [-]


class MountOffBoundary(ValueError):
    """A mount farther from its building's boundary than BOUNDARY_TOLERANCE: the solver broke its contract."""


def snap_to_boundary(site: Site, positions: np.ndarray) -> np.ndarray:
    """Each mount moved to the nearest point of its building's edges (M, 2) [m]."""
    out = np.array(positions, dtype=float)
    for j, s in enumerate(site.sensors):
        out[j] = site.building(s.building).nearest_on_boundary(out[j])[0]
    return out


def boundary_gaps(site: Site, positions: np.ndarray) -> np.ndarray:
    """Distance of each mount to its building's edges (M,) [m]."""
    positions = mounts_of(positions)  # a placement may carry schedules in its further columns
    return np.array([float(site.building(s.building).boundary_distance(positions[j]))
                     for j, s in enumerate(site.sensors)])


def check_on_boundary(site: Site, positions: np.ndarray, what: str) -> None:
    """Raise MountOffBoundary naming the first mount of `what` farther than BOUNDARY_TOLERANCE from its edges."""
    gaps = boundary_gaps(site, positions)
    bad = np.flatnonzero(~(gaps <= BOUNDARY_TOLERANCE))
    if len(bad):
        j = int(bad[0])
        raise MountOffBoundary(f"{what}: sensor {site.sensors[j].id!r} is {gaps[j]:.3g} m off the boundary of "
                               f"building {site.sensors[j].building!r} (contract: {BOUNDARY_TOLERANCE:g} m)")


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def vertex_at(building: Building, arc: float) -> int | None:
    """The index of the vertex at arc length `arc` (within VERTEX_TOLERANCE), or None on an edge's inside."""
    starts = building.arc_starts
    k = int(np.argmin(np.abs(starts - arc)))
    if abs(starts[k] - arc) > VERTEX_TOLERANCE:
        return None
    return k % len(building.vertices)


def boundary_stationarity(site: Site, positions: np.ndarray, grad: np.ndarray) -> np.ndarray:
    """First-order residual of each mount maximising J along its polygon's boundary (M,) [1/m], from grad J (M, 2).

    The directions a mount can move in: along its edge both ways, or at a vertex, where the boundary turns,
    along either edge leaving it; less those the site's mounting rules block (mounting.free_direction: a
    fixed sensor, a mountable segment's end, another sensor's separation). A maximum needs J not to rise along
    any of them: the residual is the norm of the positive parts of grad . direction (on an edge's inside with
    both ways free, |grad . edge direction|).
    """
    out = np.zeros(len(site.sensors))
    for j, s in enumerate(site.sensors):
        b = site.building(s.building)
        _, edge, arc = b.nearest_on_boundary(positions[j])
        v = b.vertices
        k = vertex_at(b, float(arc))
        if k is None:
            along = _unit(v[(int(edge) + 1) % len(v)] - v[int(edge)])
            directions = (along, -along)
        else:
            directions = (_unit(v[(k + 1) % len(v)] - v[k]), _unit(v[k - 1] - v[k]))
        rises = [max(float(grad[j] @ d), 0.0) for d in directions if free_direction(site, positions, j, d)]
        out[j] = float(np.hypot(*rises)) if len(rises) == 2 else (rises[0] if rises else 0.0)
    return out


def _ascent_root(slope, low: np.ndarray, high: np.ndarray, at_low: np.ndarray, at_high: np.ndarray) -> np.ndarray:
    """Where slope(arcs) crosses from + at `low` to - at `high`, per sensor (Illinois regula falsi); the result
    is only a candidate, its J is compared with the ends'."""
    a, b, fa, fb = low.copy(), high.copy(), at_low.copy(), at_high.copy()
    for _ in range(ROOT_STEPS):
        gap = fb - fa
        c = np.where(gap != 0.0, (a * fb - b * fa) / np.where(gap != 0.0, gap, 1.0), 0.5 * (a + b))
        fc = slope(c)
        flip = fc * fb < 0.0
        a, fa = np.where(flip, b, a), np.where(flip, fb, 0.5 * fa)
        b, fb = c, fc
    return b


def polish_on_boundary(site: Site, snapped: np.ndarray, shifted: np.ndarray, gradient, hazards) -> np.ndarray:
    """Mounts whose snap moved them more than POLISH_SHIFT, re-optimised along the exact boundary near the
    nearest vertex (the rounded corner of R = 0 they came from) (M, 2) [m].

    J separates over sensors, so each is a 1-D search over the two edges meeting at that vertex; on each
    side J is smooth, and its maximum is an end or where its slope along the edge (from `gradient`,
    positions (M, 2) -> grad J (M, 2)) falls through zero, found by regula falsi for all sensors at once
    (each sensor at its own trial point in one gradient call). Of those candidates and the snapped mount,
    each sensor keeps the one of highest J (`hazards`: positions -> J of each sensor (M,)), the vertex itself
    included exactly.
    """
    out = np.array(snapped, dtype=float)
    movers = np.flatnonzero(shifted > POLISH_SHIFT)
    if not len(movers):
        return out
    eps = site.model.boundary_epsilon
    buildings = [site.building(site.sensors[j].building) for j in movers]
    corners, sides = [], []  # per mover: the vertex's arc length; per side: (low, high, edge direction)
    for j, b in zip(movers, buildings, strict=True):
        arc = float(b.nearest_on_boundary(out[j])[2])
        starts, v = b.arc_starts, b.vertices
        k = int(np.argmin(np.abs(starts - arc)))
        corner, n = float(starts[k]), len(v)
        width = max(2.0 * abs(arc - corner), 3.0 * eps)
        before, after = np.diff(starts)[(k - 1) % n], np.diff(starts)[k % n]
        corners.append(corner)
        sides.append(((corner - min(width, before), corner, _unit(v[k % n] - v[(k - 1) % n])),
                      (corner, corner + min(width, after), _unit(v[(k + 1) % n] - v[k % n]))))

    by_building: dict[str, tuple[Building, list[int]]] = {}  # the movers of each building, placed in one call
    for i, b in enumerate(buildings):
        by_building.setdefault(b.id, (b, []))[1].append(i)
    groups = [(b, np.array(at)) for b, at in by_building.values()]

    def place(arcs: np.ndarray) -> np.ndarray:
        p = out.copy()
        for b, at in groups:
            p[movers[at]] = b.point_at(arcs[at])
        return p

    candidates = [out.copy(), place(np.array(corners))]
    for side in (0, 1):
        low = np.array([s[side][0] for s in sides])
        high = np.array([s[side][1] for s in sides])
        direction = np.array([s[side][2] for s in sides])

        def slope(arcs: np.ndarray, direction: np.ndarray = direction) -> np.ndarray:
            return np.sum(np.asarray(gradient(place(arcs)))[movers] * direction, axis=1)

        at_low, at_high = slope(low), slope(high)
        inside = (at_low > 0.0) & (at_high < 0.0)
        candidates.append(place(low if side == 0 else high))
        if inside.any():
            root = _ascent_root(slope, low, high, at_low, at_high)
            candidates.append(place(np.where(inside, root, low if side == 0 else high)))
    values = np.array([hazards(c) for c in candidates])  # (candidates, M)
    best = np.argmax(values[:, movers], axis=0)
    for i, j in enumerate(movers):
        out[j] = candidates[int(best[i])][j]
    return out


def on_boundary(site: Site, path: np.ndarray, positions: np.ndarray, consts: SensorConstants, gradient) -> np.ndarray:
    """A defender response's mounts on the exact boundary: snapped, then polished where the snap moved them;
    `gradient`: positions (M, 2) -> grad J (M, 2) against `path`."""
    snapped = snap_to_boundary(site, positions)
    shifted = np.linalg.norm(snapped - np.asarray(positions, dtype=float), axis=1)
    return polish_on_boundary(site, snapped, shifted, gradient,
                              lambda p: hazard_per_sensor(path, p, site, consts).sum(axis=1))
