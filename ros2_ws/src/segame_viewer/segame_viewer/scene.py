"""The viewer's core (no ROS): the site, the plan, live pans, sightings, tracks and truth as Foxglove
scene entities (foxglove.messages.SceneEntity), in the site's map frame, SI units, CCW angles (REP 103).

The geometry lives in plain functions returning numbers (wedge_outline, ray_end, ellipsoid_axes), so it
is checked apart from the Foxglove types; the *_entity functions only wrap it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from foxglove.messages import (
    Color,
    Duration,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector3,
)

ARC_SEGMENTS = 16  # segments of a wedge's arc
ELLIPSOID_SIGMAS = 2.0  # a track's ellipsoid spans this many 1-sigma along each principal axis

BUILDING = Color(r=0.55, g=0.6, b=0.7, a=1.0)
MAP_EDGE = Color(r=0.9, g=0.9, b=0.9, a=1.0)
MOUNT = Color(r=1.0, g=0.8, b=0.1, a=1.0)
SWEEP = Color(r=1.0, g=0.8, b=0.1, a=0.5)
WEDGE = Color(r=0.2, g=0.8, b=1.0, a=0.9)
PATH = Color(r=1.0, g=0.3, b=0.3, a=1.0)
SIGHTING = Color(r=0.2, g=1.0, b=0.3, a=1.0)
TRACK = Color(r=0.9, g=0.3, b=1.0, a=0.5)
TRUTH = Color(r=1.0, g=1.0, b=1.0, a=1.0)


@dataclass(frozen=True)
class Building:
    id: str
    vertices: tuple[tuple[float, float], ...]
    height: float  # [m]


@dataclass(frozen=True)
class SiteView:
    frame_id: str
    bounds: tuple[float, float, float, float]  # x_min, x_max, y_min, y_max [m]
    buildings: tuple[Building, ...]


@dataclass(frozen=True)
class MountView:
    id: str
    position: tuple[float, float, float]  # [m]
    directional: bool
    fov: float  # full field of view [rad]
    range: float  # [m]
    psi0: float  # sweep centre [rad]
    half_sweep: float  # [rad]


@dataclass(frozen=True)
class RayView:
    camera_id: str
    origin: tuple[float, float, float]  # [m]
    bearing: float  # [rad] CCW from +x
    elevation: float  # [rad]


@dataclass(frozen=True)
class TrackView:
    track_id: int
    fused: bool
    position: tuple[float, float, float]  # [m]
    position_covariance: tuple[tuple[float, float, float], ...] = field(default=((0.0,) * 3,) * 3)  # [m^2]
    ray: RayView | None = None  # a one-camera track: its last ray


def stamp(seconds: float) -> Timestamp:
    sec = math.floor(seconds)
    return Timestamp(sec=int(sec), nsec=min(int(round((seconds - sec) * 1e9)), 999_999_999))


def point(p: Sequence[float]) -> Point3:
    return Point3(x=float(p[0]), y=float(p[1]), z=float(p[2]) if len(p) > 2 else 0.0)


def pose(p: Sequence[float], q: Sequence[float] = (0.0, 0.0, 0.0, 1.0)) -> Pose:
    return Pose(position=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))


def wedge_outline(x: float, y: float, z: float, pan: float, fov: float, reach: float,
                  segments: int = ARC_SEGMENTS) -> list[tuple[float, float, float]]:
    """Closed outline of a field of view: apex, arc from pan - fov/2 to pan + fov/2 at `reach`, apex."""
    angles = [pan - fov / 2 + fov * i / segments for i in range(segments + 1)]
    arc = [(x + reach * math.cos(a), y + reach * math.sin(a), z) for a in angles]
    return [(x, y, z), *arc, (x, y, z)]


def ray_end(origin: Sequence[float], bearing: float, elevation: float, length: float) -> tuple[float, float, float]:
    """Point `length` along the ray of a bearing (CCW from +x) and an elevation above the horizontal."""
    horizontal = length * math.cos(elevation)
    return (origin[0] + horizontal * math.cos(bearing), origin[1] + horizontal * math.sin(bearing),
            origin[2] + length * math.sin(elevation))


def ellipsoid_axes(covariance: Sequence[Sequence[float]], sigmas: float = ELLIPSOID_SIGMAS
                   ) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """Diameters along the principal axes and the orientation (x, y, z, w) of the ellipsoid of a 3x3
    position covariance: `sigmas` 1-sigma each side of the centre along each eigenvector."""
    values, vectors = np.linalg.eigh(np.asarray(covariance, dtype=float))
    if np.linalg.det(vectors) < 0:  # a rotation, not a reflection
        vectors[:, 2] = -vectors[:, 2]
    diameters = tuple(float(2.0 * sigmas * math.sqrt(max(v, 0.0))) for v in values)
    return diameters, quaternion_from_matrix(vectors)


def quaternion_from_matrix(r: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4)
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = (s / 4, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s)
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = ((r[0, 1] + r[1, 0]) / s, s / 4, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = ((r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4, (r[1, 0] - r[0, 1]) / s)
    return tuple(float(c) for c in q)


def _strip(points: Sequence[Sequence[float]], color: Color, thickness: float = 0.2) -> LinePrimitive:
    return LinePrimitive(type=LinePrimitiveLineType.LineStrip, thickness=thickness, color=color,
                         points=[point(p) for p in points])


def _segments(points: Sequence[Sequence[float]], color: Color, thickness: float = 0.2) -> LinePrimitive:
    return LinePrimitive(type=LinePrimitiveLineType.LineList, thickness=thickness, color=color,
                         points=[point(p) for p in points])


def _entity(entity_id: str, frame_id: str, t: float, **primitives) -> SceneEntity:
    return SceneEntity(timestamp=stamp(t), frame_id=frame_id, id=entity_id, **primitives)


def _label(text: str, at: Sequence[float], color: Color) -> TextPrimitive:
    return TextPrimitive(pose=pose(at), billboard=True, font_size=14.0, scale_invariant=True,
                         color=color, text=text)


def site_entities(site: SiteView, t: float) -> list[SceneEntity]:
    """Each building as its footprint and roof outlines joined by its vertical edges; the map edge."""
    x0, x1, y0, y1 = site.bounds
    edge = _entity("map_edge", site.frame_id, t, lines=[
        _strip([(x0, y0, 0), (x1, y0, 0), (x1, y1, 0), (x0, y1, 0), (x0, y0, 0)], MAP_EDGE)])
    entities = [edge]
    for b in site.buildings:
        ring = [*b.vertices, b.vertices[0]]
        verticals = [p for v in b.vertices for p in ((v[0], v[1], 0.0), (v[0], v[1], b.height))]
        entities.append(_entity(f"building/{b.id}", site.frame_id, t, lines=[
            _strip([(x, y, 0.0) for x, y in ring], BUILDING), _strip([(x, y, b.height) for x, y in ring], BUILDING),
            _segments(verticals, BUILDING)], texts=[_label(b.id, (*b.vertices[0], b.height), BUILDING)]))
    return entities


def mount_entities(mounts: Sequence[MountView], frame_id: str, t: float) -> list[SceneEntity]:
    """Each mount as a sphere with its id; a directional one's sweep limits (the FOV's outer edges at
    psi0 -+ half_sweep), an omni one's range circle."""
    entities = []
    for m in mounts:
        x, y, z = m.position
        if m.directional:
            lo, hi = m.psi0 - abs(m.half_sweep) - m.fov / 2, m.psi0 + abs(m.half_sweep) + m.fov / 2
            limits = [_segments([(x, y, z), ray_end(m.position, lo, 0.0, m.range),
                                 (x, y, z), ray_end(m.position, hi, 0.0, m.range)], SWEEP, 0.1)]
        else:
            limits = [_strip(wedge_outline(x, y, z, 0.0, 2 * math.pi, m.range, 4 * ARC_SEGMENTS)[1:-1], SWEEP, 0.1)]
        entities.append(_entity(f"mount/{m.id}", frame_id, t, lines=limits, texts=[_label(m.id, (x, y, z + 1), MOUNT)],
                                spheres=[SpherePrimitive(pose=pose(m.position),
                                                         size=Vector3(x=1.0, y=1.0, z=1.0), color=MOUNT)]))
    return entities


def wedge_entity(mount: MountView, pan: float, frame_id: str, t: float) -> SceneEntity:
    """The field of view of a directional camera at its live pan."""
    x, y, z = mount.position
    return _entity(f"wedge/{mount.id}", frame_id, t, lines=[_strip(wedge_outline(x, y, z, pan, mount.fov, mount.range),
                                                                   WEDGE, 0.15)])


def path_entity(waypoints: Sequence[Sequence[float]], frame_id: str, t: float) -> SceneEntity:
    """The predicted attacker path z_0 .. z_N."""
    return _entity("attacker_path", frame_id, t, lines=[_strip(waypoints, PATH, 0.3)])


def sighting_entity(ray: RayView, length: float, frame_id: str, t: float, lifetime: float) -> SceneEntity:
    """One sighting as a ray from its camera's mount, shown for `lifetime` [s]."""
    whole = math.floor(lifetime)
    return SceneEntity(timestamp=stamp(t), frame_id=frame_id, id=f"sighting/{ray.camera_id}",
                       lifetime=Duration(sec=int(whole), nsec=int((lifetime - whole) * 1e9)),
                       lines=[_strip([ray.origin, ray_end(ray.origin, ray.bearing, ray.elevation, length)],
                                     SIGHTING, 0.1)])


def track_entities(tracks: Sequence[TrackView], ray_length: float, frame_id: str, t: float) -> list[SceneEntity]:
    """A 3-D track as its ellipsoid (ELLIPSOID_SIGMAS) with its id; a one-camera track as its ray."""
    entities = []
    for track in tracks:
        if track.fused:
            size, q = ellipsoid_axes(track.position_covariance)
            sphere = SpherePrimitive(pose=pose(track.position, q),
                                     size=Vector3(x=size[0], y=size[1], z=size[2]), color=TRACK)
            entities.append(_entity(f"track/{track.track_id}", frame_id, t, spheres=[sphere],
                                    texts=[_label(f"track {track.track_id}", track.position, TRACK)]))
        elif track.ray is not None:
            r = track.ray
            entities.append(_entity(f"track/{track.track_id}", frame_id, t, lines=[
                _strip([r.origin, ray_end(r.origin, r.bearing, r.elevation, ray_length)], TRACK, 0.3)]))
    return entities


def truth_entity(position: Sequence[float], frame_id: str, t: float) -> SceneEntity:
    """Where the drone truly is (simulation or vehicle telemetry)."""
    return _entity("truth", frame_id, t, spheres=[SpherePrimitive(pose=pose(position),
                                                                  size=Vector3(x=0.8, y=0.8, z=0.8), color=TRUTH)],
                   texts=[_label("drone", (position[0], position[1], position[2] + 1.0), TRUTH)])
