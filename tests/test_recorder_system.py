"""The recorder as a process: a latched plan published before it started, two cameras' PTZ states
matched by a pattern, and sightings end up in its MCAP bag; a topic no pattern names does not. Read back
with mcap's reader and mcap_ros2's decoder."""

from __future__ import annotations

import time

import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from segame_common.qos import EVENT_QOS, PLAN_QOS, STATE_QOS
from segame_msgs.msg import PtzState, SensorMount, SensorMountArray, Sighting, SightingArray
from std_msgs.msg import String

PLAN = "plan-recorder-5"


def test_recorded_topics_read_back_decoded(processes, ros, tmp_path):
    bag = tmp_path / "bags" / "run.mcap"
    params = tmp_path / "recorder.yaml"
    params.write_text("/**:\n  ros__parameters:\n"
                      f"    output: {bag}\n"
                      "    topics: ['/segame/plan/mounts', '/segame/ptz/*/state', '/segame/sightings']\n"
                      "    discovery_period: 0.2\n")
    node = ros.node
    plan_pub = node.create_publisher(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
    plan_pub.publish(SensorMountArray(plan_id=PLAN, mounts=[SensorMount(sensor_id="d1")]))
    ptz = {c: node.create_publisher(PtzState, f"/segame/ptz/{c}/state", STATE_QOS) for c in ("d1", "d2")}
    sightings = node.create_publisher(SightingArray, "/segame/sightings", EVENT_QOS)
    other = node.create_publisher(String, "/segame/not_recorded", 10)

    recorder = processes.start("segame_viewer", "recorder", params_file=params)
    recorder.wait_for_output("recorder: writing", timeout=60)
    for topic in ("/segame/plan/mounts", "/segame/ptz/d1/state", "/segame/ptz/d2/state", "/segame/sightings"):
        recorder.wait_for_output(f"recording {topic} ", timeout=30)
    ros.spin_until(lambda: all(p.get_subscription_count() for p in (*ptz.values(), sightings)), timeout=20)
    sent = []
    for i in range(10):
        camera = ("d1", "d2")[i % 2]
        ptz[camera].publish(PtzState(camera_id=camera, plan_id=PLAN, measured_pan=0.05 * i))
        sent.append((camera, 0.05 * i))
        other.publish(String(data="ignored"))
        ros.spin_until(lambda: False, timeout=0.05)
    sightings.publish(SightingArray(sightings=[Sighting(camera_id="d2", bearing=1.25, track_id=4)]))
    ros.spin_until(lambda: False, timeout=1.0)
    time.sleep(0.5)
    assert recorder.stop() == 0

    with bag.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        channels = {c.topic: c for c in summary.channels.values()}
        decoded = [(channel.topic, msg) for _, channel, _, msg in reader.iter_decoded_messages(log_time_order=True)]
    assert set(channels) == {"/segame/plan/mounts", "/segame/ptz/d1/state", "/segame/ptz/d2/state",
                             "/segame/sightings"}
    assert yaml.safe_load(channels["/segame/plan/mounts"].metadata["offered_qos_profiles"])[0]["durability"] == 1
    plans = [m for t, m in decoded if t == "/segame/plan/mounts"]
    assert [p.plan_id for p in plans] == [PLAN] and plans[0].mounts[0].sensor_id == "d1"
    pans = [(m.camera_id, round(m.measured_pan, 9)) for t, m in decoded if t.startswith("/segame/ptz/")]
    assert pans == [(c, round(p, 9)) for c, p in sent]
    rays = [s for t, m in decoded if t == "/segame/sightings" for s in m.sightings]
    assert [(s.camera_id, s.bearing, s.track_id) for s in rays] == [("d2", 1.25, 4)]
