"""What the red team needs from the site file: the map box (the geofence), a0's start, goal and horizon, the
optional geodetic origin, and the file's hash (the plan names its site by it). One schema: segame_common's."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from segame_common.bounded_load import load_yaml, read_bounded
from segame_common.site_schema import SiteFile
from segame_common.validation import validate

from .frames import GeodeticFrame

MAX_SITE_BYTES = 1024 * 1024


@dataclass(frozen=True)
class RedteamSite:
    box: tuple[float, float, float, float]  # x_min, x_max, y_min, y_max [m]
    start: tuple[float, float]
    goal: tuple[float, float]
    horizon: float  # [s]
    launch_offset: float  # [s] z_0 after the sweep epoch
    geodetic: GeodeticFrame | None
    site_hash: str
    frame_id: str


def load_redteam_site(path: str | Path) -> RedteamSite:
    raw = read_bounded(path, "site", MAX_SITE_BYTES)
    spec: SiteFile = validate(SiteFile, load_yaml(raw, "site", MAX_SITE_BYTES))
    g = spec.geodetic_origin
    geodetic = GeodeticFrame(g.latitude_deg, g.longitude_deg, g.height_m) if g is not None else None
    a, m = spec.attacker, spec.map
    start, goal = a.pairs()[0]  # the first mission: the red team flies one
    return RedteamSite((m.x_min, m.x_max, m.y_min, m.y_max), tuple(map(float, start)), tuple(map(float, goal)),
                       float(a.horizon), float(a.launch_offset), geodetic, hashlib.sha256(raw).hexdigest(),
                       spec.frame_id)
