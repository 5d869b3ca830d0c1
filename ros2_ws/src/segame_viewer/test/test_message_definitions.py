"""ros2msg definitions from the installed .msg files decode what rclpy serialises (mcap_ros2's own CDR
decoder, not rclpy's)."""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from mcap_ros2._dynamic import generate_dynamic
from rclpy.serialization import serialize_message
from segame_viewer.message_definitions import SEPARATOR, ros2msg_definition


def share(package: str) -> Path:
    return Path(get_package_share_directory(package))


def test_definition_names_each_used_type_once_and_decodes():
    text = ros2msg_definition("diagnostic_msgs/msg/DiagnosticArray", share)
    names = [line for line in text.splitlines() if line.startswith("MSG: ")]
    assert sorted(names) == ["MSG: builtin_interfaces/Time", "MSG: diagnostic_msgs/DiagnosticStatus",
                             "MSG: diagnostic_msgs/KeyValue", "MSG: std_msgs/Header"]
    assert text.count(SEPARATOR) == 4
    decode = generate_dynamic("diagnostic_msgs/msg/DiagnosticArray", text)["diagnostic_msgs/msg/DiagnosticArray"]
    msg = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.WARN, name="n", message="m",
                                                   values=[KeyValue(key="k", value="v")])])
    msg.header.stamp.sec = 17
    decoded = decode(serialize_message(msg))
    assert decoded.header.stamp.sec == 17
    assert decoded.status[0].level == 1  # WARN (a byte field: rclpy gives b"\x01", mcap_ros2 an int)
    assert (decoded.status[0].values[0].key, decoded.status[0].values[0].value) == ("k", "v")
