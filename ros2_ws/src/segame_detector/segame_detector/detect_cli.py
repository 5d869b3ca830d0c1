"""`segame detect`: the detector's pipeline on a recording and its pan log, for re-scoring a field day.

    segame detect VIDEO --pan-log PAN.csv --intrinsics FILE --out sightings.csv
                  [--annotated out.mp4] [--video-start S] [--fps F]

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
import math
import sys
from pathlib import Path

from .pan_history import PanHistory

SIGHTING_COLUMNS = ("time_s", "frame", "track_id", "bearing_rad", "elevation_rad", "bearing_sigma_rad",
                    "elevation_sigma_rad", "u_px", "v_px", "box_x", "box_y", "box_w", "box_h", "score")
MAX_PAN_ROWS = 10_000_000
EXIT_BAD_INPUT = 2  # the `segame` CLI's code for an input it refuses


class DetectInputError(ValueError):
    pass


def read_pan_log(path: str) -> PanHistory:
    history = PanHistory(max_gap=0.5, max_lead=0.15, keep=math.inf)
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            if not reader.fieldnames or not {"time_s", "pan_rad"} <= set(reader.fieldnames):
                raise DetectInputError(f"{path}: header must name time_s and pan_rad, got {reader.fieldnames}")
            for i, row in enumerate(reader, start=2):
                if i > MAX_PAN_ROWS:
                    raise DetectInputError(f"{path}: more than {MAX_PAN_ROWS} rows")
                try:
                    history.add(float(row["time_s"]), float(row["pan_rad"]))
                except (TypeError, ValueError):
                    raise DetectInputError(f"{path}:{i}: time_s and pan_rad must be numbers") from None
    except OSError as exc:
        raise DetectInputError(f"{path}: {exc.strerror}") from None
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


def run(args: argparse.Namespace) -> int:
    import cv2

    from .detector import Detector
    from .intrinsics import CameraGeometry, load_intrinsics
    from .video_source import quiet_opencv

    quiet_opencv()
    history = read_pan_log(args.pan_log)
    spec = load_intrinsics(args.intrinsics)
    if not Path(args.video).is_file():
        raise DetectInputError(f"{args.video}: no such file")
    cap = cv2.VideoCapture(args.video, cv2.CAP_FFMPEG)
    if not cap.isOpened():
        raise DetectInputError(f"{args.video}: not a video OpenCV's FFmpeg can read")
    detector = Detector(CameraGeometry.from_file(spec, args.zoom))
    fps = args.fps or cap.get(cv2.CAP_PROP_FPS) or 15.0
    writer, frames, placed, count = None, 0, 0, 0
    budget = BudgetTally()
    with open(args.out, "w", newline="") as out:
        table = csv.writer(out)
        table.writerow(SIGHTING_COLUMNS)
        while True:
            ok, image = cap.read()
            if not ok:
                break
            pts = cap.get(cv2.CAP_PROP_POS_MSEC)
            t = args.video_start + (pts / 1000.0 if pts > 0 or frames == 0 else frames / fps)
            yaw = history.at(t)
            result = detector.process(image, t, yaw)
            placed += yaw is not None
            budget.add(result)
            for s in result.sightings:
                table.writerow([f"{t:.6f}", frames, s.track_id, f"{s.bearing:.7f}", f"{s.elevation:.7f}",
                                f"{s.bearing_sigma:.7f}", f"{s.elevation_sigma:.7f}", f"{s.u:.2f}", f"{s.v:.2f}",
                                *s.box, f"{s.score:.3f}"])
            count += len(result.sightings)
            if args.annotated:
                if writer is None:
                    writer = cv2.VideoWriter(args.annotated, cv2.VideoWriter_fourcc(*"mp4v"), fps,
                                             (image.shape[1], image.shape[0]))
                annotate(image, result.sightings)
                writer.write(image)
            frames += 1
    cap.release()
    if writer is not None:
        writer.release()
    print(f"{frames} frames, {placed} placed in the pan log, {count} sightings -> {args.out}; {budget}")
    return 0


def add_detect_parser(sub) -> None:
    d = sub.add_parser("detect", help="run the drone detector on a recording and its pan log")
    d.add_argument("video", help="recording (anything OpenCV's FFmpeg reads)")
    d.add_argument("--pan-log", required=True, help="CSV with columns time_s [s], pan_rad [rad, map frame]")
    d.add_argument("--intrinsics", required=True, help="intrinsics YAML (docs/detector.md)")
    d.add_argument("--zoom", type=int, default=0, help="zoom level of the recording (index into hfov_by_zoom)")
    d.add_argument("--out", required=True, help="sightings CSV to write")
    d.add_argument("--annotated", help="write the video with the sightings drawn (MPEG-4)")
    d.add_argument("--video-start", type=float, default=0.0, help="time of the first frame on the pan log's clock [s]")
    d.add_argument("--fps", type=float, default=0.0, help="frame rate when the container's is missing or wrong")
    d.set_defaults(func=run_reporting)


def run_reporting(args: argparse.Namespace) -> int:
    """`run`, with a recording, pan log or intrinsics file the detector refuses told in one line (exit 2)."""
    try:
        return run(args)
    except ValueError as exc:
        print(f"segame: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
