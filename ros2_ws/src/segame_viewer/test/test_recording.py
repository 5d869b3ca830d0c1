"""BagWriter's MCAP, read back with mcap's reader and decoded by mcap_ros2 (not rclpy)."""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from segame_msgs.msg import PtzState, SensorMount, SensorMountArray
from segame_viewer.message_definitions import ros2msg_definition
from segame_viewer.recording import BagWriter


def definition(type_name: str) -> str:
    return ros2msg_definition(type_name, lambda p: Path(get_package_share_directory(p)))


def test_written_messages_decode_in_order_with_their_schemas(tmp_path):
    bag = BagWriter(tmp_path / "run.mcap", definition, max_bytes=10_000)
    bag.add_topic("/segame/plan/mounts", "segame_msgs/msg/SensorMountArray")
    bag.add_topic("/segame/ptz/d1/state", "segame_msgs/msg/PtzState")
    plan = SensorMountArray(plan_id="p-9", mounts=[SensorMount(sensor_id="d1"), SensorMount(sensor_id="o2")])
    assert bag.write("/segame/plan/mounts", serialize_message(plan), 1_000)
    for i in range(5):
        assert bag.write("/segame/ptz/d1/state", serialize_message(PtzState(camera_id="d1", measured_pan=0.1 * i)),
                         2_000 + i)
    big = serialize_message(PtzState(camera_id="x" * 20_000))
    assert not bag.write("/segame/ptz/d1/state", big, 9_000), "past max_bytes nothing is written"
    bag.close()
    assert bag.dropped == 1

    with (tmp_path / "run.mcap").open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        decoded = [(channel.topic, schema.name, msg, message.log_time)
                   for schema, channel, message, msg in reader.iter_decoded_messages()]
    assert [d[0] for d in decoded] == ["/segame/plan/mounts"] + ["/segame/ptz/d1/state"] * 5
    assert decoded[0][1] == "segame_msgs/msg/SensorMountArray"
    assert decoded[0][2].plan_id == "p-9" and [m.sensor_id for m in decoded[0][2].mounts] == ["d1", "o2"]
    assert [round(d[2].measured_pan, 9) for d in decoded[1:]] == [0.0, 0.1, 0.2, 0.3, 0.4]
    assert [d[3] for d in decoded] == [1_000, 2_000, 2_001, 2_002, 2_003, 2_004]
