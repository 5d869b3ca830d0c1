"""A trial's report a person reads (no ROS): one HTML page of a `segame trial` folder, its figures embedded as
PNG (no network, no JavaScript).

From the record file: predicted against empirical P_d per scenario (95 % Wilson intervals; the calibrated
model's column when the trial has one), the per-scenario table and each flight's figures. From each flight's
bag (every flight's, unless flown with `--no-record`), scored by segame_trial's own association: each
scenario's map (its flights' true paths, the planned path, each sighting as a ray, matched and unmatched apart),
the matched sightings' bearing error against truth over time, and each camera's pan and sightings over time
(segame_viewer.report's figures).

    segame trial-report SITE DIR [--html FILE] [--calibrated FILE | --no-calibrated]
"""

from __future__ import annotations

import html
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import report
from .report import plt  # the Agg backend, set once
from .scene import SiteView, ray_end

MATCHED, UNMATCHED = "#33cc4d", "#cc33cc"  # a sighting's ray, matched to truth or not
PLANNED, TRUE = "#e63333", "#222222"
NO_BAG = "no bag (flown with --no-record, or its recorder wrote none)"
SCENARIO_COLOURS = ("#17becf", "#bcbd22", "#e377c2", "#8c564b")  # trial.SCENARIOS' order, apart from the others


@dataclass
class FlightView:
    """One recorded flight as the page shows it: its record and, when its bag was read, what the scorer saw."""

    record: object  # segame_trial.trial.FlightRecord
    launch: float | None = None  # [s, UTC]
    planned: list[tuple[float, float]] = field(default_factory=list)  # [m] the flown window's waypoints
    mounts: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    truth: np.ndarray | None = None  # (N, 2) [m] inside the flight's window
    associations: list = field(default_factory=list)  # segame_trial.scoring.Association
    run: report.Trial | None = None  # the bag as the run report reads it (the timelines)
    problem: str = ""  # why the bag's figures are missing

    @property
    def matched(self) -> list:
        return [a for a in self.associations if a.matched]


def load_flight(site, out: Path, record) -> FlightView:
    """The flight's plan and bag (flights/<flight>/), its sightings associated with truth by the scorer."""
    from segame_trial.bag import flight_inputs_from
    from segame_trial.flights import flight_mounts, read_flight_plan
    from segame_trial.run import BAG, flight_folder
    from segame_trial.scoring import associate

    view = FlightView(record)
    folder = flight_folder(out, record.scenario, record.flight)
    try:
        plan = read_flight_plan(folder / "plan.json")
        view.launch, view.planned, view.mounts = plan.launch_time, list(plan.waypoints), flight_mounts(site, plan)
        if not (folder / BAG).exists():
            view.problem = f"{folder / BAG}: {NO_BAG}"
            return view
        view.run = report.read_trial(folder / BAG)
        sightings, truth = flight_inputs_from(view.run.sighting_arrays, view.run.odometry, plan, view.mounts)
        view.run.sighting_arrays, view.run.odometry = [], []  # decoded messages held for forty flights are GB
        view.associations = associate(sightings, truth)
        inside = (truth.times >= truth.start) & (truth.times <= truth.end)
        view.truth = truth.positions[inside, :2]
        if truth.times[0] > truth.start or truth.times[-1] < truth.end:  # np.interp holds truth at its ends
            view.problem = (f"{folder / BAG}: its truth covers {truth.times[0] - plan.launch_time:.1f} to "
                            f"{truth.times[-1] - plan.launch_time:.1f} s of the 0 to {plan.times[-1]:.1f} s window: "
                            "its association is not the live one")
    except Exception as exc:  # noqa: BLE001 - a bad plan or bag is one line on the page, not a lost report
        view.problem = f"{folder}: {type(exc).__name__}: {' '.join(str(exc).split())}"
    return view


def pd_figure(rows) -> str:
    """segame_trial's own figure of empirical (Wilson interval) against predicted P_d, as embedded PNG."""
    import base64

    from segame_trial.trial import plot_predicted_vs_empirical

    buffer = io.BytesIO()
    plot_predicted_vs_empirical(rows, buffer)
    return base64.b64encode(buffer.getvalue()).decode()


def scenario_map(site: SiteView, name: str, flights: list[FlightView]) -> str:
    x0, x1, y0, y1 = site.bounds
    fig, ax = plt.subplots(figsize=(6, min(8.0, max(3.0, 5.0 * (y1 - y0) / (x1 - x0) + 1.0))))  # the map's aspect
    report.draw_site(ax, site)
    for view in flights:
        for a in view.associations:
            origin = view.mounts[a.sighting.camera_id]
            end = ray_end(origin, a.sighting.bearing, a.sighting.elevation, report.RAY_LENGTH)
            ax.plot([origin[0], end[0]], [origin[1], end[1]], color=MATCHED if a.matched else UNMATCHED, lw=0.8)
    planned = next((v.planned for v in flights if v.planned), [])
    if planned:
        ax.plot(*zip(*planned, strict=True), color=PLANNED, lw=2, label="planned path")
    for k, view in enumerate(v for v in flights if v.truth is not None and len(v.truth)):
        ax.plot(view.truth[:, 0], view.truth[:, 1], color=TRUE, lw=1.2, ls="--", label=None if k else "true path")
    ax.plot([], [], color=MATCHED, label="matched sighting")
    ax.plot([], [], color=UNMATCHED, label="unmatched sighting")
    report.draw_mounts(ax, next((v.mounts for v in flights if v.mounts), {}))
    pad = 0.05 * max(x1 - x0, y1 - y0)  # the map, rays cut at its edge: the paths stay legible
    ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title=name, xlim=(x0 - pad, x1 + pad),
           ylim=(y0 - pad, y1 + pad))
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return report.figure_png(fig)


def bearing_error_figure(by_scenario: dict[str, list[FlightView]]) -> str:
    """Each matched sighting's bearing error against truth at its stamp, over time since its flight's launch."""
    from segame_trial.scoring import DEFAULT_GATES

    fig, ax = plt.subplots(figsize=(8, 3.2))
    for colour, (name, flights) in zip(SCENARIO_COLOURS, by_scenario.items(), strict=False):
        points = [(a.sighting.stamp - v.launch, math.degrees(a.error)) for v in flights for a in v.matched]
        if points:
            ax.plot(*zip(*points, strict=True), "o", ms=4, color=colour, label=f"{name}: {len(points)}")
    ax.axhline(math.degrees(DEFAULT_GATES.bearing), color="0.5", ls=":", label="gate")
    ax.set(xlabel="time since launch [s]", ylabel="|bearing error| [deg]", ylim=(0, None))
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return report.figure_png(fig)


def _window(view: FlightView) -> tuple[float, float]:
    """The flight's window in its bag's figure time [s]."""
    start = view.launch - view.run.t0
    return start, start + view.record.duration


def _num(x: float | None, fmt: str) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def scenario_table(rows) -> str:
    calibrated = any(r.predicted_calibrated is not None for r in rows)
    head = ["scenario", "predicted P_d (site)", *(["predicted P_d (calibrated)"] if calibrated else []),
            "empirical P_d [95 % Wilson]", "flights", "detected", "median time to first detection [s]",
            "false tracks per hour", "bearing RMS [deg]"]
    body = []
    for r in rows:
        s = r.summary
        cells = [r.scenario, _num(r.predicted, ".3f"), *([_num(r.predicted_calibrated, ".3f")] if calibrated else [])]
        if s is None:
            cells += ["-", "0", "0", "-", "-", "-"]
        else:
            rms = None if s.bearing_rms is None else math.degrees(s.bearing_rms)
            cells += [f"{s.detection_probability:.3f} [{s.interval[0]:.3f}, {s.interval[1]:.3f}]", str(s.flights),
                      str(s.detected), _num(s.median_time_to_detection, ".1f"), f"{s.false_tracks_per_hour:.1f}",
                      _num(rms, ".2f")]
        body.append(f'<tr data-scenario="{html.escape(r.scenario)}">'
                    + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
    return _table("scenarios", head, body)


def flight_table(flights: list[FlightView]) -> str:
    head = ["flight", "detected", "time to first detection [s]", "sightings", "matched", "bearing RMS [deg]",
            "tracks", "false tracks", "in view >= 4 px [s]", "bag: matched / sightings"]
    body = []
    for v in flights:
        r = v.record
        rms = None if r.bearing_rms is None else math.degrees(r.bearing_rms)
        bag = f"{len(v.matched)} / {len(v.associations)}" if v.run is not None else "-"
        cells = [f"{r.scenario} #{r.flight}", "yes" if r.detected else "no", _num(r.time_to_detection, ".1f"),
                 str(r.sightings), str(r.matched), _num(rms, ".2f"), str(r.tracks), str(r.false_tracks),
                 _num(r.seconds_in_view, ".1f"), bag]
        body.append(f'<tr data-flight="{html.escape(r.scenario)}-{r.flight}">'
                    + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
    return _table("flights", head, body)


def _table(ident: str, head: list[str], body: list[str]) -> str:
    return (f'<table id="{ident}"><tr>' + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>\n"
            + "\n".join(body) + "</table>")


def _img(ident: str, alt: str, png: str) -> str:
    return f'<img id="{ident}" alt="{html.escape(alt)}" src="data:image/png;base64,{png}">'


def bearing_summary(flights: list[FlightView]) -> str:
    errors = [a.error for v in flights for a in v.matched]
    unmatched = sum(1 for v in flights for a in v.associations if not a.matched)
    rms = "-" if not errors else f"{math.degrees(math.sqrt(np.mean(np.square(errors)))):.2f} deg"
    return (f'<p id="bearing-summary">{len(errors)} matched sightings in the bags, bearing RMS {rms}; '
            f"{unmatched} unmatched (outside the scorer's gate, not drawn)</p>")


def render_trial(rows, flights: list[FlightView], site: SiteView, title: str, notes: list[str]) -> str:
    names = [r.scenario for r in rows]
    by = {n: [v for v in flights if v.record.scenario == n] for n in names}
    maps = "\n".join(
        f'<section class="scenario-map" data-scenario="{html.escape(n)}">'
        + _img(f"map-{i}", f"map of {n}", scenario_map(site, n, by[n])) + "</section>"
        for i, n in enumerate(names) if any(v.run is not None for v in by[n]))
    cameras = "\n".join(
        f'<section class="flight" data-flight="{html.escape(v.record.scenario)}-{v.record.flight}">'
        f"<h3>{html.escape(v.record.scenario)} #{v.record.flight}</h3>"
        + (f'<p class="note">{html.escape(v.problem)}</p>' if v.problem else "")
        + (report.camera_sections(v.run, "h4", _window(v)) if v.run is not None else "")
        + "</section>" for v in flights)
    bagged = sum(v.run is not None for v in flights)
    note = "".join(f'<p class="note">{html.escape(n)}</p>' for n in notes)
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:70em}} img{{max-width:100%}}
table{{border-collapse:collapse}} td,th{{border:1px solid #999;padding:2px 6px;text-align:right}}
.maps{{display:flex;flex-wrap:wrap}} .scenario-map{{width:50%}}</style></head>
<body><h1>{html.escape(title)}</h1>
<p id="summary">{len(flights)} flights recorded, {bagged} with a bag</p>{note}
<h2>Predicted against empirical P_d</h2>
{scenario_table(rows)}
{_img("pd", "predicted against empirical P_d", pd_figure(rows))}
<h2>Flights</h2>
{flight_table(flights)}
<h2>Maps</h2>
<div class="maps">{maps}</div>
<h2>Bearing error against truth</h2>
{bearing_summary(flights)}
{_img("bearing-error", "bearing error over time", bearing_error_figure(by))}
<h2>Cameras</h2>
{cameras}
</body></html>
"""


def flight_problems(flights: list[FlightView]) -> list[str]:
    """One note for every flight whose figures are missing or not the live ones (each flight's own line stands in
    its section): a forty-flight trial flown with --no-record is one line, not forty."""
    problems = [v for v in flights if v.problem]
    if not problems:
        return []
    no_bag = [v for v in problems if v.run is None and v.problem.endswith(NO_BAG)]
    notes = [f"{len(no_bag)} of {len(flights)} flights have {NO_BAG}: no map, bearing or camera figure of theirs"] \
        if no_bag else []
    others = [v for v in problems if v not in no_bag]
    if others:
        notes.append(f"{len(others)} of {len(flights)} flights' figures are incomplete (each in its section); "
                     f"the first: {others[0].problem}")
    return notes


def calibrated_section(path: Path | None) -> dict | None:
    """The `model:` section of a `segame calibrate-model` output, or None without one."""
    if path is None:
        return None
    from segame_common.bounded_load import load_yaml, read_bounded

    doc = load_yaml(read_bounded(path, "calibrated", 1024 * 1024), "calibrated", 1024 * 1024)
    if not isinstance(doc, dict) or not isinstance(doc.get("model"), dict):
        raise ValueError(f"{path}.model: missing (not a `segame calibrate-model` output)")
    return doc["model"]


def write_trial_report(site_arg: str, out: Path, page: Path, model_file: Path | None, title: str = "") -> list[str]:
    """The page of the trial folder `out`, written to `page`; returns the notes it carries (what is missing).
    ValueError / OSError on a bad site, solution or record file."""
    from segame_planner.cli import resolve_site
    from segame_planner.site import load_site
    from segame_trial.flights import scenario_pairs
    from segame_trial.trial import RecordFile
    from segame_trial.trial_cli import scenario_rows

    from .site import load_site_view

    site_path = resolve_site(site_arg)
    site = load_site(site_path)
    if not (out / "records.jsonl").exists():
        raise ValueError(f"{out / 'records.jsonl'}: no such file (not a `segame trial` folder)")
    records = RecordFile(out / "records.jsonl")
    pairs = scenario_pairs(site, out / "solution.json")
    notes = []
    try:
        rows = scenario_rows(site, pairs, records, calibrated_section(model_file))
    except ValueError as exc:  # the site schema refuses the fit (e.g. a constant at its bound)
        notes.append(f"no calibrated column: {' '.join(str(exc).split())}")
        rows = scenario_rows(site, pairs, records, None)
    flights = [load_flight(site, out, r) for r in records.records]
    notes += flight_problems(flights)
    page.write_text(render_trial(rows, flights, load_site_view(site_path), title or f"trial {out.name}", notes))
    return notes
