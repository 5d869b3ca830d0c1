"""One trial's report a person reads (no ROS): an HTML page with its figures embedded as PNG, from the
trial's MCAP bag (recorder) and its site file. Figures: the map (buildings, mounts, the predicted path,
the drone's true path, the sightings' rays) and, per camera, its pan over time (commanded and measured)
with the times of its sightings.

    python -m segame_viewer.report BAG --site SITE --out report.html
"""

from __future__ import annotations

import argparse
import base64
import html
import io
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
from segame_trial.bag import SIGHTINGS, TRUTH  # noqa: E402

from .scene import SiteView, ray_end  # noqa: E402
from .site import load_site_view  # noqa: E402

RAY_LENGTH = 40.0  # [m] drawn length of a sighting's ray on the map


@dataclass
class CameraLog:
    times: list[float] = field(default_factory=list)  # [s] since the trial's first message
    commanded: list[float] = field(default_factory=list)  # [rad]
    measured: list[float] = field(default_factory=list)  # [rad], NaN where not valid
    sightings: list[float] = field(default_factory=list)  # [s]
    bearings: list[float] = field(default_factory=list)  # [rad]


@dataclass
class Trial:
    plan_id: str = ""
    mounts: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    predicted: list[tuple[float, float]] = field(default_factory=list)
    truth: list[tuple[float, float]] = field(default_factory=list)
    rays: list[tuple[tuple[float, float, float], float, float]] = field(default_factory=list)
    cameras: dict[str, CameraLog] = field(default_factory=dict)
    messages: int = 0  # decoded: those of the READ_TYPES topics
    t0: float = 0.0  # [s] log time of the bag's first message: where every figure's time starts
    sighting_arrays: list = field(default_factory=list)  # the scorer's inputs as decoded (segame_trial.bag)
    odometry: list = field(default_factory=list)


def _stamp(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


READ_TYPES = ("segame_msgs/msg/SensorMountArray", "segame_msgs/msg/AttackerPath", "nav_msgs/msg/Odometry",
              "segame_msgs/msg/PtzState", "segame_msgs/msg/SightingArray")  # what _add reads; nothing else decoded


def read_trial(bag: str | Path) -> Trial:
    """The bag's figures' inputs, each message of a topic whose type `_add` reads decoded once (CDR decoding in
    Python is most of a report's time: a camera's video and diagnostics are skipped undecoded)."""
    trial = Trial()
    t0 = None
    with Path(bag).open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()  # None in a bag cut short (no index): every topic is read
        topics = None if summary is None else [
            c.topic for c in summary.channels.values()
            if c.schema_id in summary.schemas and summary.schemas[c.schema_id].name in READ_TYPES]
        first = next(reader.iter_messages(log_time_order=True), None)
        t0 = trial.t0 = 0.0 if first is None else first[2].log_time * 1e-9
        for schema, channel, _message, msg in reader.iter_decoded_messages(topics=topics, log_time_order=True):
            trial.messages += 1
            _add(trial, schema.name, channel.topic, msg, t0)
    return trial


def _add(trial: Trial, type_name: str, topic: str, msg, t0: float) -> None:
    if type_name == "segame_msgs/msg/SensorMountArray":
        trial.plan_id = msg.plan_id
        trial.mounts = {m.sensor_id: (m.position.x, m.position.y, m.position.z) for m in msg.mounts}
    elif type_name == "segame_msgs/msg/AttackerPath":
        trial.predicted = [(w.x, w.y) for w in msg.waypoints]
    elif type_name == "nav_msgs/msg/Odometry" and topic in (TRUTH, "/segame/redteam/truth"):
        trial.truth.append((msg.pose.pose.position.x, msg.pose.pose.position.y))
        if topic == TRUTH:
            trial.odometry.append(msg)
    elif type_name == "segame_msgs/msg/PtzState":
        log = trial.cameras.setdefault(msg.camera_id, CameraLog())
        log.times.append(_stamp(msg.header) - t0)
        log.commanded.append(msg.commanded_pan)
        log.measured.append(msg.measured_pan if msg.measured_valid else math.nan)
    elif type_name == "segame_msgs/msg/SightingArray":
        if topic == SIGHTINGS:
            trial.sighting_arrays.append(msg)
        for s in msg.sightings:
            log = trial.cameras.setdefault(s.camera_id, CameraLog())
            log.sightings.append(_stamp(s.header) - t0)
            log.bearings.append(s.bearing)
            trial.rays.append(((s.ray_origin.x, s.ray_origin.y, s.ray_origin.z), s.bearing, s.elevation))


def figure_png(fig) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    return base64.b64encode(buffer.getvalue()).decode()


def draw_site(ax, site: SiteView) -> None:
    """The map's edge and the buildings' footprints."""
    x0, x1, y0, y1 = site.bounds
    ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="0.5", lw=1)
    for b in site.buildings:
        ax.fill([v[0] for v in b.vertices], [v[1] for v in b.vertices], color="#8c99b3")


def draw_mounts(ax, mounts: dict[str, tuple[float, float, float]]) -> None:
    for name, (x, y, _) in mounts.items():
        ax.plot(x, y, "o", color="#ffcc1a", mec="k")
        ax.annotate(name, (x, y), textcoords="offset points", xytext=(4, 4))


def map_figure(trial: Trial, site: SiteView) -> str:
    fig, ax = plt.subplots(figsize=(7, 7))
    draw_site(ax, site)
    for origin, bearing, elevation in trial.rays:
        end = ray_end(origin, bearing, elevation, RAY_LENGTH)
        ax.plot([origin[0], end[0]], [origin[1], end[1]], color="#33cc4d", lw=0.6, alpha=0.6)
    if trial.predicted:
        ax.plot(*zip(*trial.predicted, strict=True), color="#e63333", lw=2, label="predicted path")
    if trial.truth:
        ax.plot(*zip(*trial.truth, strict=True), color="#222222", lw=1.5, ls="--", label="true path")
    draw_mounts(ax, trial.mounts)
    ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]")  # limits: the map and whatever flew outside it
    ax.legend(loc="upper left")
    return figure_png(fig)


def _unwrap_valid(angles: list[float]) -> np.ndarray:
    """Angles unwrapped across the gaps (NaN) where no measurement was valid; the gaps stay NaN."""
    values = np.asarray(angles, dtype=float)
    valid = np.isfinite(values)
    values[valid] = np.unwrap(values[valid])
    return values


def near_pan(log: CameraLog) -> list[float]:
    """Each sighting's bearing shifted by whole turns to lie within half a turn of the commanded pan then,
    so bearing and pan are drawn on one branch."""
    if not log.times:
        return list(log.bearings)
    pans = np.interp(log.sightings, log.times, np.unwrap(log.commanded))
    return [b + 2 * math.pi * round((p - b) / (2 * math.pi)) for b, p in zip(log.bearings, pans, strict=True)]


def camera_figure(name: str, log: CameraLog, window: tuple[float, float] | None = None) -> str:
    """The camera's commanded and measured pan and its sightings' bearings over time; `window` [s] (a trial
    flight's, in the figure's time) shaded."""
    fig, ax = plt.subplots(figsize=(8, 2.6))
    if window is not None:
        ax.axvspan(*window, color="0.9", label="flight window")
    commanded = np.degrees(np.unwrap(log.commanded)) if log.times else []
    measured = np.degrees(_unwrap_valid(log.measured))
    ax.plot(log.times, commanded, color="#1f77b4", label="commanded pan")
    ax.plot(log.times, measured, color="#ff7f0e", ls="--", label="measured pan")
    if log.sightings:
        ax.plot(log.sightings, [math.degrees(b) for b in near_pan(log)], "v", color="#2ca02c",
                label="sighting bearing")
    ax.set(xlabel="time since start [s]", ylabel="[deg]", title=name)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return figure_png(fig)


def camera_sections(trial: Trial, heading: str = "h3", window: tuple[float, float] | None = None) -> str:
    """Each camera's section: its counts and its pan/sightings timeline (camera_figure)."""
    return "\n".join(
        f'<section class="camera" data-camera="{html.escape(n)}"><{heading}>{html.escape(n)}</{heading}>'
        f'<p>{len(log.times)} PTZ states, {len(log.sightings)} sightings</p>'
        f'<img alt="pan and sightings of {html.escape(n)}" '
        f'src="data:image/png;base64,{camera_figure(n, log, window)}"></section>'
        for n, log in sorted(trial.cameras.items()))


def render(trial: Trial, site: SiteView, title: str) -> str:
    cameras = camera_sections(trial)
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:60em}} img{{max-width:100%}}</style></head>
<body><h1>{html.escape(title)}</h1>
<p id="summary">plan {html.escape(trial.plan_id or "none")}: {len(trial.mounts)} mounts, {len(trial.rays)} sightings,
{len(trial.truth)} truth samples, {trial.messages} messages read</p>
<h2>Map</h2>
<img id="map" alt="map with paths and detections" src="data:image/png;base64,{map_figure(trial, site)}">
<h2>Cameras</h2>
{cameras}
</body></html>
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="segame_viewer.report", description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", type=Path)
    parser.add_argument("--site", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--title", default="")
    args = parser.parse_args(argv)
    try:
        site = load_site_view(args.site)
        trial = read_trial(args.bag)
    except (OSError, ValueError) as exc:
        print(f"report: {exc}", file=sys.stderr)
        return 2
    args.out.write_text(render(trial, site, args.title or f"trial {args.bag.stem}"))
    print(f"report: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
