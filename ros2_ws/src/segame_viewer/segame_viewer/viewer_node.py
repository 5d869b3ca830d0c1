"""`viewer` node: the facility live in Foxglove, over foxglove-sdk's WebSocket server.

Scene channels (foxglove.SceneUpdate, protobuf) under /viewer/: site (buildings, map edge, from the
`site_file` parameter), plan (mounts, sweep limits, the predicted attacker path), wedges (each camera's
FOV at its live pan from /segame/ptz/<camera>/state), sightings (rays from the camera's mount), tracks
(ellipsoids of /segame/tracks), truth (the drone). Each camera's video, when /segame/sim/<camera>/image
is published, as /viewer/<camera>/image (foxglove.CompressedImage, JPEG). /diagnostics is forwarded as
it is (CDR, ros2msg schema) for Foxglove's diagnostics panels. A WebSocket client sees only what is
logged after it subscribes, so the site and the plan are logged again every second.
"""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import cv2
import foxglove
import numpy as np
from ament_index_python.packages import get_package_share_directory
from diagnostic_msgs.msg import DiagnosticArray
from foxglove.channels import CompressedImageChannel, SceneUpdateChannel
from foxglove.messages import CompressedImage, SceneUpdate
from nav_msgs.msg import Odometry
from rclpy.node import Node
from segame_common.diagnostics import DIAGNOSTICS_TOPIC, OK, WARN, DiagnosticsPublisher, diagnostic_status
from segame_common.node_main import run_node
from segame_common.parameters import declare_settings, read_settings
from segame_common.qos import EVENT_QOS, IMAGE_QOS, PLAN_QOS, STATE_QOS
from segame_common.time_conversions import seconds_from_time
from segame_msgs.msg import AttackerPath, FusedTrackArray, PtzState, SensorMountArray, SightingArray
from sensor_msgs.msg import Image

from . import scene
from .config import ViewerConfig
from .conversions import mounts_from_plan, ray_from_sighting, tracks_from_msg, waypoints_from_path
from .message_definitions import ros2msg_definition
from .site import load_site_view

PROBLEM_LOG_PERIOD = 5.0  # [s] at most one line per refused-input kind this often
SCENE_TOPICS = ("site", "plan", "wedges", "sightings", "tracks", "truth")
IMAGE_ENCODINGS = {"bgr8": None, "rgb8": cv2.COLOR_RGB2BGR, "mono8": None}


def share_dir(package: str) -> Path:
    return Path(get_package_share_directory(package))


class ViewerNode(Node):
    def __init__(self) -> None:
        super().__init__("viewer")
        self._declare()
        self.config = cfg = read_settings(self, ViewerConfig)
        self.site = load_site_view(cfg.site_file) if cfg.site_file else None
        self._lock = threading.Lock()
        self._mounts: dict[str, scene.MountView] = {}
        self._mount_entities: list = []
        self._path_entities: list = []
        self._plan_id = ""
        self._last_wedge: dict[str, float] = {}
        self._last_image: dict[str, float] = {}
        self._last_logged: dict[str, float] = {}
        self.counts = {"plans": 0, "wedges": 0, "sightings": 0, "tracks": 0, "truth": 0, "images": 0, "refused": 0}
        self.scene = {name: SceneUpdateChannel(f"/viewer/{name}") for name in SCENE_TOPICS}
        self._images: dict[str, CompressedImageChannel] = {}
        schema = foxglove.Schema(name="diagnostic_msgs/msg/DiagnosticArray", encoding="ros2msg",
                                 data=ros2msg_definition("diagnostic_msgs/msg/DiagnosticArray", share_dir).encode())
        self._diagnostics_channel = foxglove.Channel(DIAGNOSTICS_TOPIC, message_encoding="cdr", schema=schema)
        try:
            self.server = foxglove.start_server(name="segame", host=cfg.host, port=cfg.port)
        except Exception as exc:  # the SDK's own error type; a configuration error here
            raise OSError(f"host/port: cannot serve on {cfg.host}:{cfg.port}: {exc}") from None
        self.create_subscription(SensorMountArray, "/segame/plan/mounts", self._on_mounts, PLAN_QOS)
        self.create_subscription(AttackerPath, "/segame/plan/attacker_path", self._on_path, PLAN_QOS)
        self.create_subscription(SightingArray, "/segame/sightings", self._on_sightings, EVENT_QOS)
        self.create_subscription(FusedTrackArray, "/segame/tracks", self._on_tracks, STATE_QOS)
        self.create_subscription(Odometry, cfg.truth_topic, self._on_truth, STATE_QOS)
        self.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._diagnostics_channel.log, 10, raw=True)
        self._diagnostics = DiagnosticsPublisher(self)
        self.create_timer(1.0, self._republish_static)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"viewer: serving ws://{cfg.host}:{self.server.port}")

    def _declare(self) -> None:
        declare_settings(self, ViewerConfig)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _refuse(self, kind: str, text: str) -> None:
        self.counts["refused"] += 1
        t = time.monotonic()
        if t - self._last_logged.get(kind, -math.inf) >= PROBLEM_LOG_PERIOD:
            self._last_logged[kind] = t
            self.get_logger().warning(text)

    def _republish_static(self) -> None:
        t = self._now()
        if self.site is not None:
            self.scene["site"].log(SceneUpdate(entities=scene.site_entities(self.site, t)))
        with self._lock:
            entities = self._mount_entities + self._path_entities
        if entities:
            self.scene["plan"].log(SceneUpdate(entities=entities))

    def _on_mounts(self, msg: SensorMountArray) -> None:
        try:
            mounts = mounts_from_plan(msg)
        except ValueError as exc:
            self._refuse("plan", f"plan {msg.plan_id!r}: {exc}; keeping plan {self._plan_id!r}")
            return
        t = self._now()
        with self._lock:
            new = [m for m in mounts if m.id not in self._mounts]
            self._mounts = {m.id: m for m in mounts}
            self._mount_entities = scene.mount_entities(mounts, self.config.frame_id, t)
            self._plan_id = msg.plan_id
        for m in new:  # subscriptions are kept for cameras a later plan drops: they cost nothing idle
            self.create_subscription(PtzState, f"/segame/ptz/{m.id}/state", self._on_ptz_state, STATE_QOS)
            self.create_subscription(Image, f"/segame/sim/{m.id}/image",
                                     lambda image, camera=m.id: self._on_image(camera, image), IMAGE_QOS)
        self.counts["plans"] += 1
        self.get_logger().info(f"plan {msg.plan_id}: {len(mounts)} mounts")
        self._republish_static()

    def _on_path(self, msg: AttackerPath) -> None:
        try:
            waypoints = waypoints_from_path(msg)
        except ValueError as exc:
            self._refuse("path", f"attacker path of plan {msg.plan_id!r}: {exc}")
            return
        entity = scene.path_entity(waypoints, self.config.frame_id, self._now())
        with self._lock:
            self._path_entities = [entity]
        self._republish_static()

    def _on_ptz_state(self, msg: PtzState) -> None:
        mount = self._mounts.get(msg.camera_id)
        pan = msg.measured_pan if msg.measured_valid else msg.commanded_pan
        if mount is None or not mount.directional:
            return
        if not math.isfinite(pan):
            self._refuse("pan", f"PtzState of {msg.camera_id!r}: measured_pan/commanded_pan is not finite")
            return
        t = seconds_from_time(msg.header.stamp)
        if t - self._last_wedge.get(msg.camera_id, -math.inf) < 1.0 / self.config.wedge_rate:
            return
        self._last_wedge[msg.camera_id] = t
        self.scene["wedges"].log(SceneUpdate(entities=[scene.wedge_entity(mount, pan, self.config.frame_id, t)]))
        self.counts["wedges"] += 1

    def _on_sightings(self, msg: SightingArray) -> None:
        entities = []
        for s in msg.sightings:
            try:
                ray = ray_from_sighting(s)
            except ValueError as exc:
                self._refuse("sighting", str(exc))
                continue
            entities.append(scene.sighting_entity(ray, self.config.ray_length, self.config.frame_id,
                                                  seconds_from_time(s.header.stamp), self.config.sighting_lifetime))
        if entities:
            self.scene["sightings"].log(SceneUpdate(entities=entities))
            self.counts["sightings"] += len(entities)

    def _on_tracks(self, msg: FusedTrackArray) -> None:
        try:
            tracks = tracks_from_msg(msg)
        except ValueError as exc:
            self._refuse("tracks", f"/segame/tracks: {exc}")
            return
        t = seconds_from_time(msg.header.stamp)
        deletions = [foxglove.messages.SceneEntityDeletion(
            timestamp=scene.stamp(t), type=foxglove.messages.SceneEntityDeletionType.MatchingId, id=f"track/{i}")
            for i in msg.ended]
        self.scene["tracks"].log(SceneUpdate(deletions=deletions, entities=scene.track_entities(
            tracks, self.config.ray_length, self.config.frame_id, t)))
        self.counts["tracks"] += 1

    def _on_truth(self, msg: Odometry) -> None:
        p = msg.pose.pose.position
        if not all(map(math.isfinite, (p.x, p.y, p.z))):
            self._refuse("truth", f"{self.config.truth_topic}: pose.pose.position is not finite")
            return
        t = seconds_from_time(msg.header.stamp)
        self.scene["truth"].log(SceneUpdate(entities=[scene.truth_entity((p.x, p.y, p.z), self.config.frame_id, t)]))
        self.counts["truth"] += 1

    def _on_image(self, camera: str, msg: Image) -> None:
        t = seconds_from_time(msg.header.stamp)
        if t - self._last_image.get(camera, -math.inf) < 1.0 / self.config.image_rate:
            return
        if msg.encoding not in IMAGE_ENCODINGS:
            self._refuse("image", f"/segame/sim/{camera}/image: encoding {msg.encoding!r} is not one of "
                                  f"{sorted(IMAGE_ENCODINGS)}")
            return
        channels = 1 if msg.encoding == "mono8" else 3
        if msg.step != msg.width * channels or len(msg.data) != msg.step * msg.height:
            self._refuse("image", f"/segame/sim/{camera}/image: step/data do not match {msg.width}x{msg.height}")
            return
        self._last_image[camera] = t
        pixels = np.frombuffer(msg.data, dtype=np.uint8).reshape(msg.height, msg.width, channels)
        if IMAGE_ENCODINGS[msg.encoding] is not None:
            pixels = cv2.cvtColor(pixels, IMAGE_ENCODINGS[msg.encoding])
        ok, jpeg = cv2.imencode(".jpg", pixels, [cv2.IMWRITE_JPEG_QUALITY, self.config.jpeg_quality])
        if not ok:
            self._refuse("image", f"/segame/sim/{camera}/image: JPEG encoding failed")
            return
        channel = self._images.get(camera)
        if channel is None:
            channel = self._images[camera] = CompressedImageChannel(f"/viewer/{camera}/image")
        channel.log(CompressedImage(timestamp=scene.stamp(t), frame_id=f"{camera}_optical", data=jpeg.tobytes(),
                                    format="jpeg"))
        self.counts["images"] += 1

    def _publish_diagnostics(self) -> None:
        level, message = (OK, f"plan {self._plan_id}, {len(self._mounts)} cameras") if self._plan_id else \
            (WARN, "no plan yet")
        values = {"port": self.server.port, "plan_id": self._plan_id, **self.counts}
        self._diagnostics.publish(diagnostic_status("segame/viewer", self.get_name(), level, message, values))

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(args=None) -> None:
    run_node(ViewerNode, threads=2, args=args)


if __name__ == "__main__":
    main()
