"""`recorder` node: the given topics into one ROS 2 MCAP bag (recording.py), as the CDR bytes DDS delivers.

Topics are found in the ROS graph every `discovery_period` (shell patterns match any topic); each is
subscribed with the QoS its publishers offer (transient local if any publisher latches, best effort if
any publisher is), so a latched plan published before the recorder started is still recorded. The file's
summary is written when the node stops (SIGINT/SIGTERM through node_main), after the messages still queued
in its subscriptions; a bag whose recorder was killed keeps its chunks, which `mcap recover` restores.

rclpy's executor hands a subscription one message per wake-up, and on a loaded machine the recorder wakes
fewer times a second than the sim's truth arrives (50 Hz): each callback therefore writes every message
queued on its topic, so no topic's queue grows beside the others. Each message is logged at the instant
DDS received it and published at its writer's source timestamp.
"""

from __future__ import annotations

import fnmatch
import functools
import importlib
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from segame_common.diagnostics import OK, WARN, DiagnosticsPublisher, diagnostic_status
from segame_common.node_main import run_node
from segame_common.parameters import declare_settings, read_settings

from .config import RecorderConfig
from .message_definitions import ros2msg_definition
from .recording import BagWriter

# Per-topic queue of a subscription: what the recorder may fall behind by before DDS drops the oldest (a
# reliable KEEP_LAST reader overwrites, unseen). 1000 holds 20 s of the sim's 50 Hz truth, for a recorder
# descheduled seconds on a loaded machine; a camera frame is 0.7-2.8 MB, so image topics keep a few.
DEPTH = 1000
IMAGE_DEPTH = 4
IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
# rosbag2's QoS YAML (enums as integers: reliability 1 reliable / 2 best effort, durability 1 transient local
# / 2 volatile, history 1 keep last); durations "infinite" as rmw spells them.
INFINITE = "{sec: 2147483647, nsec: 4294967295}"


def qos_yaml(qos: QoSProfile) -> str:
    reliability = 2 if qos.reliability == ReliabilityPolicy.BEST_EFFORT else 1
    durability = 1 if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL else 2
    return (f"- history: 1\n  depth: {qos.depth}\n  reliability: {reliability}\n  durability: {durability}\n"
            f"  deadline: {INFINITE}\n  lifespan: {INFINITE}\n  liveliness: 1\n"
            f"  liveliness_lease_duration: {INFINITE}\n  avoid_ros_namespace_conventions: false\n")


def message_class(type_name: str) -> type:
    """The Python class of "pkg/msg/Type" (rosidl_runtime_py is not on PyPI)."""
    package, kind, name = type_name.split("/")
    if kind != "msg":
        raise ValueError(f"{type_name}: not a message type")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def share_dir(package: str) -> Path:
    return Path(get_package_share_directory(package))


class RecorderNode(Node):
    def __init__(self, **node_options) -> None:
        """`node_options`: rclpy Node's keyword arguments (a context, parameter overrides)."""
        super().__init__("recorder", **node_options)
        self._declare()
        self.config = cfg = read_settings(self, RecorderConfig)
        Path(cfg.output).parent.mkdir(parents=True, exist_ok=True)
        self.bag = BagWriter(cfg.output, lambda t: ros2msg_definition(t, share_dir), int(cfg.max_megabytes * 1e6))
        self._refused: set[str] = set()
        self._recorded: dict[str, Subscription] = {}
        self._diagnostics = DiagnosticsPublisher(self)
        self.create_timer(cfg.discovery_period, self._discover)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"recorder: writing {cfg.output}, topics {', '.join(cfg.topics)}")

    def _declare(self) -> None:
        declare_settings(self, RecorderConfig)

    def _wanted(self, topic: str) -> bool:
        return any(fnmatch.fnmatchcase(topic, pattern) for pattern in self.config.topics)

    def _qos(self, topic: str, type_name: str) -> QoSProfile:
        offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
        latched = any(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
        best_effort = any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in offered)
        depth = IMAGE_DEPTH if type_name in IMAGE_TYPES else DEPTH
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                          reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)

    def _discover(self) -> None:
        recorded = set(self.bag.topics())
        for topic, types in self.get_topic_names_and_types():
            if topic in recorded or topic in self._refused or not self._wanted(topic):
                continue
            if not self.get_publishers_info_by_topic(topic):
                continue  # only subscribers so far: the publishers' QoS is not known yet
            type_name = types[0]
            try:
                msg_type = message_class(type_name)
                qos = self._qos(topic, type_name)
                self.bag.add_topic(topic, type_name, qos_yaml(qos))
            except (OSError, ValueError, AttributeError, ModuleNotFoundError) as exc:
                self._refused.add(topic)
                self.get_logger().error(f"{topic}: type {type_name} cannot be recorded: {exc}")
                continue
            self._recorded[topic] = self.create_subscription(
                msg_type, topic, functools.partial(self._on_message, topic), qos, raw=True)
            self.get_logger().info(f"recording {topic} ({type_name})")

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        self._write(topic, data, info)
        self._write_queued(topic)

    def _write_queued(self, topic: str) -> int:
        """Write the messages queued on `topic`'s subscription (at most its depth: a publisher faster than the
        disk cannot hold this callback for ever); how many. Called from the topic's callback (its callback group
        runs one at a time) or at the stop, after node_main has waited for the callbacks in flight."""
        subscription = self._recorded[topic]
        taken = 0
        with subscription.handle:
            while taken < subscription.qos_profile.depth:
                message = subscription.handle.take_message(subscription.msg_type, True)
                if message is None:
                    break
                self._write(topic, *message)
                taken += 1
        return taken

    def _write(self, topic: str, data: bytes, info: dict) -> None:
        received = info.get("received_timestamp") or self.get_clock().now().nanoseconds
        written = self.bag.write(topic, data, received, info.get("source_timestamp") or received)
        if not written and self.bag.dropped == 1:
            self.get_logger().warning(f"{self.config.output}: max_megabytes {self.config.max_megabytes} reached; "
                                      "later messages are dropped")

    def _publish_diagnostics(self) -> None:
        full = self.bag.dropped > 0
        level, message = (WARN, "size cap reached: dropping") if full else (OK, f"{self.bag.messages} messages")
        values = {"output": self.config.output, "topics": len(self.bag.topics()), "messages": self.bag.messages,
                  "bytes": self.bag.written_bytes, "dropped": self.bag.dropped}
        self._diagnostics.publish(diagnostic_status("segame/recorder", self.get_name(), level, message, values))

    def destroy_node(self) -> None:
        for topic in self._recorded:  # what DDS delivered before the stop, not yet handed to a callback
            self._write_queued(topic)
        self.bag.close()
        super().destroy_node()


def main(args=None) -> None:
    run_node(RecorderNode, threads=2, args=args)


if __name__ == "__main__":
    main()
