"""The viewer's settings: one dataclass whose field metadata (description, range) the node declares its
ROS parameters from, so the defaults, the ranges and the core agree in one place."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from segame_common.settings import check_settings, setting


@dataclass(frozen=True)
class ViewerConfig:
    host: str = setting("127.0.0.1", "address the Foxglove WebSocket server binds (127.0.0.1: this machine only)")
    port: int = setting(8765, "TCP port of the Foxglove WebSocket server (0: any free port, logged at start)",
                        0, 65535)
    site_file: str = setting("", "site YAML whose buildings and map edge are drawn (\"\": none)")
    frame_id: str = setting("map", "frame every scene entity is drawn in (REP 105)")
    wedge_rate: float = setting(10.0, "most FOV wedge updates per camera per second [Hz]", 0.1, 100.0)
    image_rate: float = setting(5.0, "most video frames per camera per second forwarded as JPEG [Hz]", 0.1, 60.0)
    jpeg_quality: int = setting(70, "JPEG quality of forwarded video frames [-]", 10, 100)
    ray_length: float = setting(60.0, "drawn length of a sighting's or a one-camera track's ray [m]", 1.0, 1e5)
    sighting_lifetime: float = setting(0.5, "how long a sighting's ray stays drawn [s]", 0.01, 60.0)
    truth_topic: str = setting("/segame/sim/truth", "nav_msgs/Odometry of the drone's true position")

    def __post_init__(self) -> None:
        check_settings(self)


SCORER_TOPICS = ("/segame/plan/mounts", "/segame/plan/attacker_path", "/segame/plan/summary", "/segame/ptz/*/state",
                 "/segame/sightings", "/segame/tracks", "/segame/sim/truth", "/segame/sim/*/truth",
                 "/segame/redteam/truth", "/diagnostics")


@dataclass(frozen=True)
class RecorderConfig:
    output: str = setting("", "MCAP file the bag is written to (required; an existing file is replaced)")
    topics: tuple[str, ...] = setting(SCORER_TOPICS, "topics to record; shell patterns (fnmatch) match every "
                                                     "topic the graph shows, e.g. /segame/ptz/*/state")
    max_megabytes: float = setting(2000.0, "most message data written; later messages are counted and dropped "
                                           "[MB]", 0.001, 1e6)
    discovery_period: float = setting(1.0, "how often the ROS graph is searched for new matching topics [s]",
                                      0.05, 60.0)

    def __post_init__(self) -> None:
        if not self.output:
            raise ValueError("output: the MCAP file to write is required")
        if not self.topics or not all(self.topics):
            raise ValueError("topics: at least one, none empty")
        for name in ("max_megabytes", "discovery_period"):
            value = getattr(self, name)
            lo, hi = next(f for f in fields(self) if f.name == name).metadata["range"]
            if not (math.isfinite(value) and lo <= value <= hi):
                raise ValueError(f"{name}: {value!r} is outside [{lo}, {hi}]")
