"""`tracker` node: every camera's sightings -> fused drone tracks on /segame/tracks.

Sightings come from /segame/sightings (every detector), the camera mounts from the planner's latched
/segame/plan/mounts; the core (tracker.py) does the rest. A timer at `publish_rate` filters what has
waited `reorder_delay` and publishes every live track predicted to now, with the ids of those that
ended. Parameters are declared from TrackerConfig's fields (their descriptions and ranges).
"""

from __future__ import annotations

import math
import time

from rclpy.node import Node
from segame_common.diagnostics import OK, WARN, DiagnosticsPublisher, diagnostic_status
from segame_common.node_main import run_node
from segame_common.parameters import declare_settings, read_only_float, read_only_text, read_settings
from segame_common.qos import EVENT_QOS, PLAN_QOS, STATE_QOS
from segame_msgs.msg import FusedTrackArray, SensorMountArray, SightingArray
from std_msgs.msg import Header

from .config import TrackerConfig
from .conversions import mounts_from_plan, sighting_from_msg, tracks_message, views_from_plan
from .tracker import FUSED, FusedTracker

PROBLEM_LOG_PERIOD = 5.0  # [s] at most one line per refused-input kind this often


class TrackerNode(Node):
    def __init__(self) -> None:
        super().__init__("tracker")
        self._declare()
        self.core = FusedTracker(read_settings(self, TrackerConfig))
        p = lambda name: self.get_parameter(name).value  # noqa: E731
        self.frame_id = p("frame_id")
        self._last_logged: dict[str, float] = {}
        self._nis_seen = (0.0, 0)  # the core's NIS sum and count at the last /diagnostics
        self._pub = self.create_publisher(FusedTrackArray, p("tracks_topic"), STATE_QOS)
        self.create_subscription(SightingArray, p("sightings_topic"), self._on_sightings, EVENT_QOS)
        self.create_subscription(SensorMountArray, p("mounts_topic"), self._on_mounts, PLAN_QOS)
        self._diagnostics = DiagnosticsPublisher(self)
        self.create_timer(1.0 / p("publish_rate"), self._publish)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"tracker: sightings from {p('sightings_topic')}, tracks on {p('tracks_topic')}")

    def _declare(self) -> None:
        self.declare_parameter("frame_id", "map", read_only_text("frame of positions and angles (REP 105)"))
        self.declare_parameter("publish_rate", 10.0, read_only_float("/segame/tracks publication rate [Hz]", 1.0,
                                                                     100.0))
        self.declare_parameter("sightings_topic", "/segame/sightings", read_only_text("SightingArray input"))
        self.declare_parameter("tracks_topic", "/segame/tracks", read_only_text("FusedTrackArray output"))
        self.declare_parameter("mounts_topic", "/segame/plan/mounts", read_only_text("the plan's mounts"))
        declare_settings(self, TrackerConfig)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_mounts(self, msg: SensorMountArray) -> None:
        if msg.header.frame_id != self.frame_id:
            self.get_logger().error(f"plan {msg.plan_id}: header.frame_id {msg.header.frame_id!r} is not this "
                                    f"tracker's frame {self.frame_id!r}; keeping plan {self.core.plan_id}")
            return
        try:
            mounts, views = mounts_from_plan(msg), views_from_plan(msg)
        except ValueError as exc:
            self.get_logger().error(f"plan {msg.plan_id}: {exc}; keeping plan {self.core.plan_id}")
            return
        if msg.plan_id != self.core.plan_id:
            self.get_logger().info(f"plan {msg.plan_id}: {len(mounts)} mounts")
        self.core.set_plan(msg.plan_id, mounts, views)

    def _on_sightings(self, msg: SightingArray) -> None:
        now = self._now()
        for s in msg.sightings:
            frame = s.header.frame_id
            refused = self.core.add(sighting_from_msg(s), now, "" if frame == self.frame_id else
                                    f"header.frame_id: {frame!r} is not this tracker's frame {self.frame_id!r}")
            if refused:
                self._log_problem(refused, f"sighting from {s.camera_id!r} refused ({refused}): "
                                           f"{self.core.last_problem}")

    def _log_problem(self, kind: str, text: str) -> None:
        t = time.monotonic()
        if t - self._last_logged.get(kind, -math.inf) >= PROBLEM_LOG_PERIOD:
            self._last_logged[kind] = t
            self.get_logger().warning(text)

    def _publish(self) -> None:
        stamp = self.get_clock().now()
        now = stamp.nanoseconds * 1e-9
        self.core.advance(now)
        states, ended = self.core.snapshot(now)
        header = Header(stamp=stamp.to_msg(), frame_id=self.frame_id)
        self._pub.publish(tracks_message(states, ended, header, self.core.plan_id or ""))

    def _publish_diagnostics(self) -> None:
        core = self.core
        fused = sum(1 for t in core.tracks.values() if t.kind == FUSED)
        level, message = (WARN, "no plan yet: every sighting is refused") if core.plan_id is None else \
            (OK, f"{len(core.tracks)} tracks ({fused} 3-D)")
        lag = self._now() - core.horizon
        nis_sum, nis_count = core.nis_sum - self._nis_seen[0], core.nis_count - self._nis_seen[1]
        self._nis_seen = (core.nis_sum, core.nis_count)
        values = {"plan_id": core.plan_id or "", "tracks": len(core.tracks), "fused": fused,
                  "nis_mean": f"{nis_sum / nis_count:.3f}" if nis_count else "", "nis_updates": nis_count,
                  "confirmed": sum(1 for t in core.tracks.values() if t.confirmed),
                  "pending": core.pending, "filtered_lag_s": f"{lag:.3f}" if math.isfinite(lag) else "",
                  **core.counts}
        self._diagnostics.publish(diagnostic_status("segame/tracker", self.get_name(), level, message, values))


def main(args=None) -> None:
    run_node(TrackerNode, threads=2, args=args)


if __name__ == "__main__":
    main()
