"""Mounting rules (docs/site-format.md, `mounting` and the per-building `mountable` and per-sensor `fixed` keys).

The game's defender moves each sensor anywhere on its building's boundary; a crew cannot. The rules:
- mounts only on a building's mountable segments (default: all its edges);
- any two sensors at least `min_separation` apart (the larger of their types' separations; default 1 m);
- a fixed sensor (already installed) stays at its given position;
- at most `max_per_building` sensors of a type on one building (checked when the site loads).

`enforce` turns any placement into one that keeps the rules: fixed sensors first, then each other sensor, in
the site's order, at the point nearest its proposed mount among the mountable points far enough from the
sensors placed before it. That point is exact: on a union of segments minus open discs, the nearest point to
a target is its projection onto a segment, or an end of what is left of a segment (a segment's end or a
circle's crossing), so those are the only candidates. The best responses call it on what they propose once
it is on the polygon (mounts.py); a mountable segment is part of an edge, so the result keeps the solver's
boundary contract. A rule that holds a mount back blocks that direction in its stationarity test
(`free_direction`, used by mounts.boundary_stationarity).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from segame_common.site_schema import MountingSpec

if TYPE_CHECKING:  # site.py imports this module while it builds a Site
    from segame_common.site_schema import SiteFile

    from .site import Building, Sensor, Site

# [m]: no crew puts two sensors on one bracket (the field's default: an instance would build the schema)
DEFAULT_MIN_SEPARATION = MountingSpec.model_fields["min_separation"].default
ON_EDGE_TOLERANCE = 1e-3  # [m]: a mountable segment's ends must lie this close to one edge of their building
SEPARATION_SLACK = 1e-7  # [m]: candidates on a separation circle sit this far outside it, against round-off
BOUNDARY_TOLERANCE = 1e-6  # [m]: the solver's contract, a returned mount is at most this far from its edges
FREE_STEP = 1e-4  # [m]: the trial step that tells whether a rule blocks a mount's move (free_direction)


@dataclass(frozen=True)
class MountingRules:
    segments: dict[str, np.ndarray]  # building id -> (S, 2, 2) mountable segments [m]
    separation: np.ndarray  # (M, M) least distance between sensors j and k [m]
    fixed: dict[int, np.ndarray]  # sensor index -> its installed position (2,) [m]


class MountingError(ValueError):
    """The rules leave a sensor no mount: too many sensors for too little mountable wall."""


def building_edges(building: Building) -> np.ndarray:
    v = building.vertices
    return np.stack([v, np.roll(v, -1, axis=0)], axis=1)


def default_rules(site: Site) -> MountingRules:
    """All edges mountable, DEFAULT_MIN_SEPARATION between sensors, nothing fixed."""
    m = len(site.sensors)
    separation = np.full((m, m), DEFAULT_MIN_SEPARATION)
    np.fill_diagonal(separation, 0.0)
    return MountingRules({b.id: building_edges(b) for b in site.buildings}, separation, {})


def site_rules(site: Site) -> MountingRules:
    rules = getattr(site, "mounting", None)
    return rules if rules is not None else default_rules(site)


def _segment_candidates(target: np.ndarray, segments: np.ndarray, placed: list[tuple[np.ndarray, float]]):
    """The projections of target on the segments, their ends, and their crossings with each placed disc."""
    a, e = segments[:, 0], segments[:, 1] - segments[:, 0]
    length2 = np.maximum(np.sum(e * e, axis=1), 1e-18)
    ts = [np.clip(np.sum((target - a) * e, axis=1) / length2, 0.0, 1.0), np.zeros(len(a)), np.ones(len(a))]
    for q, r in placed:
        # |a + t e - q| = r + slack: t^2 |e|^2 + 2 t e.(a - q) + |a - q|^2 - r^2 = 0
        d = a - q
        b = np.sum(e * d, axis=1)
        c = np.sum(d * d, axis=1) - (r + SEPARATION_SLACK) ** 2
        disc = b * b - length2 * c
        root = np.sqrt(np.maximum(disc, 0.0))
        for t in ((-b - root) / length2, (-b + root) / length2):
            ts.append(np.where((disc >= 0.0) & (t >= 0.0) & (t <= 1.0), t, np.nan))
    t = np.concatenate(ts)
    keep = np.isfinite(t)
    seg = np.tile(np.arange(len(a)), len(ts))[keep]
    return a[seg] + t[keep, None] * e[seg]


def enforce(site: Site, positions: np.ndarray) -> np.ndarray:
    """The placement (M, 2) nearest `positions`, sensor by sensor, that keeps the site's mounting rules [m]."""
    rules = site_rules(site)
    out = np.array(positions, dtype=float, copy=True)
    order = sorted(range(len(site.sensors)), key=lambda j: (j not in rules.fixed, j))
    done: list[int] = []
    for j in order:
        if j in rules.fixed:
            out[j] = rules.fixed[j]
            done.append(j)
            continue
        placed = [(out[k], float(rules.separation[j, k])) for k in done if rules.separation[j, k] > 0.0]
        done.append(j)
        segments = rules.segments[site.sensors[j].building]
        if (distance_to_segments(out[j], segments) <= BOUNDARY_TOLERANCE
                and all(np.linalg.norm(out[j] - q) >= r for q, r in placed)):
            continue  # keeps the rules already
        cand = _segment_candidates(out[j], segments, placed)
        if placed:
            gaps = np.stack([np.linalg.norm(cand - q, axis=1) - r for q, r in placed], axis=1)
            cand = cand[np.all(gaps >= 0.0, axis=1)]
        if len(cand) == 0:
            raise MountingError(f"sensors[{j}] ({site.sensors[j].id!r}): no mountable point on building "
                                f"{site.sensors[j].building!r} is far enough from the sensors mounted before it")
        out[j] = cand[int(np.argmin(np.linalg.norm(cand - out[j], axis=1)))]
    return out


def free_direction(site: Site, positions: np.ndarray, j: int, direction: np.ndarray) -> bool:
    """Whether mount j may move a little along the unit `direction` and keep the rules: not fixed, still on a
    mountable segment, and not moving closer to another mount than their separation (a step of FREE_STEP)."""
    rules = site_rules(site)
    if j in rules.fixed:
        return False
    moved = positions[j] + FREE_STEP * np.asarray(direction, dtype=float)
    if distance_to_segments(moved, rules.segments[site.sensors[j].building]) > BOUNDARY_TOLERANCE:
        return False
    others = np.delete(positions, j, axis=0)
    before = np.linalg.norm(others - positions[j], axis=1)
    after = np.linalg.norm(others - moved, axis=1)
    closer_than_allowed = (after < np.delete(rules.separation[j], j) - BOUNDARY_TOLERANCE) & (after < before)
    return not bool(np.any(closer_than_allowed))


def violations(site: Site, positions: np.ndarray, tolerance: float = 1e-6) -> list[str]:
    """Every rule the placement breaks, one line each (empty: it keeps them all)."""
    rules = site_rules(site)
    found = []
    for j, s in enumerate(site.sensors):
        if j in rules.fixed and np.linalg.norm(positions[j] - rules.fixed[j]) > tolerance:
            found.append(f"{s.id}: fixed at {rules.fixed[j].tolist()}, placed at {positions[j].tolist()}")
        off = distance_to_segments(positions[j], rules.segments[s.building])
        if j not in rules.fixed and off > BOUNDARY_TOLERANCE + tolerance:
            found.append(f"{s.id}: {positions[j].tolist()} is on no mountable segment of {s.building}")
        for k in range(j + 1, len(site.sensors)):
            gap = float(np.linalg.norm(positions[j] - positions[k]))
            if gap < rules.separation[j, k] - tolerance:
                found.append(f"{s.id}-{site.sensors[k].id}: {gap:.3f} m apart, need {rules.separation[j, k]:g} m")
    return found


def distance_to_segments(point: np.ndarray, segments: np.ndarray) -> float:
    a, e = segments[:, 0], segments[:, 1] - segments[:, 0]
    t = np.clip(np.sum((point - a) * e, axis=1) / np.maximum(np.sum(e * e, axis=1), 1e-18), 0.0, 1.0)
    return float(np.min(np.linalg.norm(a + t[:, None] * e - point, axis=1)))


# ---------------------------------------------------------------- from the site file

def _segments(spec_building, building: Building, where: str, error) -> np.ndarray:
    edges = building_edges(building)
    if spec_building.mountable is None:
        return edges
    out = []
    for k, (p, q) in enumerate(spec_building.mountable):
        seg = np.array([p, q], dtype=float)
        if np.linalg.norm(seg[1] - seg[0]) <= 0.0:
            raise error(f"{where}.mountable[{k}]", "has zero length; give two different points of one edge")
        on_edge = [distance_to_segments(seg[0], edges[i:i + 1]) <= ON_EDGE_TOLERANCE
                   and distance_to_segments(seg[1], edges[i:i + 1]) <= ON_EDGE_TOLERANCE for i in range(len(edges))]
        if not any(on_edge):
            raise error(f"{where}.mountable[{k}]", f"{seg.tolist()} does not lie on one edge of building "
                        f"{building.id!r} (both ends within {ON_EDGE_TOLERANCE:g} m of the same edge)")
        out.append(seg)
    if not out:
        raise error(f"{where}.mountable", "is empty; leave it out to make every edge mountable")
    return np.array(out)


def _type_value(spec: SiteFile, kind: str, key: str):
    per_type = getattr(spec.mounting.per_type, kind)
    value = getattr(per_type, key)
    return value if value is not None or key != "min_separation" else spec.mounting.min_separation


def parse_mounting(spec: SiteFile, buildings: list[Building], sensors: list[Sensor], error) -> MountingRules:
    """The validated site file's rules; `error(field, problem)` is raised naming the field."""
    by_id = {b.id: b for b in buildings}
    segments = {raw.id: _segments(raw, by_id[raw.id], f"buildings[{i}]", error) for i, raw in enumerate(spec.buildings)}
    own = np.array([_type_value(spec, s.kind, "min_separation") for s in sensors], dtype=float)
    separation = np.maximum(own[:, None], own[None, :])
    np.fill_diagonal(separation, 0.0)
    fixed = {}
    for j, raw in enumerate(spec.sensors):
        if raw.fixed and raw.position is None:
            raise error(f"sensors[{j}].fixed", "a fixed sensor needs its installed `position`")
        if raw.fixed:
            fixed[j] = np.array(raw.position, dtype=float)
    counts: dict[tuple[str, str], int] = {}
    for j, s in enumerate(sensors):
        counts[s.building, s.kind] = counts.get((s.building, s.kind), 0) + 1
        limit = _type_value(spec, s.kind, "max_per_building")
        if limit is not None and counts[s.building, s.kind] > limit:
            raise error(f"sensors[{j}].building", f"more than mounting.per_type.{s.kind}.max_per_building = "
                        f"{limit} {s.kind} sensors on building {s.building!r}")
    for j in fixed:
        for k in fixed:
            if j < k and np.linalg.norm(fixed[j] - fixed[k]) < separation[j, k]:
                raise error(f"sensors[{k}].position", f"fixed sensors {sensors[j].id!r} and {sensors[k].id!r} are "
                            f"{np.linalg.norm(fixed[j] - fixed[k]):.3f} m apart, less than {separation[j, k]:g} m")
    return MountingRules(segments, separation, fixed)


def check_room(site: Site, error) -> None:
    """Refuse rules that leave no mount for some sensor (tried from every sensor's first mountable point)."""
    rules = site_rules(site)
    start = np.array([rules.segments[s.building][0, 0] for s in site.sensors])
    try:
        enforce(site, start)
    except MountingError as exc:
        raise error("mounting", f"{exc}; lower min_separation or allow more segments") from None

