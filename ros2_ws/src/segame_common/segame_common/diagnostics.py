"""One way to report health on /diagnostics (diagnostic_updater is not available as a wheel)."""

from __future__ import annotations

from collections.abc import Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import Header

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE

DIAGNOSTICS_TOPIC = "/diagnostics"


def diagnostic_status(name: str, hardware_id: str, level: int, message: str,
                      values: Mapping[str, object] | None = None) -> DiagnosticStatus:
    """A DiagnosticStatus; values become key/value strings in insertion order."""
    if level not in (OK, WARN, ERROR, STALE):
        raise ValueError(f"level: {level!r} is not a DiagnosticStatus level")
    pairs = [KeyValue(key=str(k), value=str(v)) for k, v in (values or {}).items()]
    return DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id, values=pairs)


class DiagnosticsPublisher:
    """Publishes one node's statuses on /diagnostics, stamped with the node's clock."""

    def __init__(self, node: Node) -> None:
        self._node = node
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)

    def publish(self, *statuses: DiagnosticStatus) -> None:
        stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(DiagnosticArray(header=Header(stamp=stamp), status=list(statuses)))
