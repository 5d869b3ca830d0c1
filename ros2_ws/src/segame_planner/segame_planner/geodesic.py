"""Exact clearance geometry: segment-to-building distance and the shortest way around the buildings.

    dist(segment ab, P) = 0 if ab meets the convex polygon P, else
                          min(dist(a, P), dist(b, P), min_v dist(v, ab))   (v the vertices of P) [m]

The second line holds because two disjoint convex sets are closest at a vertex of one of them.
The shortest path from start to goal that keeps `clearance` from every building runs through the
start, the goal and vertices of the buildings grown by the clearance (a visibility graph). Each corner
grows into a polyline circumscribed about its clearance arc in pieces of at most 30 deg, so the way
keeps at least `clearance` from every wall and is no longer than the shortest way around corners
rounded to clearance / cos(15 deg). A* on that graph, with visibility tested as the graph is
explored, gives its length.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass

import numpy as np

CORNER_PIECE = math.radians(30.0)  # widest turn one grown-corner vertex covers [rad]
GROWTH_MARGIN = 1e-6  # grown corners sit this much beyond the clearance, so touching is not entering [m]


def segment_distances(a: np.ndarray, b: np.ndarray, vertices: np.ndarray, normals: np.ndarray,
                      offsets: np.ndarray) -> np.ndarray:
    """Distance [m] of segments a_i b_i (arrays (K, 2)) to one convex polygon (0 where they meet it).

    All segments against all V faces at once: arrays (K, V)."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    t0, t1, beyond = clip_segments(a, b, normals, offsets)
    meets = ~beyond & (t0 <= t1)
    edge_start, edge_end = vertices, np.roll(vertices, -1, axis=0)
    best = np.minimum(_point_to_segments(a[:, None], edge_start[None], edge_end[None]).min(axis=1),
                      _point_to_segments(b[:, None], edge_start[None], edge_end[None]).min(axis=1))
    best = np.minimum(best, _point_to_segments(vertices[None], a[:, None], b[:, None]).min(axis=1))
    return np.where(meets, 0.0, best)


def clip_segments(a: np.ndarray, b: np.ndarray, normals: np.ndarray, offsets: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cyrus-Beck clipping of segments a_i + t (b_i - a_i), t in [0, 1] (arrays (K, 2)), against the
    half-spaces normals x <= offsets, all faces at once: the interval [t0, t1] of each segment inside (empty
    when t0 > t1), and where a segment runs parallel to a face beyond it (then none of it is inside)."""
    num = offsets[None, :] - a @ normals.T
    den = (b - a) @ normals.T
    flat = np.abs(den) < 1e-12
    t = num / np.where(flat, 1.0, den)
    t0 = np.max(np.where(~flat & (den < 0), t, 0.0), axis=1)
    t1 = np.min(np.where(~flat & (den > 0), t, 1.0), axis=1)
    return t0, t1, np.any(flat & (num < 0), axis=1)


def _point_to_segments(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance [m] of points p to segments a b, broadcast against each other (last axis: x, y)."""
    d = b - a
    s = np.clip(np.sum((p - a) * d, axis=-1) / np.maximum(np.sum(d * d, axis=-1), 1e-300), 0.0, 1.0)
    gap = a + s[..., None] * d - p
    return np.hypot(gap[..., 0], gap[..., 1])


def segments_clear(a: np.ndarray, b: np.ndarray, buildings, clearance: float) -> np.ndarray:
    """True where segment a_i b_i keeps at least `clearance` [m] from every building (exact)."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    clear = np.ones(len(a), dtype=bool)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    for building in buildings:
        blo = building.vertices.min(axis=0) - clearance
        bhi = building.vertices.max(axis=0) + clearance
        near = (clear & (hi[:, 0] >= blo[0]) & (hi[:, 1] >= blo[1]) & (lo[:, 0] <= bhi[0])
                & (lo[:, 1] <= bhi[1]))
        if np.any(near):
            d = segment_distances(a[near], b[near], building.vertices, building.A, building.b)
            clear[np.flatnonzero(near)[d < clearance]] = False
    return clear


def point_clearances(points: np.ndarray, buildings, cap: float) -> np.ndarray:
    """Distance [m] of points (K, 2) to the nearest building (0 inside one), exact below `cap` and `cap`
    elsewhere: a point outside a building's bounding box grown by cap is at least cap from it."""
    d = np.full(len(points), float(cap))
    for building in buildings:
        lo, hi = building.vertices.min(axis=0) - cap, building.vertices.max(axis=0) + cap
        near = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1))
        if len(near):
            d[near] = np.minimum(d[near], segment_distances(points[near], points[near], building.vertices,
                                                            building.A, building.b))
    return d


def grown_corners(building, clearance: float) -> np.ndarray:
    """Vertices of a polyline circumscribed about the building's clearance outline, corner by corner (K, 2)."""
    radius = clearance + GROWTH_MARGIN
    points = []
    n = len(building.vertices)
    for i in range(n):
        before, after = building.A[i - 1], building.A[i]  # normals of the edges into and out of vertex i
        start = math.atan2(before[1], before[0])
        turn = (math.atan2(after[1], after[0]) - start) % (2 * math.pi)
        pieces = max(1, math.ceil(turn / CORNER_PIECE))
        step = turn / pieces
        for j in range(pieces):
            angle = start + (j + 0.5) * step
            points.append(building.vertices[i] + radius / math.cos(step / 2) * np.array([math.cos(angle),
                                                                                       math.sin(angle)]))
    return np.array(points)


@dataclass(frozen=True)
class Geodesic:
    """The shortest path around the buildings; `points` empty when there is none or the search stopped."""

    points: np.ndarray  # (K, 2) start ... goal [m]
    length: float  # [m], inf when there is no way through
    complete: bool = True  # False: the search ran out of its time budget before it could tell

    @property
    def exists(self) -> bool:
        return math.isfinite(self.length)


def shortest_path(start: np.ndarray, goal: np.ndarray, buildings, clearance: float,
                  bounds: tuple[float, float, float, float], budget: float = math.inf) -> Geodesic:
    """A* on the visibility graph of start, goal and the grown corners inside the map; it gives up
    (complete = False) after `budget` seconds [s]: a map of hundreds of buildings can take minutes."""
    deadline = time.monotonic() + budget
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    corners = [grown_corners(b, clearance) for b in buildings]
    nodes = np.vstack([start[None], goal[None], *corners]) if corners else np.vstack([start, goal])
    x0, x1, y0, y1 = bounds
    inside = (nodes[:, 0] >= x0) & (nodes[:, 0] <= x1) & (nodes[:, 1] >= y0) & (nodes[:, 1] <= y1)
    inside[:2] = True
    cost = np.full(len(nodes), np.inf)
    parent = np.full(len(nodes), -1)
    cost[0] = 0.0
    done = np.zeros(len(nodes), dtype=bool)
    queue = [(float(np.linalg.norm(goal - start)), 0)]
    while queue:
        if time.monotonic() > deadline:
            return Geodesic(points=np.empty((0, 2)), length=math.inf, complete=False)
        _, i = heapq.heappop(queue)
        if done[i]:
            continue
        done[i] = True
        if i == 1:
            break
        others = np.flatnonzero(~done & inside)
        seen = others[segments_clear(np.repeat(nodes[i][None], len(others), 0), nodes[others], buildings,
                                     clearance)]
        through = cost[i] + np.linalg.norm(nodes[seen] - nodes[i], axis=1)
        better = through < cost[seen]
        for j, c in zip(seen[better], through[better], strict=True):
            cost[j], parent[j] = c, i
            heapq.heappush(queue, (c + float(np.linalg.norm(goal - nodes[j])), int(j)))
    if not math.isfinite(cost[1]):
        return Geodesic(points=np.empty((0, 2)), length=math.inf)
    chain = [1]
    while chain[-1] != 0:
        chain.append(int(parent[chain[-1]]))
    return Geodesic(points=nodes[chain[::-1]], length=float(cost[1]))


def timed_along(geodesic: Geodesic, steps: int, reach: float) -> np.ndarray:
    """Waypoints z_0..z_N along the geodesic, no step longer than `reach` [m] where the steps allow.

    Each corner is a waypoint (a step that cut a corner could come closer than the clearance), so
    every leg gets ceil(length / reach) steps and the spare steps go to the legs in proportion to
    their length. When the corners cannot all be waypoints, the path is sampled at even arc length.
    """
    legs = np.linalg.norm(np.diff(geodesic.points, axis=0), axis=1)
    need = np.maximum(1, np.ceil(legs / reach - 1e-9)).astype(int)
    if need.sum() > steps:
        arc = np.concatenate([[0.0], np.cumsum(legs)])
        s = np.linspace(0.0, arc[-1], steps + 1)
        return np.column_stack([np.interp(s, arc, geodesic.points[:, k]) for k in range(2)])
    spare = steps - need.sum()
    share = np.floor(spare * legs / max(legs.sum(), 1e-300)).astype(int)
    share[np.argsort(-(spare * legs / max(legs.sum(), 1e-300) - share))[:spare - share.sum()]] += 1
    counts = need + share
    pieces = [geodesic.points[i] + np.linspace(0.0, 1.0, c, endpoint=False)[:, None]
              * (geodesic.points[i + 1] - geodesic.points[i]) for i, c in enumerate(counts)]
    return np.vstack([*pieces, geodesic.points[-1][None]])
