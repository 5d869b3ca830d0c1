"""Echoes every segame_msgs message type, latched: a peer process for interface tests over DDS.

For each type T it subscribes /segame/echo/in/T and republishes the message unchanged on
/segame/echo/out/T with the plan QoS (TRANSIENT_LOCAL, RELIABLE, depth 1).
"""

import rclpy
import segame_msgs.msg as segame_msg
from rclpy.node import Node
from segame_common.qos import PLAN_QOS

ECHOED_TYPES = (
    "SensorSpec", "PanSchedule", "SensorMount", "SensorMountArray", "AttackerPath",
    "SolutionSummary", "PtzState", "Sighting", "SightingArray", "CameraTruth", "FusedTrack", "FusedTrackArray",
)


class InterfaceEchoNode(Node):
    def __init__(self) -> None:
        super().__init__("interface_echo")
        self._echo_publishers = {}
        for name in ECHOED_TYPES:
            msg_type = getattr(segame_msg, name)
            self._echo_publishers[name] = self.create_publisher(msg_type, f"/segame/echo/out/{name}", PLAN_QOS)
            self.create_subscription(
                msg_type, f"/segame/echo/in/{name}", lambda msg, n=name: self._echo(n, msg), PLAN_QOS
            )
        self.get_logger().info(f"echoing {len(ECHOED_TYPES)} segame_msgs types")

    def _echo(self, name: str, msg) -> None:
        self._echo_publishers[name].publish(msg)


def main(args=None) -> None:
    rclpy.init(args=args)
    node = InterfaceEchoNode()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
