"""`segame trial`: the four scenarios flown N times each by the simulated facility, scored against truth.

    segame trial SITE --flights N --out DIR [--seed S] [--width W --height H --fps F] [--calibrated FILE]

DIR holds `solution.json` (`segame solve`, once; reused when present), `records.jsonl` (one line per flown
flight: a rerun flies only what is missing), `frames.csv` (every camera's hit/miss per frame in line of sight,
what `segame calibrate-model` reads), `calibrated.yaml` (that fit, made at the end unless --calibrated gives
one), `table.md`, `predicted_vs_empirical.png` and `report.html` (`segame trial-report`, segame_viewer's), and
`flights/` (each flight's plan, params and logs).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import threading
from pathlib import Path

EXIT_OK, EXIT_BAD_INPUT, EXIT_FAILED = 0, 2, 1


def ensure_solution(site_path: Path, out: Path) -> Path:
    """`segame solve SITE --out DIR/solution.json`, unless that file is there."""
    from segame_planner.cli import main as segame_main

    path = out / "solution.json"
    if not path.exists():
        code = segame_main(["solve", str(site_path), "--out", str(path)])
        if code not in (0,) or not path.exists():
            raise ValueError(f"segame solve {site_path}: exit {code}, no solution")
    return path


def calibrated_model(site, frames: Path, out: Path) -> dict | None:
    """The model section fitted to the trial's own frames (written to out), or None when there are none."""
    import yaml

    from .calibrate_cli import fit_document, read_records
    from .calibration import FITTED, Camera, fit_model, fold_into_steps

    if not frames.exists():
        return None
    records = read_records(str(frames))
    cameras = {s.id: Camera(s.range, s.fov, s.directional) for s in site.sensors}
    trials = fold_into_steps(records, cameras, site.mission.dt)
    if not trials.hit.any():
        raise ValueError(f"{frames}: no frame was a hit; nothing to fit")
    doc = fit_document(fit_model(trials, {n: getattr(site.model, n) for n in FITTED}))
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return doc["model"]


def scenario_rows(site, pairs, records, calibrated: dict | None) -> list:
    """The table's rows (trial.ScenarioRow) from every recorded flight; the predicted columns are the means of
    the flights' own predictions (their windows and sweep phases). ValueError when the site schema refuses
    the calibrated model."""
    from .flights import flight_prediction, flight_window
    from .run import mean_or_nan
    from .trial import SCENARIOS, scenario_name, table_rows

    def predicted(model: dict | None) -> dict[str, float]:
        out = {}
        for a, d in SCENARIOS:
            name = scenario_name(a, d)
            window = flight_window(site, pairs[name])
            flown = [r.sweep_phase for r in records.records if r.scenario == name] or [0.0]
            out[name] = mean_or_nan(flight_prediction(site, pairs[name], window, phase, model) for phase in flown)
        return out

    return table_rows(records.records, predicted(None), predicted(calibrated) if calibrated else None)


def report(site, pairs, records, out: Path, calibrated: dict | None) -> str:
    """table.md and the figure from every recorded flight (scenario_rows)."""
    from .trial import format_in_view, format_table, plot_predicted_vs_empirical, records_in_view

    rows = scenario_rows(site, pairs, records, calibrated)
    table = format_table(rows) + "\n\n" + format_in_view(records_in_view(records.records))
    (out / "table.md").write_text(table + "\n")
    plot_predicted_vs_empirical(rows, out / "predicted_vs_empirical.png")
    return table


def trial_wind(site) -> float:
    """The strongest mean wind a flight draws [m/s]: 2 m/s, at most half the drone's top speed (a wind near
    the top speed blows the sim's drone off its path: its position loop commands at most max_speed)."""
    return min(2.0, 0.5 * site.mission.max_speed)


def camera_height(site) -> float:
    """The drone's altitude [m]: the cameras' median mount height, where the sim's level cameras look."""
    return float(statistics.median([s.mount_height for s in site.sensors if s.directional]))


def camera_fov(site) -> float:
    """The sim's camera view [rad]: the site's directional fov when all cameras share one (so the model and
    the video agree), else the sim's default RLC-823A view."""
    from .run import FlightSettings

    fovs = {s.fov for s in site.sensors if s.directional}
    return fovs.pop() if len(fovs) == 1 else FlightSettings.hfov


def cmd_trial(args: argparse.Namespace) -> int:
    import yaml
    from segame_planner.cli import resolve_site
    from segame_planner.site import load_site

    from .flights import scenario_pairs
    from .run import FlightSettings, TrialRunner, fly_pending
    from .trial import SCENARIOS, RecordFile, pending, scenario_name

    out = Path(args.out).resolve()  # the flights' descriptions name their files from their own folders
    out.mkdir(parents=True, exist_ok=True)
    try:
        site_path = resolve_site(args.site)
        site = load_site(site_path)
        pairs = scenario_pairs(site, ensure_solution(site_path, out))
        records = RecordFile(out / "records.jsonl")
        given = yaml.safe_load(Path(args.calibrated).read_text())["model"] if args.calibrated else None
    except (ValueError, OSError, KeyError, TypeError) as exc:
        print(f"segame trial: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_BAD_INPUT
    names = {scenario_name(a, d) for a, d in SCENARIOS}
    unknown = [n for n in args.scenario if n not in names]
    if unknown:
        print(f"segame trial: error: --scenario {unknown[0]}: not one of {', '.join(sorted(names))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    max_wind = trial_wind(site)
    draws = pending(records, args.flights, args.seed, args.scenario, max_wind)
    settings = FlightSettings(width=args.width, height=args.height, fps=args.fps, startup=args.startup,
                              record=args.record, tracker=args.tracker, altitude=args.altitude or camera_height(site),
                              hfov=math.radians(args.hfov) if args.hfov else camera_fov(site))
    print(f"segame trial: {site.name}, {len(records.records)} flights recorded, {len(draws)} to fly; {out}",
          file=sys.stderr)
    if draws:
        bar = None
        if not args.quiet:
            from tqdm import tqdm

            bar = tqdm(total=len(draws), unit="flight", file=sys.stderr, dynamic_ncols=True)
        runner = TrialRunner(site, site_path, pairs, out, settings, ros_domain_id=args.ros_domain_id,
                             log=(lambda _line: None) if bar or args.quiet else print)
        runner.simulate({d.scenario for d in draws})
        print(f"segame trial: simulating cameras {', '.join(runner.cameras)}", file=sys.stderr)

        def progress(result) -> None:
            r = result.record
            if bar is not None:
                bar.set_postfix_str(f"{r.scenario} #{r.flight}: {'hit' if r.detected else 'miss'}, "
                                    f"{r.matched}/{r.sightings} matched, {result.wall:.0f} s")
                bar.update(1)

        try:
            fly_pending(runner, records, draws, progress, stopped=stop_on_sigterm().is_set)
        finally:
            runner.close()
            if bar is not None:
                bar.close()
    calibrated = given
    if calibrated is None and not args.no_fit:
        try:
            calibrated = calibrated_model(site, out / "frames.csv", out / "calibrated.yaml")
        except ValueError as exc:
            print(f"segame trial: no calibrated column: {exc}", file=sys.stderr)
    try:
        table = report(site, pairs, records, out, calibrated)
    except ValueError as exc:  # a fit the site schema refuses (e.g. peak_detection at its bound)
        print(f"segame trial: no calibrated column: {' '.join(str(exc).split())}", file=sys.stderr)
        table, calibrated = report(site, pairs, records, out, None), None
    print(table)
    model_file = None if calibrated is None else (args.calibrated or out / "calibrated.yaml")
    write_trial_page(site_path, out, model_file)
    missing = len(pending(records, args.flights, args.seed, args.scenario, max_wind))
    if missing:
        print(f"segame trial: {missing} flights not flown; run the same command again to fly them", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def write_trial_page(site_path: Path, out: Path, model_file: Path | str | None) -> None:
    """DIR/report.html by `segame trial-report` (segame_viewer registers it), with the calibrated column
    of the table (model_file) or none; one line, not a failed trial, when that command is not installed."""
    from segame_planner.cli import main as segame_main

    argv = ["trial-report", str(site_path), str(out)]
    argv += ["--calibrated", str(model_file)] if model_file else ["--no-calibrated"]
    try:
        code = segame_main(argv)
    except SystemExit as exc:  # argparse: no such command (segame_viewer not installed)
        code = exc.code
    if code != 0:
        print(f"segame trial: no report.html (segame trial-report exit {code})", file=sys.stderr)


class Terminated(KeyboardInterrupt):
    """SIGTERM: the trial stops as on Ctrl-C, the flight's facility stopping its nodes in order (a PTZ driver
    sends Stop first); the process would otherwise end at once and leave them running in their own sessions."""


def stop_on_sigterm() -> threading.Event:
    """From now on SIGTERM raises Terminated in the main thread and sets the event returned (inside rclpy's spin
    the exception comes back as a RuntimeError, so the runner asks the event); once it has, further SIGTERMs and
    SIGINTs are ignored so that they do not cut the ordered stop short."""
    import signal

    stop = threading.Event()

    def terminated(signum, frame) -> None:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        stop.set()
        raise Terminated()

    signal.signal(signal.SIGTERM, terminated)
    return stop


def add_trial_parser(sub) -> None:
    p = sub.add_parser("trial", help="fly the four scenarios N times with the simulated facility and score them")
    p.add_argument("site", help="site YAML file, or a bundled site name")
    p.add_argument("--flights", type=int, default=10, help="flights per scenario")
    p.add_argument("--out", required=True, help="folder of the trial (records, frames, table, figure, flights)")
    p.add_argument("--seed", type=int, default=0, help="the trial's seed: each flight's phase, wind and clutter")
    p.add_argument("--width", type=int, default=640, help="[px] the sim's main stream")
    p.add_argument("--height", type=int, default=360, help="[px]")
    p.add_argument("--fps", type=float, default=10.0, help="[1/s]")
    p.add_argument("--startup", type=float, default=45.0, help="[s] from a flight's start to its launch (the first "
                   "flight's; then adapted to what the last ones took)")
    p.add_argument("--calibrated", help="a `segame calibrate-model` output for the calibrated column "
                                        "(default: fitted to this trial's frames.csv)")
    p.add_argument("--no-fit", action="store_true", help="no calibrated column unless --calibrated is given")
    p.add_argument("--hfov", type=float, help="[deg] the sim's camera view (default: the site's directional fov)")
    p.add_argument("--altitude", type=float, help="[m] the drone's (default: the cameras' median mount height: "
                                                   "the sim's cameras are level)")
    p.add_argument("--ros-domain-id", type=int, help="DDS domain of the flights (default: $ROS_DOMAIN_ID, else "
                                                     "one of 101-200)")
    p.add_argument("--scenario", action="append", default=[], help="fly only this scenario, e.g. '(a0,d0)' "
                                                                    "(repeatable; default: all four)")
    p.add_argument("--record", action=argparse.BooleanOptionalAction, default=True,
                   help="each flight's ROS 2 MCAP bag (segame_viewer's recorder), flights/<flight>/flight.mcap: "
                        "the report's maps and timelines and `segame trial-rescore` read them (default: on)")
    p.add_argument("--tracker", action="store_true", help="run segame_tracker's tracker in each flight and score "
                                                           "its tracks (3-D ones against truth)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_trial)
    r = sub.add_parser("trial-rescore", help="score a trial's flights again offline from their MCAP bags")
    r.add_argument("site", help="the trial's site (file or bundled name)")
    r.add_argument("out", help="the trial's folder (records.jsonl, flights/*/flight.mcap)")
    r.set_defaults(func=cmd_rescore)


def cmd_rescore(args: argparse.Namespace) -> int:
    """Each recorded flight's score from its bag beside its live record; exit 1 when one differs."""
    import math

    from segame_planner.cli import resolve_site
    from segame_planner.site import load_site

    from .bag import rescore_flight, scores_agree
    from .flights import flight_mounts, read_flight_plan
    from .run import BAG, flight_folder
    from .trial import RecordFile

    try:
        site = load_site(resolve_site(args.site))
        records = RecordFile(Path(args.out) / "records.jsonl")
    except (ValueError, OSError) as exc:
        print(f"segame trial-rescore: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_BAD_INPUT
    differ = bags = 0
    print("| flight | detected live / bag | sightings | matched | tracks | false | bearing RMS live / bag [deg] |")
    print("|---|---|---|---|---|---|---|")
    for r in records.records:
        folder = flight_folder(Path(args.out), r.scenario, r.flight)
        if not (folder / BAG).exists():
            continue
        mounts = flight_mounts(site, read_flight_plan(folder / "plan.json"))
        bag = rescore_flight(folder / BAG, folder / "plan.json", mounts)
        bags += 1
        same = scores_agree(bag, r)
        differ += not same

        def deg(x):
            return "-" if x is None else f"{math.degrees(x):.4f}"

        print(f"| {r.scenario} #{r.flight}{'' if same else ' DIFFERS'} | {r.detected} / {bag.detected} | "
              f"{r.sightings} / {bag.sightings} | {r.matched} / {bag.matched} | {r.tracks} / {bag.tracks} | "
              f"{r.false_tracks} / {bag.false_tracks} | {deg(r.bearing_rms)} / {deg(bag.bearing_rms)} |")
    print(f"{bags} bags re-scored, {differ} differ from the live records")
    if not bags:
        print("segame trial-rescore: no flight has a bag (flown with --no-record?)", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_FAILED if differ else EXIT_OK
