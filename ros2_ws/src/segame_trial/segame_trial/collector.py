"""The trial's listener over DDS: every flight's sightings (/segame/sightings) and the sim's truth
(/segame/sim/truth), kept per flight by the plan id the sightings name.

One rclpy node in the trial's own process for the whole trial (the flights' nodes are the supervisor's
processes); it is spun from the trial's loop between the supervisor's polls.
"""

from __future__ import annotations

import math
import time

from .conversions import stamp_seconds

ERROR = 2  # diagnostic_msgs/DiagnosticStatus.ERROR


class Collector:
    def __init__(self, name: str = "segame_trial") -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry
        from segame_common.qos import EVENT_QOS, STATE_QOS
        from segame_msgs.msg import FusedTrackArray, SightingArray

        self._rclpy = rclpy
        if not rclpy.ok():
            rclpy.init()
        self.node = rclpy.create_node(name)
        self._clients: dict[str, object] = {}  # parameter service clients by node name
        self.plan_id = ""
        self.sightings: list = []
        self.odometry: list = []
        self.other_plan = 0  # sightings of another plan (an earlier flight's, or none)
        self.node.create_subscription(SightingArray, "/segame/sightings", self._on_sightings, EVENT_QOS)
        self.node.create_subscription(Odometry, "/segame/sim/truth", self._on_truth, STATE_QOS)
        self.tracks: list = []  # FusedTrackArray, when a tracker runs
        self.status: dict[str, tuple[int, dict[str, str]]] = {}  # /diagnostics: name -> (level, values), newest
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, EVENT_QOS)
        self.node.create_subscription(FusedTrackArray, "/segame/tracks", self._on_tracks, STATE_QOS)

    def begin(self, plan_id: str) -> None:
        """Forget the last flight; keep what names `plan_id` from now on."""
        self.plan_id, self.sightings, self.odometry, self.tracks, self.other_plan = plan_id, [], [], [], 0
        self.status = {}

    def _on_sightings(self, msg) -> None:
        mine = [s for s in msg.sightings if s.plan_id == self.plan_id]
        self.other_plan += len(msg.sightings) - len(mine)
        if mine:
            msg.sightings = mine
            self.sightings.append(msg)

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            level = status.level if isinstance(status.level, int) else int.from_bytes(status.level, "little")
            self.status[status.name] = (level, {v.key: v.value for v in status.values})

    def detector_learnt(self, camera_id: str) -> float:
        """[s] of stream time the camera's detector's background has learnt since it last started over (its
        /diagnostics): 0 until it reports, and while its video is down (ERROR). A WARN counts: a detector judging
        under a frame a second says "no frames in the last second" every other second, its background learning."""
        level, values = self.status.get(f"segame detector {camera_id}", (ERROR, {}))
        try:
            learnt = float(values.get("background_learnt_s", "0")) if level < ERROR else 0.0
        except ValueError:
            return 0.0
        return learnt if math.isfinite(learnt) else 0.0

    def detector_summary(self, camera_id: str) -> str:
        """One line of what the camera's detector last said: learnt, frames judged and skipped, reconnects."""
        status = self.status.get(f"segame detector {camera_id}")
        if status is None:
            return f"{camera_id}: no diagnostics"
        level, v = status
        return (f"{camera_id}: learnt {v.get('background_learnt_s', '?')} s, {v.get('frames', '?')} frames "
                f"({v.get('skipped_no_pan', '?')} without a pan), {v.get('fps', '?')} frames/s, "
                f"{v.get('reconnects', '?')} reconnects, level {level}")

    def _on_tracks(self, msg) -> None:
        if msg.plan_id == self.plan_id and msg.tracks:
            self.tracks.append(msg)

    def _on_truth(self, msg) -> None:
        if self.plan_id:
            self.odometry.append(msg)

    def spin_for(self, seconds: float, poll=None) -> None:
        """Take messages for `seconds`; `poll()` (the supervisor's step) is called about every 50 ms."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self._rclpy.spin_once(self.node, timeout_sec=min(0.05, max(0.0, deadline - time.monotonic())))
            if poll is not None:
                poll()

    def set_parameters(self, node: str, values: dict, timeout: float, poll=None) -> None:
        """Set `values` on the node `node` through its ROS parameter service, all at once (one callback sees them
        together), spinning meanwhile; RuntimeError (one line) when it is not answered in `timeout` [s] or refuses."""
        from rcl_interfaces.srv import SetParametersAtomically
        from rclpy.parameter import Parameter

        client = self._clients.get(node)
        if client is None:
            client = self._clients[node] = self.node.create_client(SetParametersAtomically,
                                                                   f"/{node}/set_parameters_atomically")
        deadline = time.monotonic() + timeout
        while not client.service_is_ready():
            if time.monotonic() > deadline:
                raise RuntimeError(f"{node}: no parameter service within {timeout:g} s")
            self.spin_for(0.05, poll=poll)
        request = SetParametersAtomically.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])
        future = client.call_async(request)
        while not future.done():
            if time.monotonic() > deadline:
                raise RuntimeError(f"{node}: set {', '.join(values)} not answered within {timeout:g} s")
            self.spin_for(0.05, poll=poll)
        result = future.result().result
        if not result.successful:
            raise RuntimeError(f"{node}: set {', '.join(values)} refused: {result.reason}")

    def truth_span(self) -> tuple[float, float] | None:
        if not self.odometry:
            return None
        stamps = [stamp_seconds(m.header.stamp) for m in self.odometry]
        return min(stamps), max(stamps)

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.try_shutdown()
