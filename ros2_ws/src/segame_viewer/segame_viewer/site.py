"""The site file as the viewer draws it (no ROS): buildings and the map edge, read through the one site
schema (segame_common.site_schema) with a size cap; errors are one line naming the field."""

from __future__ import annotations

from pathlib import Path

from segame_common.bounded_load import load_yaml, read_bounded
from segame_common.site_schema import SiteFile
from segame_common.validation import validate

from .scene import Building, SiteView

MAX_SITE_BYTES = 1024 * 1024


def load_site_view(path: str | Path) -> SiteView:
    spec: SiteFile = validate(SiteFile, load_yaml(read_bounded(path, "site", MAX_SITE_BYTES), "site", MAX_SITE_BYTES))
    box = spec.map
    buildings = tuple(Building(b.id, tuple((float(x), float(y)) for x, y in b.vertices), float(b.height))
                      for b in spec.buildings)
    return SiteView(spec.frame_id, (box.x_min, box.x_max, box.y_min, box.y_max), buildings)
