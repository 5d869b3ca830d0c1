"""The viewer as a process: the test publishes a plan, a camera's PTZ state, a sighting, a fused track and
the drone's truth over DDS, and reads them back as a Foxglove WebSocket client (subprotocol
foxglove.websocket.v1, the `websockets` package): serverInfo, advertise, subscribe, binary messageData.
Scene channels are decoded with protobuf from the schema each channel advertises, /diagnostics with
mcap_ros2's CDR decoder from its advertised ros2msg schema; the geometry is checked against numbers
computed here."""

from __future__ import annotations

import base64
import json
import math
import struct
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from geometry_msgs.msg import Point
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap_ros2._dynamic import generate_dynamic
from nav_msgs.msg import Odometry
from segame_common.qos import EVENT_QOS, IMAGE_QOS, PLAN_QOS, STATE_QOS
from segame_common.time_conversions import time_from_seconds
from segame_msgs.msg import (
    AttackerPath,
    FusedTrack,
    FusedTrackArray,
    PanSchedule,
    PtzState,
    SensorMount,
    SensorMountArray,
    SensorSpec,
    Sighting,
    SightingArray,
)
from sensor_msgs.msg import Image
from std_msgs.msg import Header
from websockets.sync.client import connect

SITE = Path(__file__).resolve().parents[1] / "ros2_ws/src/segame_planner/sites/case_study.yaml"
PLAN = "plan-viewer-3"
MOUNTS = {"d1": ((35.0, 22.0, 4.0), True), "o1": ((20.0, 20.0, 4.0), False)}
FOV, RANGE = math.radians(30), 30.0
PAN = math.radians(63.0)  # measured pan of d1
COMMANDED = math.radians(-40.0)  # what the schedule says: the wedge must follow the measurement instead
WAYPOINTS = [(5.0, 5.0, 8.0), (40.0, 35.0, 8.0), (95.0, 95.0, 8.0)]
SIGHTING_ORIGIN, BEARING, ELEVATION = (35.0, 22.0, 4.0), math.radians(50.0), math.radians(12.0)
RAY_LENGTH = 60.0
TRUTH = (41.5, 37.25, 8.5)
TRACK_POSITION, TRACK_VARIANCES = (40.0, 36.0, 8.0), (4.0, 1.0, 9.0)
FRAME_LEFT_BGR = (40, 120, 220)
BINARY_MESSAGE_DATA = 0x01
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


def plan_message() -> SensorMountArray:
    mounts = []
    for name, ((x, y, z), directional) in MOUNTS.items():
        kind = SensorSpec.KIND_DIRECTIONAL if directional else SensorSpec.KIND_OMNI
        mounts.append(SensorMount(sensor_id=name, position=Point(x=x, y=y, z=z),
                                  spec=SensorSpec(kind=kind, fov=FOV, range=RANGE),
                                  schedule=PanSchedule(psi0=1.0, half_sweep=0.5, period=20.0)))
    return SensorMountArray(header=Header(frame_id="map"), plan_id=PLAN, mounts=mounts)


class FoxgloveClient:
    """The client side of the Foxglove WebSocket protocol, written from its specification."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.server_info: dict | None = None
        self.channels: dict[int, dict] = {}  # channel id -> advertisement
        self.subscriptions: dict[int, int] = {}  # subscription id -> channel id
        self.messages: dict[str, list[bytes]] = {}  # topic -> payloads

    def poll(self, timeout: float) -> None:
        try:
            frame = self.ws.recv(timeout=timeout)
        except TimeoutError:
            return
        if isinstance(frame, bytes):
            assert frame[0] == BINARY_MESSAGE_DATA, f"unexpected binary opcode {frame[0]}"
            subscription, _log_time = struct.unpack_from("<IQ", frame, 1)
            topic = self.channels[self.subscriptions[subscription]]["topic"]
            self.messages.setdefault(topic, []).append(frame[13:])
            return
        message = json.loads(frame)
        if message["op"] == "serverInfo":
            self.server_info = message
        elif message["op"] == "advertise":
            new = []
            for channel in message["channels"]:
                self.channels[channel["id"]] = channel
                sub_id = len(self.subscriptions) + 1
                self.subscriptions[sub_id] = channel["id"]
                new.append({"id": sub_id, "channelId": channel["id"]})
            self.ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))

    def channel(self, topic: str) -> dict:
        return next(c for c in self.channels.values() if c["topic"] == topic)



def protobuf_class(channel: dict):
    """The message class of a protobuf channel, built from the FileDescriptorSet it advertises."""
    assert channel["encoding"] == "protobuf" and channel["schemaEncoding"] == "protobuf"
    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for proto in files.file:
        pool.Add(proto)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


def entities(client: FoxgloveClient, topic: str) -> dict:
    """Every entity of every SceneUpdate received on `topic`, the newest per id."""
    cls = protobuf_class(client.channel(topic))
    assert client.channel(topic)["schemaName"] == "foxglove.SceneUpdate"
    found = {}
    for payload in client.messages.get(topic, []):
        for entity in cls.FromString(payload).entities:
            found[entity.id] = entity
    return found


def xyz(p) -> tuple[float, float, float]:
    return (p.x, p.y, p.z)


def publish_world(pubs: dict, now: float) -> None:
    header = Header(stamp=time_from_seconds(now), frame_id="map")
    pubs["ptz"].publish(PtzState(header=header, camera_id="d1", plan_id=PLAN, commanded_pan=COMMANDED,
                                 measured_pan=PAN, measured_valid=True))
    sighting = Sighting(header=header, camera_id="d1", plan_id=PLAN, ray_origin=Point(
        x=SIGHTING_ORIGIN[0], y=SIGHTING_ORIGIN[1], z=SIGHTING_ORIGIN[2]), bearing=BEARING, elevation=ELEVATION)
    pubs["sightings"].publish(SightingArray(header=header, sightings=[sighting]))
    odometry = Odometry(header=header)
    odometry.pose.pose.position = Point(x=TRUTH[0], y=TRUTH[1], z=TRUTH[2])
    pubs["truth"].publish(odometry)
    covariance = [0.0] * 36
    for i, v in enumerate(TRACK_VARIANCES):
        covariance[7 * i] = v
    track = FusedTrack(header=header, track_id=7, plan_id=PLAN, kind=FusedTrack.KIND_FUSED, confirmed=True,
                       position=Point(x=TRACK_POSITION[0], y=TRACK_POSITION[1], z=TRACK_POSITION[2]),
                       covariance=covariance, cameras=["d1", "o1"])
    pubs["tracks"].publish(FusedTrackArray(header=header, plan_id=PLAN, tracks=[track]))
    frame = np.zeros((48, 64, 3), dtype=np.uint8)
    frame[:, :32] = FRAME_LEFT_BGR  # left half one colour, right half black
    pubs["image"].publish(Image(header=header, height=48, width=64, encoding="bgr8", step=64 * 3,
                                data=frame.tobytes()))


def publish_bad(pubs: dict, now: float) -> None:
    """What the viewer cannot draw: one line naming the field each, and the node keeps going."""
    header = Header(stamp=time_from_seconds(now), frame_id="map")
    pubs["ptz"].publish(PtzState(header=header, camera_id="d1", commanded_pan=math.nan, measured_pan=math.inf,
                                 measured_valid=True))
    pubs["sightings"].publish(SightingArray(header=header, sightings=[Sighting(header=header, camera_id="d1",
                                                                                 bearing=math.nan)]))


WANTED = ("/viewer/d1/image",
          "/viewer/site", "/viewer/plan", "/viewer/wedges", "/viewer/sightings", "/viewer/tracks", "/viewer/truth",
          "/diagnostics")


def test_a_foxglove_client_sees_the_plan_the_live_pan_sightings_tracks_and_truth(processes, ros, tmp_path):
    params = tmp_path / "viewer.yaml"
    params.write_text(f"/**:\n  ros__parameters:\n    port: 0\n    site_file: {SITE}\n    ray_length: {RAY_LENGTH}\n")
    viewer = processes.start("segame_viewer", "viewer", params_file=params)
    port = int(viewer.wait_for_output(r"serving ws://127\.0\.0\.1:(\d+)", timeout=60).group(1))
    node = ros.node
    pubs = {"plan": node.create_publisher(SensorMountArray, "/segame/plan/mounts", PLAN_QOS),
            "path": node.create_publisher(AttackerPath, "/segame/plan/attacker_path", PLAN_QOS),
            "ptz": node.create_publisher(PtzState, "/segame/ptz/d1/state", STATE_QOS),
            "sightings": node.create_publisher(SightingArray, "/segame/sightings", EVENT_QOS),
            "truth": node.create_publisher(Odometry, "/segame/sim/truth", STATE_QOS),
            "tracks": node.create_publisher(FusedTrackArray, "/segame/tracks", STATE_QOS),
            "image": node.create_publisher(Image, "/segame/sim/d1/image", IMAGE_QOS)}
    pubs["plan"].publish(plan_message())
    pubs["path"].publish(AttackerPath(header=Header(frame_id="map"), plan_id=PLAN, times=[0.0, 25.0, 70.0],
                                      waypoints=[Point(x=x, y=y, z=z) for x, y, z in WAYPOINTS]))
    ros.wait_for_node("viewer", timeout=30)

    # foxglove-sdk 0.30 speaks foxglove.sdk.v1, the successor of foxglove.websocket.v1 (same messages), and
    # refuses a client offering only the older name (HTTP 400), as measured; a client offers both.
    with connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, open_timeout=20, max_size=None) as ws:
        assert ws.subprotocol in SUBPROTOCOLS
        client = FoxgloveClient(ws)
        deadline = time.monotonic() + 40.0
        bad_sent = False
        next_publish = 0.0
        while time.monotonic() < deadline and not (all(client.messages.get(t) for t in WANTED)
                                                   and "0" not in (viewer_status(client).get("wedges", "0"),
                                                                   viewer_status(client).get("sightings", "0"))):
            if client.messages.get("/viewer/wedges") and not bad_sent:  # the viewer has the plan by now
                publish_bad(pubs, time.time())
                bad_sent = True
            if time.monotonic() >= next_publish:
                publish_world(pubs, time.time())
                next_publish = time.monotonic() + 0.2
            ros.executor.spin_once(timeout_sec=0.02)
            client.poll(timeout=0.05)
        assert client.server_info is not None and client.server_info["name"] == "segame"
        missing = [t for t in WANTED if not client.messages.get(t)]
        assert not missing, f"no message on {missing}; advertised: {[c['topic'] for c in client.channels.values()]}"
        check_site(client)
        check_plan(client)
        check_wedge(client)
        check_sighting(client)
        check_track_and_truth(client)
        check_diagnostics(client)
        check_video(client)
    viewer.wait_for_output("PtzState of 'd1': measured_pan/commanded_pan is not finite", timeout=10)
    viewer.wait_for_output("sighting of 'd1': ray_origin, bearing or elevation is not finite", timeout=10)
    assert "Traceback" not in viewer.output
    assert viewer.stop() == 0


def check_site(client: FoxgloveClient) -> None:
    site = entities(client, "/viewer/site")
    assert {f"building/b{i}" for i in range(1, 7)} <= set(site), sorted(site)
    edge = [xyz(p) for p in site["map_edge"].lines[0].points]
    assert edge == [(0, 0, 0), (100, 0, 0), (100, 100, 0), (0, 100, 0), (0, 0, 0)]
    b1 = site["building/b1"].lines[0].points  # footprint of b1 in case_study.yaml
    assert [(p.x, p.y) for p in b1] == [(20, 15), (35, 15), (35, 30), (20, 30), (20, 15)]


def check_plan(client: FoxgloveClient) -> None:
    plan = entities(client, "/viewer/plan")
    for name, (position, _) in MOUNTS.items():
        assert xyz(plan[f"mount/{name}"].spheres[0].pose.position) == pytest.approx(position)
    path = [c for p in plan["attacker_path"].lines[0].points for c in xyz(p)]
    assert path == pytest.approx([c for w in WAYPOINTS for c in w])
    # the sweep limits of d1: the FOV's outer edges at psi0 -+ (half_sweep + fov / 2)
    x, y, z = MOUNTS["d1"][0]
    limits = [xyz(p) for p in plan["mount/d1"].lines[0].points]
    for end, angle in ((limits[1], 1.0 - 0.5 - FOV / 2), (limits[3], 1.0 + 0.5 + FOV / 2)):
        assert end == pytest.approx((x + RANGE * math.cos(angle), y + RANGE * math.sin(angle), z))


def check_wedge(client: FoxgloveClient) -> None:
    wedges = entities(client, "/viewer/wedges")
    assert set(wedges) == {"wedge/d1"}, "only the directional camera with a PtzState has a wedge"
    points = [xyz(p) for p in wedges["wedge/d1"].lines[0].points]
    x, y, z = MOUNTS["d1"][0]
    assert points[0] == points[-1] == pytest.approx((x, y, z))
    arc = points[1:-1]
    for end, angle in ((arc[0], PAN - FOV / 2), (arc[len(arc) // 2], PAN), (arc[-1], PAN + FOV / 2)):
        assert end == pytest.approx((x + RANGE * math.cos(angle), y + RANGE * math.sin(angle), z))


def check_sighting(client: FoxgloveClient) -> None:
    rays = entities(client, "/viewer/sightings")
    start, end = (xyz(p) for p in rays["sighting/d1"].lines[0].points)
    assert start == pytest.approx(SIGHTING_ORIGIN)
    d = [RAY_LENGTH * math.cos(ELEVATION) * math.cos(BEARING), RAY_LENGTH * math.cos(ELEVATION) * math.sin(BEARING),
         RAY_LENGTH * math.sin(ELEVATION)]
    assert end == pytest.approx(tuple(o + di for o, di in zip(SIGHTING_ORIGIN, d, strict=True)))


def check_track_and_truth(client: FoxgloveClient) -> None:
    track = entities(client, "/viewer/tracks")["track/7"].spheres[0]
    assert xyz(track.pose.position) == pytest.approx(TRACK_POSITION)
    # diagonal covariance: principal axes are the map axes, diameters 2 x 2 sigma
    sizes = sorted(xyz(track.size))
    assert sizes == pytest.approx(sorted(4.0 * math.sqrt(v) for v in TRACK_VARIANCES))
    truth = entities(client, "/viewer/truth")["truth"].spheres[0]
    assert xyz(truth.pose.position) == pytest.approx(TRUTH)


def check_video(client: FoxgloveClient) -> None:
    channel = client.channel("/viewer/d1/image")
    assert channel["schemaName"] == "foxglove.CompressedImage"
    image = protobuf_class(channel).FromString(client.messages["/viewer/d1/image"][-1])
    assert image.format == "jpeg"
    pixels = cv2.imdecode(np.frombuffer(image.data, dtype=np.uint8), cv2.IMREAD_COLOR)
    assert pixels.shape == (48, 64, 3)
    assert np.abs(pixels[8:40, 4:28].mean(axis=(0, 1)) - FRAME_LEFT_BGR).max() < 8
    assert pixels[8:40, 36:60].max() < 16


def viewer_status(client: FoxgloveClient) -> dict[str, str]:
    """The values of the newest segame/viewer status on /diagnostics, decoded with mcap_ros2's CDR decoder
    from the channel's advertised ros2msg schema ({} before one arrived)."""
    if not client.messages.get("/diagnostics"):
        return {}
    channel = client.channel("/diagnostics")
    decode = generate_dynamic(channel["schemaName"], channel["schema"])[channel["schemaName"]]
    statuses = [s for payload in client.messages["/diagnostics"] for s in decode(payload).status
                if s.name == "segame/viewer"]
    return {kv.key: kv.value for kv in statuses[-1].values} if statuses else {}


def check_diagnostics(client: FoxgloveClient) -> None:
    channel = client.channel("/diagnostics")
    assert (channel["encoding"], channel["schemaEncoding"]) == ("cdr", "ros2msg")
    assert channel["schemaName"] == "diagnostic_msgs/msg/DiagnosticArray"
    values = viewer_status(client)
    assert values["plan_id"] == PLAN and int(values["port"]) == client.ws.remote_address[1]
    assert int(values["wedges"]) >= 1 and int(values["sightings"]) >= 1
