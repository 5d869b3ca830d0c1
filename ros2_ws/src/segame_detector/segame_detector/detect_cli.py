"""`segame detect`: the detector's pipeline on a recording and its pan log, for re-scoring a field day.

    segame detect VIDEO --pan-log PAN.csv --intrinsics FILE --out sightings.csv
                  [--annotated out.mp4] [--video-start S] [--fps F] [--truth truth.csv]

Frame k of VIDEO is taken at time video_start + (its presentation time, or k / fps when the
container has none) on the pan log's clock. The pan log (CSV, header row) has columns `time_s`
[s] and `pan_rad` [rad, map frame, CCW from +x]: PtzState.measured_pan against header.stamp, as a
bag of the driver's state gives it. The sightings CSV (columns in SIGHTING_COLUMNS) and both file
formats are documented in docs/detector.md. Errors are one line naming the file and field.

`segame` finds this subcommand through the `segame.commands` entry point and calls
`add_detect_parser` for every `segame --help`: OpenCV and the detector are imported only when a
recording is run.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import time
from pathlib import Path

from .cli_errors import reporting
from .pan_history import PanHistory

SIGHTING_COLUMNS = ("time_s", "frame", "track_id", "bearing_rad", "elevation_rad", "bearing_sigma_rad",
                    "elevation_sigma_rad", "u_px", "v_px", "box_x", "box_y", "box_w", "box_h", "score")
MAX_PAN_ROWS = 10_000_000
MAX_PAN_LOG_BYTES = 64 * 1024 * 1024  # a day of PtzState at 10 Hz is about 30 MB
PAN_CHECK_FRAMES = 150  # [frames] read before the run to check the pan log against the image's motion


class DetectInputError(ValueError):
    pass


def read_pan_log(path: str) -> PanHistory:
    from segame_common.bounded_load import read_bounded  # yaml: not for `segame --help`, which loads this module

    history = PanHistory(max_gap=0.5, max_lead=0.15, keep=math.inf)
    raw = read_bounded(path, f"--pan-log {path}", MAX_PAN_LOG_BYTES)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise DetectInputError(f"{path}: not UTF-8 text (a CSV with columns time_s, pan_rad)") from None
    reader = csv.DictReader(io.StringIO(text, newline=""))
    try:
        if not reader.fieldnames or not {"time_s", "pan_rad"} <= set(reader.fieldnames):
            raise DetectInputError(f"{path}: header must name time_s and pan_rad, got {reader.fieldnames}")
        for i, row in enumerate(reader, start=2):
            if i > MAX_PAN_ROWS:
                raise DetectInputError(f"{path}: more than {MAX_PAN_ROWS} rows")
            try:
                time_s, pan = float(row["time_s"]), float(row["pan_rad"])
            except (TypeError, ValueError):
                raise DetectInputError(f"{path}:{i}: time_s and pan_rad must be numbers") from None
            if not (math.isfinite(time_s) and math.isfinite(pan)):
                raise DetectInputError(f"{path}:{i}: time_s and pan_rad must be finite")
            history.add(time_s, pan)
    except csv.Error as exc:
        raise DetectInputError(f"{path}:{reader.line_num}: {exc}") from None
    if history.newest is None:
        raise DetectInputError(f"{path}: no readings")
    return history


class BudgetTally:
    """What the per-frame budgets dropped over a run (detector.FrameResult's work counters)."""

    def __init__(self) -> None:
        self.frames_over = self.blobs = self.proposals = self.births = self.changes = 0

    def add(self, result) -> None:
        w, t = result.work, result.track_work
        dropped = (w.blobs_dropped, t.measurements_dropped, t.births_refused, w.changes_skipped)
        self.frames_over += any(dropped)
        self.blobs += w.blobs_dropped
        self.proposals += t.measurements_dropped
        self.births += t.births_refused
        self.changes += w.changes_skipped

    def __str__(self) -> str:
        if not self.frames_over:
            return "no frame over its budget"
        return (f"{self.frames_over} frames over their budget (dropped: {self.blobs} blobs unexamined, least "
                f"contrasting first; {self.changes} changes unsearched, largest first; {self.proposals} proposals "
                f"untracked; {self.births} tracks not started)")


def annotate(image, sightings) -> None:
    import cv2

    for s in sightings:
        x, y, w, h = s.box
        cv2.rectangle(image, (x - 3, y - 3), (x + w + 2, y + h + 2), (0, 0, 255), 1)
        cv2.putText(image, f"{s.track_id} {s.score:.2f}", (x, max(y - 6, 8)), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                    (0, 0, 255), 1, cv2.LINE_AA)


def check_arguments(args: argparse.Namespace) -> None:
    """Numbers and paths that are wrong before any file is read: one line naming the option."""
    if not math.isfinite(args.video_start):
        raise DetectInputError(f"--video-start: {args.video_start} is not a finite time [s]")
    if not (math.isfinite(args.fps) and 0.0 <= args.fps <= 1000.0):
        raise DetectInputError(f"--fps: {args.fps} is not a frame rate in [0, 1000] (0: the container's)")
    for option, path in (("--out", args.out), ("--annotated", args.annotated)):
        if path and not Path(path).resolve().parent.is_dir():
            raise DetectInputError(f"{option}: the folder of {path} does not exist")


class Recording:
    """The video and each frame's time on the pan log's clock: video_start + its presentation time (k / fps where
    the container gives none)."""

    def __init__(self, path: str, video_start: float, fps: float) -> None:
        import cv2

        if not Path(path).is_file():
            raise DetectInputError(f"{path}: no such file")
        self.path, self.video_start = path, video_start
        self._cap = cv2.VideoCapture(path, cv2.CAP_FFMPEG)
        if not self._cap.isOpened():
            raise DetectInputError(f"{path}: not a video OpenCV's FFmpeg can read")
        self.fps = fps or self._cap.get(cv2.CAP_PROP_FPS) or 15.0
        self.frame_count = int(max(self._cap.get(cv2.CAP_PROP_FRAME_COUNT), 0))

    def frames(self):
        """(index, time [s], image) until the end."""
        import cv2

        k = 0
        while True:
            ok, image = self._cap.read()
            if not ok:
                return
            pts = self._cap.get(cv2.CAP_PROP_POS_MSEC)
            yield k, self.video_start + (pts / 1000.0 if pts > 0 or k == 0 else k / self.fps), image
            k += 1

    def release(self) -> None:
        self._cap.release()


def check_pan_log(recording: Recording, history: PanHistory, geometry) -> str | None:
    """Registers the first PAN_CHECK_FRAMES frames against the log (pan_check.py): a contradiction raises
    DetectInputError; a likely clock offset is returned as a warning line."""
    import cv2

    from .pan_check import PanCheck

    check = PanCheck(geometry)
    for k, t, image in recording.frames():
        if k >= PAN_CHECK_FRAMES:
            break
        check.add(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), t)
    verdict = check.verdict(history.at)
    if verdict is None:
        return None
    if verdict.error():
        raise DetectInputError(f"{recording.path} against --pan-log: {verdict.error()} (--no-pan-check to run anyway)")
    return verdict.warning()


class Progress:
    """Frames done, frame rate and sightings so far, to stderr: a tqdm bar on a terminal, else a line every
    `every` seconds (0: none)."""

    def __init__(self, total: int, every: float) -> None:
        self.every, self.total = every, total
        self.start = self._last = time.monotonic()
        self._bar = None
        if every > 0 and sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total or None, unit="frame", file=sys.stderr)

    def update(self, frames: int, sightings: int) -> None:
        if self._bar is not None:
            self._bar.update(1)
            self._bar.set_postfix(sightings=sightings, refresh=False)
            return
        now = time.monotonic()
        if self.every > 0 and now - self._last >= self.every:
            self._last = now
            of = f"/{self.total}" if self.total else ""
            print(f"detect: {frames}{of} frames, {frames / max(now - self.start, 1e-9):.1f} fps, {sightings} "
                  "sightings so far", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def run(args: argparse.Namespace) -> int:
    import cv2

    from .clutter_model import chosen_clutter_model
    from .detector import Detector
    from .intrinsics import CameraGeometry, load_intrinsics
    from .scoring import read_truth, score
    from .video_source import quiet_opencv

    quiet_opencv()
    check_arguments(args)
    history = read_pan_log(args.pan_log)
    spec = load_intrinsics(args.intrinsics)
    geometry = CameraGeometry.from_file(spec, args.zoom)
    truth = read_truth(args.truth) if args.truth else None
    recording = Recording(args.video, args.video_start, args.fps)
    warning = None if args.no_pan_check else check_pan_log(recording, history, geometry)
    if warning:
        print(f"segame: warning: {warning}", file=sys.stderr)
    recording.release()
    recording = Recording(args.video, args.video_start, args.fps)
    model = chosen_clutter_model(args.clutter_model)
    detector = Detector(geometry, clutter_model=model)
    writer, frames, placed, count = None, 0, 0, 0
    budget = BudgetTally()
    scored = []  # (time, track, bearing, u, v) for --truth
    progress = Progress(recording.frame_count, args.progress)
    with open(args.out, "w", newline="") as out:
        table = csv.writer(out)
        table.writerow(SIGHTING_COLUMNS)
        for k, t, image in recording.frames():
            yaw = history.at(t)
            result = detector.process(image, t, yaw)
            placed += yaw is not None
            budget.add(result)
            for s in result.sightings:
                table.writerow([f"{t:.6f}", k, s.track_id, f"{s.bearing:.7f}", f"{s.elevation:.7f}",
                                f"{s.bearing_sigma:.7f}", f"{s.elevation_sigma:.7f}", f"{s.u:.2f}", f"{s.v:.2f}",
                                *s.box, f"{s.score:.3f}"])
            count += len(result.sightings)
            scored += [(t, s.track_id, s.bearing, s.u, s.v) for s in result.sightings]
            if args.annotated:
                if writer is None:
                    writer = cv2.VideoWriter(args.annotated, cv2.VideoWriter_fourcc(*"mp4v"), recording.fps,
                                             (image.shape[1], image.shape[0]))
                annotate(image, result.sightings)
                writer.write(image)
            frames += 1
            progress.update(frames, count)
    progress.close()
    recording.release()
    if writer is not None:
        writer.release()
    print(f"{frames} frames, {placed} placed in the pan log, {count} sightings -> {args.out}; {budget}")
    if truth is not None:
        print(f"against {args.truth}: {score(truth, scored)}")
    return 0


def add_detect_parser(sub) -> None:
    d = sub.add_parser("detect", help="run the drone detector on a recording and its pan log")
    d.add_argument("video", help="recording (anything OpenCV's FFmpeg reads)")
    d.add_argument("--pan-log", required=True, help="CSV with columns time_s [s] and pan_rad [rad]: the camera's "
                   "pan in the map frame, counter-clockwise from +x seen from above (REP 103), as PtzState's "
                   "measured_pan; checked against the video's own motion on its first frames")
    d.add_argument("--intrinsics", required=True, help="intrinsics YAML (docs/detector.md)")
    d.add_argument("--zoom", type=int, default=0, help="zoom level of the recording (index into hfov_by_zoom)")
    d.add_argument("--out", required=True, help="sightings CSV to write")
    d.add_argument("--annotated", help="write the video with the sightings drawn (MPEG-4)")
    d.add_argument("--video-start", type=float, default=0.0, help="time of the first frame on the pan log's clock [s]")
    d.add_argument("--fps", type=float, default=0.0, help="frame rate when the container's is missing or wrong")
    d.add_argument("--truth", help="score the sightings against this truth CSV (time_s, bearing_rad, "
                   "elevation_rad, u_px, v_px, span_px, in_view; docs/detector.md)")
    d.add_argument("--clutter-model", default="", metavar="FILE", help="clutter classifier model (JSON; '', the "
                   "default: the one shipped with segame_detector; none: the hand-set track cues)")
    d.add_argument("--no-pan-check", action="store_true", help="skip checking the pan log against the video")
    d.add_argument("--progress", type=float, default=10.0, metavar="SECONDS",
                   help="progress to stderr: a bar on a terminal, else a line every SECONDS (0: none)")
    d.set_defaults(func=run_reporting)


def run_reporting(args: argparse.Namespace) -> int:
    """`run`, with a recording, pan log or intrinsics file the detector refuses told in one line (exit 2)."""
    return reporting(run, args)
