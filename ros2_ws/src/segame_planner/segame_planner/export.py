"""Field output of a solution (docs/deployment.md): GeoJSON of the placement and a one-page deployment sheet.

`segame export SOLUTION --site SITE --out DIR` writes
- `deployment_map.geojson`: mounts, heading rays, sweep-limit rays, FOV wedges at both sweep limits and the
  predicted attacker paths, in the map frame (metres, a local CRS named after the site's frame_id);
- `deployment_wgs84.geojson`: the same features in WGS84 (RFC 7946 longitude, latitude), only when the site
  has a `geodetic_origin` (map x east, y north, z up at the origin: a local tangent plane, through pyproj);
- `deployment_sheet.pdf`: one A4 page, the map with numbered mounts and per camera the numbers a crew needs.

Everything is read from the solution file (positions, schedules, model, path); the site file adds only what
the solution does not carry (mount heights, geodetic origin) and must be the one the solution was solved on.
The heavy imports (matplotlib, pyproj) happen inside the functions that need them; the parser lives in export_cli.py.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from segame_common.bounded_load import LoadError, load_yaml, read_bounded
from segame_common.site_schema import GeodeticOrigin, SiteFile
from segame_common.validation import validate

from .model import detection_probability, hazard_per_sensor, phase_delay
from .site import MAX_SITE_BYTES, Site, SiteError, load_site, parse_model
from .solution_io import SolutionFile, read_solution, solution_arrays

EXIT_OK, EXIT_BAD_INPUT = 0, 2
WEDGE_ARC_POINTS = 16  # vertices on a FOV wedge's arc
MAP_GEOJSON, WGS84_GEOJSON, SHEET_PDF = "deployment_map.geojson", "deployment_wgs84.geojson", "deployment_sheet.pdf"


@dataclass(frozen=True)
class CameraRow:
    """One line of the deployment sheet: what a crew sets on one sensor (angles CCW from map +x, REP 103)."""

    number: int  # the label on the map, 1-based in the solution's sensor order
    id: str
    kind: str
    building: str
    x: float  # [m], map frame
    y: float  # [m]
    height: float  # mount height above ground [m]
    heading_deg: float | None  # sweep centre psi0 [deg], in [0, 360); None for omni
    bearing_deg: float | None  # the same as a compass bearing (clockwise from north) [deg]
    sweep_min_deg: float | None  # psi0 - |dpsi| [deg]
    sweep_max_deg: float | None  # psi0 + |dpsi| [deg]
    period_s: float | None  # T [s]
    phase_s: float | None  # time after the epoch at which the pan passes psi0 in its first direction [s]
    first_direction: str | None  # "CCW" (half_sweep > 0) or "CW"
    detection_probability: float  # this sensor alone against the predicted path [-]


@dataclass(frozen=True)
class Deployment:
    site: Site  # the site with the solution's model and schedules
    solution: SolutionFile
    positions: np.ndarray  # (M, 2) [m]
    path: np.ndarray  # (N+1, 2) the solution's predicted path [m]
    global_path: np.ndarray | None
    rows: tuple[CameraRow, ...]
    geodetic_origin: GeodeticOrigin | None


def _wrap_deg(angle_rad: float) -> float:
    return math.degrees(angle_rad) % 360.0


def _geodetic_origin(site_path: str | Path) -> GeodeticOrigin | None:
    """The site file's optional geodetic origin (the planner's Site does not carry it: the game is 2-D)."""
    try:
        data = load_yaml(read_bounded(site_path, "site", MAX_SITE_BYTES), "site", MAX_SITE_BYTES)
    except LoadError as exc:
        raise SiteError(exc.field, exc.problem) from None
    spec: SiteFile = validate(SiteFile, data, error=SiteError)
    return spec.geodetic_origin


def _solution_site(site: Site, doc: SolutionFile) -> Site:
    """The site as the solution played it: the solution's model and each sensor's schedule."""
    sensors = tuple(replace(s, psi0=r.psi0, half_sweep=r.half_sweep, period=r.period, phase=r.phase)
                    for s, r in zip(site.sensors, doc.sensors, strict=True))
    return replace(site, sensors=sensors, model=parse_model(doc.model, where="solution.model"))


def camera_rows(site: Site, positions: np.ndarray, path: np.ndarray) -> tuple[CameraRow, ...]:
    """The sheet's rows; P_d of each sensor alone is 1 - exp(-J_j), J_j its hazard along `path` (eq. 19)."""
    per_sensor = hazard_per_sensor(path, positions, site).sum(axis=1)
    rows = []
    for j, s in enumerate(site.sensors):
        directional = s.directional
        rows.append(CameraRow(
            number=j + 1, id=s.id, kind=s.kind, building=s.building,
            x=float(positions[j, 0]), y=float(positions[j, 1]), height=s.mount_height,
            heading_deg=_wrap_deg(s.psi0) if directional else None,
            bearing_deg=(90.0 - math.degrees(s.psi0)) % 360.0 if directional else None,
            sweep_min_deg=_wrap_deg(s.psi0 - abs(s.half_sweep)) if directional else None,
            sweep_max_deg=_wrap_deg(s.psi0 + abs(s.half_sweep)) if directional else None,
            period_s=s.period if directional else None,
            phase_s=phase_delay(s.period, s.phase) if directional else None,
            first_direction=("CCW" if s.half_sweep >= 0 else "CW") if directional else None,
            detection_probability=detection_probability(float(per_sensor[j])),
        ))
    return tuple(rows)


def load_deployment(solution_path: str | Path, site_path: str | Path) -> Deployment:
    """Read and cross-check a solution and its site; SiteError names what does not fit."""
    doc = read_solution(solution_path)
    site = load_site(site_path)
    if doc.site.hash and site.site_hash and doc.site.hash != site.site_hash:
        raise SiteError("solution.site.hash", f"{doc.site.hash[:12]}... is not the site file's "
                        f"{site.site_hash[:12]}...; export against the site the solution was solved on")
    path, positions = solution_arrays(doc, site)
    site = _solution_site(site, doc)
    global_path = np.asarray(doc.global_path, dtype=float) if doc.global_path else None
    return Deployment(site=site, solution=doc, positions=positions, path=path, global_path=global_path,
                      rows=camera_rows(site, positions, path), geodetic_origin=_geodetic_origin(site_path))


# ---------------------------------------------------------------- geometry of the features (map frame)

def wedge_ring(x: float, y: float, heading: float, fov: float, radius: float) -> list[list[float]]:
    """Closed ring (CCW) of a FOV wedge: apex, arc from heading - fov/2 to heading + fov/2, apex [m]."""
    arc = [heading - fov / 2 + fov * i / (WEDGE_ARC_POINTS - 1) for i in range(WEDGE_ARC_POINTS)]
    ring = [[x, y]] + [[x + radius * math.cos(a), y + radius * math.sin(a)] for a in arc] + [[x, y]]
    return ring


def _ray(x: float, y: float, angle: float, length: float) -> list[list[float]]:
    return [[x, y], [x + length * math.cos(angle), y + length * math.sin(angle)]]


def _feature(geometry_type: str, coordinates, **properties) -> dict:
    return {"type": "Feature", "geometry": {"type": geometry_type, "coordinates": coordinates},
            "properties": properties}


def map_features(dep: Deployment) -> list[dict]:
    """Every feature in map coordinates [m]; `role` tells a GIS layer what each one is."""
    features = []
    for row, s in zip(dep.rows, dep.site.sensors, strict=True):
        props = {k: v for k, v in row.__dict__.items() if v is not None}
        features.append(_feature("Point", [row.x, row.y], role="mount", **props))
        if not s.directional:
            continue
        features.append(_feature("LineString", _ray(row.x, row.y, s.psi0, s.range), role="heading",
                                 id=s.id, number=row.number, heading_deg=row.heading_deg))
        for limit, angle in (("min", s.psi0 - abs(s.half_sweep)), ("max", s.psi0 + abs(s.half_sweep))):
            features.append(_feature("LineString", _ray(row.x, row.y, angle, s.range), role="sweep_limit",
                                     id=s.id, number=row.number, limit=limit, angle_deg=_wrap_deg(angle)))
            features.append(_feature("Polygon", [wedge_ring(row.x, row.y, angle, s.fov, s.range)], role="fov_wedge",
                                     id=s.id, number=row.number, limit=limit, fov_deg=math.degrees(s.fov),
                                     range_m=s.range))
    result = dep.solution.result
    features.append(_feature("LineString", dep.path.tolist(), role="predicted_path", kind="solution",
                             detection_probability=result.get("detection_probability")))
    if dep.global_path is not None:
        features.append(_feature("LineString", dep.global_path.tolist(), role="predicted_path", kind="global",
                                 detection_probability=result.get("global_detection_probability")))
    return features


def _map_collection(dep: Deployment, features: list[dict]) -> dict:
    return {"type": "FeatureCollection", "name": dep.site.name,
            # RFC 7946 knows only WGS84; this member (the 2008 GeoJSON spec's) names the local frame for GIS tools
            "crs": {"type": "name", "properties": {"name": f"local:{dep.site.frame_id}", "units": "m",
                                                   "axes": "x east, y north (REP 105)"}},
            "features": features}


# ---------------------------------------------------------------- map frame -> WGS84

def map_to_wgs84(origin: GeodeticOrigin):
    """A function (x, y) [m] -> (lon, lat) [deg]: the map as the local tangent plane (ENU) at the origin,
    on the WGS84 ellipsoid at the origin's height (z = 0), through pyproj's topocentric conversion."""
    from pyproj import Transformer  # noqa: PLC0415 - heavy, only when a site is geo-referenced

    pipeline = ("+proj=pipeline "
                f"+step +inv +proj=topocentric +ellps=WGS84 +lat_0={origin.latitude_deg!r} "
                f"+lon_0={origin.longitude_deg!r} +h_0={origin.height_m!r} "
                "+step +inv +proj=cart +ellps=WGS84 +step +proj=unitconvert +xy_in=rad +xy_out=deg")
    transformer = Transformer.from_pipeline(pipeline)

    def convert(x: float, y: float) -> tuple[float, float]:
        lon, lat, _h = transformer.transform(x, y, 0.0)
        return float(lon), float(lat)

    return convert


def _convert_coordinates(coords, convert):
    if coords and isinstance(coords[0], int | float):
        return list(convert(coords[0], coords[1]))
    return [_convert_coordinates(c, convert) for c in coords]


def wgs84_features(features: list[dict], origin: GeodeticOrigin) -> list[dict]:
    convert = map_to_wgs84(origin)
    out = []
    for f in features:
        geometry = dict(f["geometry"], coordinates=_convert_coordinates(f["geometry"]["coordinates"], convert))
        out.append(dict(f, geometry=geometry))
    return out


# ---------------------------------------------------------------- the deployment sheet

def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


SHEET_HEADER = (f"{'#':>2s}  {'id':<12s} {'kind':<4s} {'x [m]':>9s} {'y [m]':>9s} {'h [m]':>5s} {'psi0':>6s} "
                f"{'brg':>6s} {'sweep min..max [deg]':>20s} {'T [s]':>7s} {'phase':>5s} P_d   "
                "(psi0, brg [deg]; phase [s])")


def sheet_line(row: CameraRow) -> str:
    """One camera's line on the sheet; docs/deployment.md gives the precision of each number."""
    sweep = ("-" if row.sweep_min_deg is None
             else f"{row.sweep_min_deg:.1f}..{row.sweep_max_deg:.1f} {row.first_direction}")
    return (f"{row.number:>2d}  {row.id[:12]:<12s} {row.kind[:4]:<4s} {row.x:9.2f} {row.y:9.2f} {row.height:5.2f} "
            f"{_fmt(row.heading_deg, '6.1f'):>6s} {_fmt(row.bearing_deg, '6.1f'):>6s} {sweep:>20s} "
            f"{_fmt(row.period_s, '7.2f'):>7s} {_fmt(row.phase_s, '5.2f'):>5s} {row.detection_probability:.4f}")


def sheet_header(dep: Deployment) -> list[str]:
    r, site, doc = dep.solution.result, dep.site, dep.solution
    lines = [f"Deployment sheet: site {site.name}  (site sha256 {doc.site.hash[:12] or 'n/a'}, frame {site.frame_id})",
             f"Solve status {r.get('status')}; P_d against the predicted path {r.get('detection_probability'):.4f}"]
    if r.get("global_detection_probability") is not None:
        lines[-1] += f"; against the global attacker {r['global_detection_probability']:.4f}"
    g = dep.geodetic_origin
    lines.append("Map origin WGS84 " + (f"lat {g.latitude_deg:.7f} lon {g.longitude_deg:.7f} h {g.height_m:.2f} m"
                                        if g else "not given (map frame only)")
                 + "; x east, y north; psi0 CCW from x, brg clockwise from north")
    return lines


def write_sheet(dep: Deployment, out: str | Path) -> None:
    """One A4 page: map with numbered mounts, sweep wedges and paths; a table line per camera."""
    import matplotlib  # noqa: PLC0415 - only the sheet needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415
    from matplotlib.patches import Polygon  # noqa: PLC0415

    with matplotlib.rc_context({"pdf.fonttype": 42, "font.family": "DejaVu Sans Mono"}):
        fig = plt.figure(figsize=(8.27, 11.69))
        ax = fig.add_axes((0.08, 0.42, 0.86, 0.50))
        for b in dep.site.buildings:
            ax.add_patch(Polygon(b.vertices, closed=True, facecolor="0.85", edgecolor="0.3"))
        for f in map_features(dep):
            role, coords = f["properties"]["role"], f["geometry"]["coordinates"]
            if role == "fov_wedge":
                ax.add_patch(Polygon(coords[0], closed=True, color="tab:blue", alpha=0.12, lw=0))
            elif role == "sweep_limit":
                ax.plot(*np.asarray(coords).T, color="tab:blue", lw=0.6)
            elif role == "predicted_path":
                style = ("-", "tab:red") if f["properties"]["kind"] == "solution" else ("--", "tab:green")
                ax.plot(*np.asarray(coords).T, style[0], color=style[1], lw=1.2)
        for row in dep.rows:
            ax.plot(row.x, row.y, "^" if row.kind == "directional" else "o", color="black", ms=5)
            ax.annotate(str(row.number), (row.x, row.y), xytext=(4, 4), textcoords="offset points", fontsize=9,
                        fontweight="bold")
        x0, x1, y0, y1 = dep.site.bounds
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.set_xlabel("x east [m]")
        ax.set_ylabel("y north [m]")
        for i, line in enumerate(sheet_header(dep)):
            fig.text(0.04, 0.975 - 0.016 * i, line, fontsize=7.5)
        table = [SHEET_HEADER] + [sheet_line(r) for r in dep.rows]
        size = 6.0 if len(table) <= 40 else 4.0
        for i, line in enumerate(table):
            fig.text(0.03, 0.37 - 0.0125 * size / 6.0 * i, line, fontsize=size)
        fig.savefig(out, format="pdf")
        plt.close(fig)


def export(dep: Deployment, out_dir: str | Path) -> list[Path]:
    """Write the GeoJSON files and the sheet into out_dir (created); returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    features = map_features(dep)
    written = [out / MAP_GEOJSON]
    written[0].write_text(json.dumps(_map_collection(dep, features), allow_nan=False, indent=1))
    if dep.geodetic_origin is not None:
        collection = {"type": "FeatureCollection", "name": dep.site.name,
                      "features": wgs84_features(features, dep.geodetic_origin)}
        written.append(out / WGS84_GEOJSON)
        written[-1].write_text(json.dumps(collection, allow_nan=False, indent=1))
    written.append(out / SHEET_PDF)
    write_sheet(dep, written[-1])
    return written


def cmd_export(args) -> int:
    dep = load_deployment(args.solution, args.site)  # SiteError: one line and exit 2 from the CLI
    try:
        written = export(dep, args.out)
    except OSError as exc:
        print(f"segame: error: --out: cannot write {args.out}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for p in written:
        print(p)
    return EXIT_OK
