"""`detector` node: one per camera, turns the camera's video into drone sightings on /segame/sightings.

Video comes from the camera's stream URL (OpenCV's FFmpeg, video_source.py) or a sensor_msgs/Image
topic; the pan at each frame's capture time from the camera's PtzState (pan_history.py); the mount
from the plan (or parameters); the optics from an intrinsics file. Frames are judged on a worker
thread (detector.py), never on the executor. A frame whose pan cannot be placed in time (no fresh
PtzState, a link that is not up) is skipped and counted; nothing is published from it.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from urllib.parse import quote

import cv2
import numpy as np
from geometry_msgs.msg import Point
from rclpy.node import Node
from segame_common.credentials import load_credentials
from segame_common.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher, diagnostic_status
from segame_common.node_main import run_node
from segame_common.parameters import read_only_float, read_only_int, read_only_text
from segame_common.qos import EVENT_QOS, IMAGE_QOS, PLAN_QOS, STATE_QOS
from segame_common.time_conversions import seconds_from_time, time_from_seconds
from segame_msgs.msg import PtzState, SensorMountArray, Sighting, SightingArray
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from .clutter_model import chosen_clutter_model
from .detector import Detector, DetectorConfig, DroneSighting
from .intrinsics import CameraGeometry, load_intrinsics
from .pan_check import PanCheck
from .pan_history import PanHistory
from .tracks import TrackerConfig
from .video_source import Frame, VideoSource, redacted

IMAGE_ENCODINGS = {"bgr8": 3, "rgb8": 3, "mono8": 1}
PAN_VERDICT_PERIOD = 10.0  # [s] between judgements of the pan check (a few hundred ms of CPU each)
STATE_WAIT = 0.6  # [s] longest a frame waits for a PtzState reading after its capture (a loaded driver's gap)


# the tracker's settings a node may set: parameter -> (TrackerConfig field, description, range); the defaults are
# TrackerConfig's
TRACKER_PARAMETERS: dict[str, tuple[str, str, float, float]] = {
    "target_span": ("target_span", "target rotor-to-rotor span [m]", 0.01, 10.0),
    "target_max_speed": ("target_max_speed", "fastest the target flies [m/s]", 0.1, 100.0),
    "target_max_accel": ("target_max_accel", "hardest the target accelerates or turns: with target_max_speed it "
                         "sets how far a track's gate reaches at the range its image gives [m/s^2]", 0.0, 200.0),
    "target_thinnest_span_ratio": ("thinnest_span_ratio", "the target image's equivalent span (sqrt of its blob "
                                   "area) at its thinnest, seen side on, over its rotor-to-rotor span [-]", 0.05, 1.0),
    "min_score": ("min_score", "least score of a track being reported [-]", 0.0, 1.0),
    "acquire_score": ("acquire_score", "score a track holds for acquire_time before its first report [-]", 0.0, 1.0),
    "acquire_time": ("acquire_time", "how long a track holds acquire_score, from its first frames on, before its "
                     "first report [s]", 0.0, 10.0),
    "steady_acquire_time": ("steady_acquire_time", "the hold of a steady track instead: seen in every frame since "
                            "birth, flapping no more than steady_flap and moving at steady_min_rate or faster [s]",
                            0.0, 10.0),
    "steady_flap": ("steady_flap", "most flapping cue of a steady track: the std of ln of its blob's contrast mass "
                    "over peak contrast, or twice that of ln box height / width [-]", 0.0, 10.0),
    "steady_min_rate": ("steady_min_rate", "least angular speed on the sky of a steady track [rad/s]", 0.0, 10.0),
    "max_aspect": ("max_aspect", "a track whose median box is more times taller than wide is not reported [-]",
                   0.5, 100.0),
    "min_span": ("min_span", "a track whose median blob span is no more is not reported [px]", 0.0, 100.0),
    "min_fill": ("min_fill", "a track whose median blob fills less of its box is not reported [-]", 0.0, 1.0),
    "acquire_probability": ("acquire_probability", "with the clutter model: probability a confirmed track reaches in "
                            "acquire_frames successive frames before its first report [-]", 0.0, 1.0),
    "keep_probability": ("keep_probability", "with the clutter model: least probability of a track being reported "
                         "once acquired [-]", 0.0, 1.0),
}


class DetectorNode(Node):
    def __init__(self) -> None:
        super().__init__("detector")
        self._declare()
        p = lambda name: self.get_parameter(name).value  # noqa: E731
        self.camera_id = p("camera_id") or self.get_name()
        self.frame_id = p("frame_id")
        spec = load_intrinsics(p("intrinsics_file"))
        tracker = TrackerConfig(acquire_frames=p("acquire_frames"),
                                **{field: p(name) for name, (field, *_) in TRACKER_PARAMETERS.items()})
        model_file = p("clutter_model_file")
        model = chosen_clutter_model(model_file)
        self.detector = Detector(CameraGeometry.from_file(spec, p("zoom_level")),
                                 DetectorConfig(tracker=tracker, ray_centroid_sigma=p("centroid_sigma"),
                                                ray_centroid_sigma_per_span=p("centroid_sigma_per_span")), model)
        self.history = PanHistory(max_gap=p("max_state_gap"), max_lead=p("max_state_lead"))
        self.pan_check = PanCheck(self.detector.geometry)
        self.pan_problem: tuple[int, str] | None = None  # (level, line) of the last verdict that found one
        self._next_pan_verdict = 0.0
        self._pan_judge: threading.Thread | None = None
        self.latency, self.pan_sigma, self.capture_sigma = p("frame_latency"), p("pan_sigma"), p("capture_time_sigma")
        self.mount: tuple[Point, str] | None = None
        if p("mount_source") == "parameters":
            self.mount = (Point(x=p("mount.x"), y=p("mount.y"), z=p("mount.z")), "")
        elif p("mount_source") != "plan":
            raise ValueError(f"mount_source: {p('mount_source')!r} is not plan | parameters")
        self._lock = threading.Lock()
        self.stats = {"frames": 0, "judged": 0, "no_pan": 0, "sightings": 0, "latency_sum": 0.0, "latency_max": 0.0,
                      "window_frames": 0, "blobs_dropped": 0, "proposals_dropped": 0, "births_refused": 0,
                      "window_over_budget": 0, "changes_skipped": 0, "gated_tests": 0, "aligned_frames": 0,
                      "learnt_s": 0.0, "blobs_cut": 0}
        self._pub = self.create_publisher(SightingArray, "/segame/sightings", EVENT_QOS)
        state_topic = p("state_topic") or f"/segame/ptz/{self.camera_id}/state"
        self.create_subscription(PtzState, state_topic, self._on_state, STATE_QOS)
        self.create_subscription(SensorMountArray, "/segame/plan/mounts", self._on_mounts, PLAN_QOS)
        self._diagnostics = DiagnosticsPublisher(self)
        self._frames = _Slot()
        self.source: VideoSource | None = None
        if p("image_topic"):
            self.create_subscription(Image, p("image_topic"), self._on_image, IMAGE_QOS)
            self._input = f"topic {p('image_topic')}"
        else:
            url = self._video_url(p("video_url"), p("credentials_file"))
            self.source = VideoSource(url, self._now, log=lambda s: self.get_logger().info(s))
            self._input = redacted(url)
        self._stop = threading.Event()
        self._worker = threading.Thread(target=self._work, name="detector", daemon=True)
        self._worker.start()
        if self.source is not None:
            self.source.start()
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"detector {self.camera_id}: video from {self._input}, PtzState from {state_topic}")

    def _declare(self) -> None:
        d, f = read_only_text, read_only_float
        self.declare_parameter("camera_id", "", d("the plan's sensor_id of this camera; '' = this node's name"))
        self.declare_parameter("video_url", "", d("stream URL; {user} and {password} are filled from "
                                                  "credentials_file (Reolink: rtsp://{user}:{password}@HOST:554/"
                                                  "h264Preview_01_main)"))
        self.declare_parameter("credentials_file", "", d("YAML {username, password}, chmod 600; '' = none"))
        self.declare_parameter("image_topic", "", d("read sensor_msgs/Image here instead of video_url"))
        self.declare_parameter("intrinsics_file", "", d("intrinsics YAML (docs/detector.md)"))
        self.declare_parameter("zoom_level", 0, read_only_int("zoom level (index into hfov_by_zoom)", 0, 63))
        self.declare_parameter("state_topic", "", d("PtzState topic; '' = /segame/ptz/<camera_id>/state"))
        self.declare_parameter("frame_latency", 0.1, f("capture to decode delay of the stream [s]", 0.0, 5.0))
        self.declare_parameter("max_state_gap", 1.0, f("longest gap between two PtzState readings a frame is placed in "
                                                       "(the placement states what the gap may hide) [s]", 0.02, 5.0))
        self.declare_parameter("max_state_lead", 0.15, f("furthest past the newest PtzState a frame is placed [s]",
                                                         0.0, 2.0))
        self.declare_parameter("pan_sigma", math.radians(1.0), f("1-sigma of the pan where PtzState carries no "
                                                                 "measured_pan_stddev [rad]", 0.0, 0.5))
        self.declare_parameter("centroid_sigma", DetectorConfig().ray_centroid_sigma, f(
            "1-sigma of a reported centroid against the drone's true image, each axis, at a blob of no extent [px]: "
            "the image's part of each sighting's bearing and elevation sigmas, sqrt(centroid_sigma^2 + "
            "(centroid_sigma_per_span * extent)^2), the extent the blob box's width (bearing) or height "
            "(elevation) (fitted on rendered frames, docs/detector.md)", 0.01, 10.0))
        self.declare_parameter("centroid_sigma_per_span", DetectorConfig().ray_centroid_sigma_per_span, f(
            "growth of a reported centroid's 1-sigma with the blob's extent on that axis [px per px] (see "
            "centroid_sigma)", 0.0, 1.0))
        self.declare_parameter("capture_time_sigma", 0.0, f(
            "1-sigma of a frame's capture time against the PtzState stamps' clock [s]: times the pan rate at "
            "capture, it is part of each sighting's bearing sigma", 0.0, 1.0))
        self.declare_parameter("mount_source", "plan", d("plan (/segame/plan/mounts) | parameters"))
        self.declare_parameter("mount.x", 0.0, f("camera position [m], map frame", -1e6, 1e6))
        self.declare_parameter("mount.y", 0.0, f("camera position [m], map frame", -1e6, 1e6))
        self.declare_parameter("mount.z", 0.0, f("camera height [m]", -1e3, 1e4))
        self.declare_parameter("frame_id", "map", d("frame of the bearings (REP 105)"))
        defaults = TrackerConfig()
        self.declare_parameter("clutter_model_file", "", d("clutter classifier model (JSON, docs/detector.md); "
                                                               "'' = the one shipped, none = the hand-set cues"))
        self.declare_parameter("acquire_frames", defaults.acquire_frames, read_only_int(
            "with the clutter model: successive frames at acquire_probability before a first report", 1, 100))
        for name, (field, description, lo, hi) in TRACKER_PARAMETERS.items():
            self.declare_parameter(name, getattr(defaults, field), f(description, lo, hi))

    def _video_url(self, template: str, credentials_file: str) -> str:
        if not template:
            raise ValueError("video_url: empty (or set image_topic)")
        if "{user}" in template or "{password}" in template:
            if not credentials_file:
                raise ValueError("credentials_file: video_url asks for {user}/{password} and no file is given")
            user, password = load_credentials(credentials_file)
            return template.replace("{user}", quote(user, safe="")).replace("{password}", quote(password, safe=""))
        return template

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_state(self, msg: PtzState) -> None:
        if msg.link_status == PtzState.LINK_UP and msg.measured_valid:
            self.history.add(seconds_from_time(msg.header.stamp), msg.measured_pan, msg.measured_pan_stddev)

    def _on_mounts(self, msg: SensorMountArray) -> None:
        if self.get_parameter("mount_source").value != "plan":
            return
        for mount in msg.mounts:
            if mount.sensor_id == self.camera_id:
                self.mount = (mount.position, msg.plan_id)
                return
        self.get_logger().warning(f"plan {msg.plan_id}: no mount named {self.camera_id!r}; keeping the last one")

    def _on_image(self, msg: Image) -> None:
        channels = IMAGE_ENCODINGS.get(msg.encoding)
        if channels is None or msg.height * msg.width * channels != len(msg.data) or msg.step != msg.width * channels:
            self.get_logger().warning(f"image: encoding {msg.encoding!r} {msg.width}x{msg.height} refused "
                                      "(bgr8, rgb8 or mono8, unpadded)", throttle_duration_sec=10.0)
            return
        image = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.width, channels)
        image = image[..., ::-1] if msg.encoding == "rgb8" else (image[..., 0] if channels == 1 else image)
        self._frames.put(Frame(np.ascontiguousarray(image), self._now(), 0, seconds_from_time(msg.header.stamp)))

    def _work(self) -> None:
        while not self._stop.is_set():
            frame = self.source.take() if self.source is not None else self._frames.take()
            if frame is None:
                time.sleep(0.005)
                continue
            try:
                self._judge(frame)
            except Exception as exc:  # noqa: BLE001 - one bad frame must not end the detector
                self.get_logger().error(f"frame {frame.index}: {type(exc).__name__}: {exc}",
                                        throttle_duration_sec=5.0)

    def _judge(self, frame: Frame) -> None:
        t = frame.captured if frame.captured is not None else frame.received - self.latency
        self._await_reading(t)
        placed = self.history.placed(t)
        yaw = None if placed is None else placed.pan
        pan_sigma = 0.0 if placed is None else \
            math.hypot(placed.sigma or self.pan_sigma, placed.rate * self.capture_sigma)
        result = self.detector.process(frame.image, t, yaw, pan_sigma)
        if yaw is not None:
            self._check_pan(frame.image, t)
        with self._lock:
            self.stats["frames"] += 1
            self.stats["window_frames"] += 1
            self.stats["no_pan" if yaw is None else "judged"] += 1
            w, tw = result.work, result.track_work
            self.stats["blobs_dropped"] += w.blobs_dropped
            self.stats["proposals_dropped"] += tw.measurements_dropped
            self.stats["births_refused"] += tw.births_refused
            self.stats["changes_skipped"] += w.changes_skipped
            self.stats["gated_tests"] += w.gated
            self.stats["blobs_cut"] += w.blobs_cut
            self.stats["aligned_frames"] += w.residual_px > 0
            self.stats["learnt_s"] = self.detector.learnt
            self.stats["window_over_budget"] += bool(w.blobs_dropped or tw.measurements_dropped or tw.births_refused
                                                     or w.changes_skipped)
        if result.sightings and self.mount is not None:
            self._publish(t, yaw, result.sightings)
        latency = self._now() - frame.received
        with self._lock:
            self.stats["latency_sum"] += latency
            self.stats["latency_max"] = max(self.stats["latency_max"], latency)

    def _await_reading(self, t: float) -> None:
        """Wait (on this worker thread) up to STATE_WAIT for a PtzState reading at or after the capture time `t`:
        PtzState is stamped when the pan was read, and a loaded driver reads every 0.2-0.6 s, so a frame judged
        soon after its capture often has no reading after it yet; placed past the newest by more than
        max_state_lead it would be skipped, and its background with it."""
        deadline = time.monotonic() + STATE_WAIT
        while not self._stop.is_set() and time.monotonic() < deadline:
            newest = self.history.newest
            if newest is None or newest >= t:
                return
            time.sleep(0.01)

    def _check_pan(self, image: np.ndarray, t: float) -> None:
        """Feeds the pan check (pan_check.py) and judges it every PAN_VERDICT_PERIOD s on a thread of its own, on
        copies of its pairs and of the pan history: the judgement costs a few hundred ms of CPU, seconds of wall
        time on a loaded machine, which on this worker thread left the detector blind that long."""
        if self.pan_check.geometry is not self.detector.geometry:  # the stream's size is not the intrinsics'
            self.pan_check = PanCheck(self.detector.geometry)
        self.pan_check.add(image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), t)
        now = time.monotonic()
        if now < self._next_pan_verdict or (self._pan_judge is not None and self._pan_judge.is_alive()):
            return
        self._next_pan_verdict = now + PAN_VERDICT_PERIOD
        self._pan_judge = threading.Thread(target=self._judge_pan, name="pan_verdict", daemon=True,
                                           args=(self.pan_check, list(self.pan_check.pairs), self.history.snapshot()))
        self._pan_judge.start()

    def _judge_pan(self, check: PanCheck, pairs: list, history: PanHistory) -> None:
        try:
            verdict = check.verdict(history.at, pairs)
        except Exception as exc:  # noqa: BLE001 - a failed judgement must not end the detector
            self.get_logger().error(f"pan check: {type(exc).__name__}: {exc}", throttle_duration_sec=30.0)
            return
        if verdict is None:
            return
        problem = (ERROR, verdict.error()) if verdict.error() else (WARN, verdict.warning()) if verdict.warning() \
            else None
        if problem != self.pan_problem and problem is not None:
            self.get_logger().error(f"PtzState against the video: {problem[1]}")
        self.pan_problem = problem

    def _publish(self, t: float, yaw: float, sightings: list[DroneSighting]) -> None:
        origin, plan_id = self.mount
        header = Header(stamp=time_from_seconds(t), frame_id=self.frame_id)
        out = [Sighting(header=header, camera_id=self.camera_id, plan_id=plan_id, pan_at_capture=float(yaw),
                        box_x=int(s.box[0]), box_y=int(s.box[1]), box_width=int(s.box[2]), box_height=int(s.box[3]),
                        u=float(s.u), v=float(s.v), score=float(s.score), ray_origin=origin,
                        bearing=float(s.bearing), bearing_stddev=float(s.bearing_sigma), elevation=float(s.elevation),
                        elevation_stddev=float(s.elevation_sigma), track_id=int(s.track_id)) for s in sightings]
        self._pub.publish(SightingArray(header=header, sightings=out))
        with self._lock:
            self.stats["sightings"] += len(out)

    def _publish_diagnostics(self) -> None:
        with self._lock:
            s = dict(self.stats)
            n = max(s["window_frames"], 1)
            self.stats.update(window_frames=0, latency_sum=0.0, latency_max=0.0, window_over_budget=0)
        state = self.source.state if self.source is not None else "topic"
        level, message = OK, f"{state}, {s['window_frames']} frames/s"
        if state in ("connecting", "reconnecting"):
            level, message = ERROR, f"video {state}: {self.source.detail}"
        elif s["window_frames"] == 0:
            level, message = WARN, "no frames in the last second"
        elif self.history.newest is None or self._now() - self.history.newest > 1.0:
            level, message = WARN, "no PtzState with a measured pan: frames are not judged"
        elif self.pan_problem is not None:
            level, message = self.pan_problem[0], f"PtzState against the video: {self.pan_problem[1]}"
        elif self.mount is None:
            level, message = WARN, f"waiting for a plan mount named {self.camera_id!r}: sightings held back"
        elif s["window_over_budget"]:
            level, message = WARN, (f"{s['window_over_budget']} frames over their work budget in the last second "
                                    "(blobs outside track gates left unexamined, least contrasting first): "
                                    "check the pan's sign and lens")
        values = {"fps": s["window_frames"], "latency_mean_s": f"{s['latency_sum'] / n:.4f}",
                  "latency_max_s": f"{s['latency_max']:.4f}", "frames": s["frames"], "skipped_no_pan": s["no_pan"],
                  "sightings": s["sightings"], "stream_state": state, "blobs_dropped": s["blobs_dropped"],
                  "proposals_dropped": s["proposals_dropped"], "births_refused": s["births_refused"],
                  "changes_skipped": s["changes_skipped"], "gated_tests": s["gated_tests"],
                  "aligned_frames": s["aligned_frames"], "background_learnt_s": f"{s['learnt_s']:.2f}",
                  "blobs_cut": s["blobs_cut"]}
        if self.source is not None:
            values.update(dropped=self.source.dropped, unclocked=self.source.unclocked,
                          reconnects=self.source.reconnects)
        self._diagnostics.publish(diagnostic_status(f"segame detector {self.camera_id}", self.camera_id, level,
                                                    message, values))

    def destroy_node(self) -> None:
        self._stop.set()
        if self.source is not None:
            self.source.stop()
        self._worker.join(3.0)
        super().destroy_node()


class _Slot:
    """The newest frame from a topic callback, taken once by the worker."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._frame: Frame | None = None

    def put(self, frame: Frame) -> None:
        with self._lock:
            self._frame = frame

    def take(self) -> Frame | None:
        with self._lock:
            frame, self._frame = self._frame, None
        return frame


def main(args: list[str] | None = None) -> None:
    try:
        run_node(DetectorNode, args=args)
    except ValueError as exc:  # LoadError, SchemaError, CredentialsError and bad parameters: one line, no traceback
        print(f"detector: {exc}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
