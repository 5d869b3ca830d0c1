"""The recorder as a process: a latched plan published before it started, two cameras' PTZ states
matched by a pattern, and sightings end up in its MCAP bag; a topic no pattern names does not. Read back
with mcap's reader and mcap_ros2's decoder. A short live run and its bag score alike over the run's window."""

from __future__ import annotations

import math
import time

import numpy as np
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from segame_common.qos import EVENT_QOS, PLAN_QOS, STATE_QOS
from segame_common.time_conversions import seconds_from_time, time_from_seconds
from segame_msgs.msg import PtzState, SensorMount, SensorMountArray, Sighting, SightingArray
from segame_trial.bag import read_bag, score_cameras, scores_agree
from std_msgs.msg import Header, String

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


def odometry(t: float, position) -> Odometry:
    msg = Odometry(header=Header(stamp=time_from_seconds(t), frame_id="map"))
    msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = (float(v) for v in position)
    return msg


def test_a_live_run_and_its_bag_score_alike(processes, ros, tmp_path):
    """A short run as the demo has it: the live listener hears truth before the recorder is up, and the recorder
    goes on after the live listener has scored; over the watched window both score the same. Sightings of one
    camera (on the drone, every 0.1 s, stamped at capture 0.1 s before publication) and a false track's, before,
    inside and after the window."""
    bag = tmp_path / "run.mcap"
    params = tmp_path / "recorder.yaml"
    params.write_text("/**:\n  ros__parameters:\n"
                      f"    output: {bag}\n"
                      "    topics: ['/segame/sightings', '/segame/sim/truth']\n"
                      "    discovery_period: 0.2\n")
    truth_pub = ros.node.create_publisher(Odometry, "/segame/sim/truth", STATE_QOS)
    sighting_pub = ros.node.create_publisher(SightingArray, "/segame/sightings", EVENT_QOS)
    live_truth = ros.collect(Odometry, "/segame/sim/truth", STATE_QOS)
    live_sightings = ros.collect(SightingArray, "/segame/sightings", EVENT_QOS)
    mount = np.array([0.0, 0.0, 4.0])

    def drone(t: float) -> np.ndarray:
        return np.array([10.0, -5.0 + 2.0 * (t - t0), 3.0])

    t0 = time.time()
    for _ in range(10):  # before the recorder: only the live listener hears these
        truth_pub.publish(odometry(time.time(), drone(time.time())))
        ros.spin_until(lambda: False, timeout=0.02)
    recorder = processes.start("segame_viewer", "recorder", params_file=params)
    for topic in ("/segame/sightings", "/segame/sim/truth"):
        recorder.wait_for_output(f"recording {topic} ", timeout=60)
    ros.spin_until(lambda: sighting_pub.get_subscription_count() >= 2 and truth_pub.get_subscription_count() >= 2,
                   timeout=20)
    t0 = time.time()
    window, heard_until, end = (t0 + 1.0, t0 + 3.0), t0 + 3.0 + 1.5, t0 + 5.0
    live = None
    next_sighting = t0
    while time.time() < end:
        now = time.time()
        truth_pub.publish(odometry(now, drone(now)))
        if now >= next_sighting:
            captured = now - 0.1
            d = drone(captured) - mount
            bearing = math.atan2(d[1], d[0]) + 0.002
            header = Header(stamp=time_from_seconds(captured), frame_id="map")
            rays = [Sighting(header=header, camera_id="d1", bearing=bearing, bearing_stddev=0.005, track_id=3),
                    Sighting(header=header, camera_id="d1", bearing=bearing + 0.5, bearing_stddev=0.005, track_id=9)]
            sighting_pub.publish(SightingArray(header=header, sightings=rays))
            next_sighting += 0.1
        if live is None and now >= heard_until:  # the live run scores here; the recorder records on
            live = (list(live_sightings), list(live_truth))
        ros.spin_until(lambda: False, timeout=0.02)
    assert recorder.stop() == 0

    arrays, truth = read_bag(bag)
    mounts = {"d1": tuple(mount)}
    live_score = score_cameras(*live, mounts, *window)["d1"]
    bag_score = score_cameras(arrays, truth, mounts, *window)["d1"]
    assert live_score.matched >= 10 and live_score.tracks == 2 and live_score.false_tracks == 1, live_score
    assert scores_agree(live_score, bag_score), (live_score, bag_score)
    # what the two listeners heard differs at both ends: the live one began earlier, the recorder ended later
    first = min(seconds_from_time(m.header.stamp) for m in live[1])
    assert first < min(seconds_from_time(m.header.stamp) for m in truth)
    assert sum(len(a.sightings) for a in arrays) > sum(len(a.sightings) for a in live[0])


def test_every_message_queued_in_a_subscription_is_written(ros, tmp_path):
    """rclpy's executor hands a subscription one message per wake-up: a recorder woken less often than a 50 Hz
    topic arrives (a loaded machine) falls behind on that topic alone, and what is queued when it stops is lost.
    The recorder runs in this process in its own context (its own DDS participant), so that its executor runs
    only when the test spins it: messages are published and acknowledged by its reader first, then one wake-up
    must write all of them, and the stop must write those still queued."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from segame_viewer.recorder_node import RecorderNode

    batch = 300
    bag = tmp_path / "queued.mcap"
    publisher = ros.node.create_publisher(Odometry, "/segame/sim/truth", QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=2 * batch, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE))  # keeps every message until the reader has acknowledged it
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        recorder = RecorderNode(context=context, parameter_overrides=[
            Parameter("output", value=str(bag)), Parameter("topics", value=["/segame/sim/truth"]),
            Parameter("discovery_period", value=0.1)])
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(recorder)

        def spin_until(predicate, timeout: float = 20.0) -> bool:
            deadline = time.monotonic() + timeout
            while not predicate() and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            return predicate()

        assert spin_until(lambda: recorder.bag.topics() == ["/segame/sim/truth"])
        assert ros.spin_until(lambda: publisher.get_subscription_count() == 1)
        for i in range(batch):
            publisher.publish(odometry(1000.0 + i, (i, 0, 0)))
        assert publisher.wait_for_all_acked(Duration(seconds=30))
        assert spin_until(lambda: recorder.bag.messages > 0)  # one wake-up of the subscription
        assert recorder.bag.messages == batch
        for i in range(batch, 2 * batch):
            publisher.publish(odometry(1000.0 + i, (i, 0, 0)))
        assert publisher.wait_for_all_acked(Duration(seconds=30))
        recorder.destroy_node()  # the stop: nothing spun since they arrived
        executor.shutdown(timeout_sec=0.0)
    finally:
        rclpy.try_shutdown(context=context)

    _, truth = read_bag(bag)
    assert [seconds_from_time(m.header.stamp) - 1000.0 for m in truth] == list(range(2 * batch))
    with bag.open("rb") as f:
        log_times = [m.log_time for _, _, m in make_reader(f).iter_messages()]
    assert log_times == sorted(log_times) and abs(log_times[-1] * 1e-9 - time.time()) < 60.0
