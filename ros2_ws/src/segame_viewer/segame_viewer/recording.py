"""ROS 2 bags as MCAP (no ROS import): messages kept as the CDR bytes DDS delivered, on channels whose
schema is the type's ros2msg definition, in the `ros2` profile: what rosbag2's MCAP storage plugin writes,
so `ros2 bag play FILE.mcap` replays it and Foxglove opens it (https://mcap.dev/spec/registry)."""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path

from mcap.writer import CompressionType, Writer

PROFILE = "ros2"
LIBRARY = "segame_viewer"


class BagWriter:
    """One MCAP file; thread-safe. `definition(type_name)` gives a type's ros2msg text. Past `max_bytes`
    of message data, further messages are counted in `dropped` and not written."""

    def __init__(self, path: str | Path, definition: Callable[[str], str], max_bytes: int) -> None:
        self.path = Path(path)
        self._file = self.path.open("wb")
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._definition = definition
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self._lock = threading.Lock()
        self.max_bytes = max_bytes
        self.written_bytes = 0
        self.messages = 0
        self.dropped = 0
        self._closed = False

    def add_topic(self, topic: str, type_name: str, offered_qos_profiles: str = "") -> None:
        """A channel for `topic`; `offered_qos_profiles` is rosbag2's YAML of the publishers' QoS."""
        with self._lock:
            if topic in self._channels:
                return
            if type_name not in self._schemas:
                self._schemas[type_name] = self._writer.register_schema(
                    name=type_name, encoding="ros2msg", data=self._definition(type_name).encode())
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name],
                metadata={"offered_qos_profiles": offered_qos_profiles})
            self._sequence[topic] = 0

    def write(self, topic: str, cdr: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> bool:
        """Whether the message was written (False: closed, or past max_bytes)."""
        with self._lock:
            if self._closed or self.written_bytes + len(cdr) > self.max_bytes:
                self.dropped += 1
                return False
            self._sequence[topic] += 1
            self._writer.add_message(channel_id=self._channels[topic], log_time=log_time_ns, data=bytes(cdr),
                                     publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                                     sequence=self._sequence[topic])
            self.written_bytes += len(cdr)
            self.messages += 1
            return True

    def topics(self) -> list[str]:
        with self._lock:
            return list(self._channels)

    def close(self) -> None:
        """Write the summary and close the file; later writes are dropped."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._writer.finish()
            self._file.close()
