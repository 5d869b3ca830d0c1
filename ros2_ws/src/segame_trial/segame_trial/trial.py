"""The four-scenario trial without ROS: scenarios, per-flight draws, the resumable record file, the table, the figure.

Scenarios pair an attacker path with a defender placement: a0 = the straight path (segame_planner's
straight_path), d0 = the site's initial placement (its given mounts, seed 0 elsewhere), a*/d* = the
solution's local equilibrium (`segame solve --out`). Each flight draws its sweep phase, wind and clutter seed
from (trial seed, scenario, flight), so a rerun of a flight flies the same draw. Records are JSON lines, one
per flown flight, appended and flushed as each flight ends; a rerun skips the (scenario, flight) pairs already
in the file, and a last line cut short by a crash is dropped with a warning (that flight is flown again).
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .scoring import IN_VIEW_SECONDS, FlightScore, InViewDetection, ScenarioSummary, in_view_detection, summarize

SCENARIOS = (("a0", "d0"), ("a0", "d*"), ("a*", "d0"), ("a*", "d*"))
MAX_RECORD_LINE = 64 * 1024  # bytes; a record is a few hundred


def scenario_name(attacker: str, defender: str) -> str:
    return f"({attacker},{defender})"


@dataclass(frozen=True)
class FlightDraw:
    scenario: str
    flight: int
    sweep_phase: float  # fraction of the pan period added to the schedule's epoch [-]
    wind: tuple[float, float]  # mean wind east, north [m/s]
    clutter_seed: int


def draw_flight(trial_seed: int, scenario: int, flight: int, max_wind: float = 2.0) -> FlightDraw:
    rng = np.random.default_rng([trial_seed, scenario, flight])
    speed, heading = rng.uniform(0.0, max_wind), rng.uniform(-math.pi, math.pi)
    return FlightDraw(scenario=scenario_name(*SCENARIOS[scenario]), flight=flight,
                      sweep_phase=float(rng.uniform(0.0, 1.0)),
                      wind=(float(speed * math.cos(heading)), float(speed * math.sin(heading))),
                      clutter_seed=int(rng.integers(0, 2**31 - 1)))


class FlightRecord(BaseModel):
    """One line of the record file (docs/trial.md)."""

    model_config = ConfigDict(extra="forbid")
    scenario: str
    flight: int = Field(ge=0)
    sweep_phase: float
    wind: tuple[float, float]
    clutter_seed: int
    detected: bool
    time_to_detection: float | None
    sightings: int = Field(ge=0)
    matched: int = Field(ge=0)
    bearing_rms: float | None
    tracks: int = Field(ge=0)
    false_tracks: int = Field(ge=0)
    duration: float = Field(gt=0)
    seconds_in_view: float | None = Field(None, ge=0, description="[s] longest any camera had it at >= 4 px")
    stretch_in_view: float | None = Field(None, ge=0, description="[s] longest stretch any camera had it at >= 4 "
                                          "px (frames.longest_in_view): the floor's measure")
    wall: float | None = Field(None, ge=0, description="[s] wall time of the flight, start-up and stop included")
    tracker_tracks: int | None = Field(None, ge=0, description="with a tracker: its distinct tracks")
    tracker_fused: int | None = Field(None, ge=0, description="of them ever 3-D (two cameras)")
    tracker_confirmed: int | None = Field(None, ge=0)
    fused_position_rms: float | None = Field(None, ge=0, description="[m] 3-D states against truth")

    def score(self) -> FlightScore:
        return FlightScore(self.detected, self.time_to_detection, self.sightings, self.matched, self.bearing_rms,
                           self.tracks, self.false_tracks, self.duration)


def flight_record(draw: FlightDraw, score: FlightScore) -> FlightRecord:
    return FlightRecord(**asdict(draw), **asdict(score))


class RecordFile:
    """Append-only JSON lines of FlightRecord; `done` is what a rerun skips."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.records: list[FlightRecord] = []
        if self.path.exists():
            self._load()

    def _load(self) -> None:
        from segame_common.validation import validate

        lines = self.path.read_bytes().split(b"\n")
        for number, raw in enumerate(lines, start=1):
            if not raw.strip():
                continue
            last = number == len(lines) or all(not x.strip() for x in lines[number:])
            try:
                if len(raw) > MAX_RECORD_LINE:
                    raise ValueError(f"line longer than {MAX_RECORD_LINE} bytes")
                self.records.append(validate(FlightRecord, json.loads(raw), prefix=f"{self.path}:{number}"))
            except ValueError as exc:
                if not last:
                    raise ValueError(f"{self.path}:{number}: {exc}") from None
                warnings.warn(f"{self.path}:{number}: a cut-short last record is dropped; that flight runs again",
                              stacklevel=2)
                self._rewrite()

    def _rewrite(self) -> None:
        self.path.write_text("".join(r.model_dump_json() + "\n" for r in self.records))

    @property
    def done(self) -> set[tuple[str, int]]:
        return {(r.scenario, r.flight) for r in self.records}

    def append(self, record: FlightRecord) -> None:
        with self.path.open("a") as f:
            f.write(record.model_dump_json() + "\n")
            f.flush()
        self.records.append(record)


def pending(records: RecordFile, flights: int, trial_seed: int, only: Iterable[str] = (),
            max_wind: float = 2.0) -> list[FlightDraw]:
    """The draws of every (scenario, flight) not yet in the record file (of the scenarios named in `only`, when
    given), scenarios interleaved so that a trial stopped early still has every scenario flown about as often."""
    done, only = records.done, set(only)
    draws = [draw_flight(trial_seed, s, f, max_wind) for f in range(flights) for s in range(len(SCENARIOS))]
    return [d for d in draws if (d.scenario, d.flight) not in done and (not only or d.scenario in only)]


@dataclass(frozen=True)
class ScenarioRow:
    scenario: str
    predicted: float  # P_d of the pair with the site's model constants
    predicted_calibrated: float | None  # and with calibrated ones, when given
    summary: ScenarioSummary | None  # None until a flight of the scenario is recorded


def table_rows(records: Iterable[FlightRecord], predicted: dict[str, float],
               calibrated: dict[str, float] | None = None) -> list[ScenarioRow]:
    by: dict[str, list[FlightRecord]] = {}
    for r in records:
        by.setdefault(r.scenario, []).append(r)
    rows = []
    for a, d in SCENARIOS:
        name = scenario_name(a, d)
        flown = by.get(name, [])
        summary = summarize([r.score() for r in flown], [r.stretch_in_view for r in flown]) if flown else None
        rows.append(ScenarioRow(name, predicted[name], None if calibrated is None else calibrated[name], summary))
    return rows


def records_in_view(records: Iterable[FlightRecord]) -> InViewDetection:
    """The floor's count over every scenario: flights in view >= 4 px for IN_VIEW_SECONDS in one stretch, and of
    them detected."""
    return in_view_detection((r.stretch_in_view, r.detected) for r in records)


def format_in_view(found: InViewDetection) -> str:
    """One line of the floor's ratio (docs/trial.md)."""
    head = f"flights in view at >= 4 px for >= {IN_VIEW_SECONDS:g} s: {found.in_view}"
    if not found.in_view:
        return head + " (no detection fraction)"
    return f"{head}, detected {found.detected} ({100.0 * found.fraction:.0f} %)"


def format_table(rows: Sequence[ScenarioRow]) -> str:
    head = "| scenario | predicted P_d | calibrated P_d | empirical P_d [95% Wilson] | flights | t first [s] " \
           f"| false tracks/h | bearing RMS [deg] | in view >= {IN_VIEW_SECONDS:g} s: detected |"
    out = [head, "|" + "---|" * 9]

    def num(x: float | None, fmt: str) -> str:
        return "-" if x is None else format(x, fmt)

    for r in rows:
        s = r.summary
        if s is None:
            calibrated = num(r.predicted_calibrated, '.3f')
            out.append(f"| {r.scenario} | {r.predicted:.3f} | {calibrated} | - | 0 | - | - | - | - |")
            continue
        rms = None if s.bearing_rms is None else math.degrees(s.bearing_rms)
        in_view = "-" if s.in_view is None else f"{s.in_view.detected} of {s.in_view.in_view}"
        out.append(f"| {r.scenario} | {r.predicted:.3f} | {num(r.predicted_calibrated, '.3f')} | "
                   f"{s.detection_probability:.3f} [{s.interval[0]:.3f}, {s.interval[1]:.3f}] | {s.flights} | "
                   f"{num(s.median_time_to_detection, '.1f')} | {s.false_tracks_per_hour:.1f} | {num(rms, '.2f')} | "
                   f"{in_view} |")
    return "\n".join(out)


def plot_predicted_vs_empirical(rows: Sequence[ScenarioRow], path: Path) -> None:
    """Empirical P_d with its Wilson interval against predicted P_d, one point per scenario (and per model)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.0, 5.0))
    ax.plot([0, 1], [0, 1], color="0.6", lw=1, label="predicted = empirical")
    for key, marker, label in (("predicted", "o", "site model"), ("predicted_calibrated", "s", "calibrated")):
        pts = [(getattr(r, key), r.summary, r.scenario) for r in rows if r.summary and getattr(r, key) is not None]
        if not pts:
            continue
        x = np.array([p[0] for p in pts])
        y = np.array([p[1].detection_probability for p in pts])
        err = np.array([[p[1].detection_probability - p[1].interval[0], p[1].interval[1] - p[1].detection_probability]
                        for p in pts]).T
        ax.errorbar(x, y, yerr=err, fmt=marker, capsize=3, label=label)
        for xi, yi, (_, _, name) in zip(x, y, pts, strict=True):
            ax.annotate(name, (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set(xlim=(0, 1), ylim=(0, 1), xlabel="predicted P_d", ylabel="empirical P_d (95% Wilson)")
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def predicted_detection(site, path: np.ndarray, positions: np.ndarray, model: dict | None = None) -> float:
    """The model's P_d of one (path, placement) pair, with the site's constants or with `model` (a site-file
    model section, e.g. `segame calibrate-model`'s) over them; checked by the site schema."""
    from segame_planner.model import cumulative_hazard, detection_probability
    from segame_planner.site import parse_model

    if model:
        site = site.with_model(**{k: getattr(parse_model(model, base=site.model), k) for k in model})
    return detection_probability(cumulative_hazard(path, positions, site))
