"""Every segame_msgs message type crosses DDS between two processes, and latched plans reach late joiners."""

import math

import segame_msgs.msg as m
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Vector3
from segame_common.qos import PLAN_QOS
from std_msgs.msg import Header

ECHOED_TYPES = ("SensorSpec", "PanSchedule", "SensorMount", "SensorMountArray", "AttackerPath",
                "SolutionSummary", "PtzState", "Sighting", "SightingArray", "CameraTruth", "FusedTrack",
                "FusedTrackArray")


def _header(frame: str = "map") -> Header:
    return Header(stamp=Time(sec=1_765_000_000, nanosec=123_456_789), frame_id=frame)


def _mount(i: int) -> m.SensorMount:
    spec = m.SensorSpec(kind=m.SensorSpec.KIND_DIRECTIONAL, fov=math.radians(30), range=30.0,
                        decay_at_range=0.1, alpha=0.01, sigma=0.01, peak_detection=0.01, fov_sharpness=4.0)
    sched = m.PanSchedule(psi0=0.5 + i, half_sweep=-0.7, period=36.0, epoch=Time(sec=1_765_000_100))
    return m.SensorMount(sensor_id=f"cam{i}", building_id="hangar", position=Point(x=1.5 * i, y=-2.0, z=3.0),
                         spec=spec, schedule=sched)


def _sighting(i: int) -> m.Sighting:
    return m.Sighting(header=_header(), camera_id=f"cam{i}", plan_id="p1", pan_at_capture=-1.25, box_x=10,
                      box_y=20, box_width=30 + i, box_height=40, score=0.875, ray_origin=Point(x=1.0, y=2.0),
                      bearing=2.5, bearing_stddev=0.01, track_id=7 + i, u=45.5, v=60.25, elevation=0.125,
                      elevation_stddev=0.005)


def _track(i: int) -> m.FusedTrack:
    return m.FusedTrack(header=_header(), track_id=3 + i, plan_id="plan-42", kind=m.FusedTrack.KIND_FUSED,
                        confirmed=True, position=Point(x=1.5, y=-2.25, z=8.0), velocity=Vector3(x=0.5, y=-1.0, z=0.125),
                        covariance=[0.01 * (k + 1) for k in range(36)], ray_origin=Point(x=4.0, y=5.0, z=4.0),
                        bearing=-2.5, bearing_stddev=0.008, elevation=0.25, elevation_stddev=0.002,
                        cameras=["cam1", f"cam{i}"], cue_camera="cam1", first_seen=Time(sec=1_765_000_050),
                        last_update=Time(sec=1_765_000_060, nanosec=5), updates=120 + i)


def sample_messages() -> dict:
    """One filled message of each type, with values that differ from the defaults in every field."""
    return {
        "SensorSpec": _mount(0).spec,
        "PanSchedule": _mount(0).schedule,
        "SensorMount": _mount(3),
        "SensorMountArray": m.SensorMountArray(header=_header(), plan_id="plan-42", site_hash="ab" * 32,
                                               mounts=[_mount(1), _mount(2)]),
        "AttackerPath": m.AttackerPath(header=_header(), plan_id="plan-42", site_hash="cd" * 32,
                                       launch_time=Time(sec=5), waypoints=[Point(x=0.0, y=1.0), Point(x=2.0, y=3.0)],
                                       times=[0.0, 1.0], max_speed=2.5, detection_probability=0.41,
                                       cumulative_hazard=0.53),
        "SolutionSummary": m.SolutionSummary(header=_header(), plan_id="plan-42", site_hash="ef" * 32,
                                             status=m.SolutionSummary.STATUS_LIMIT_CYCLE, status_text="cycle",
                                             detection_probability=0.4, cumulative_hazard=0.51,
                                             attacker_residual=1e-6, defender_residual=2e-6, rounds=7,
                                             reinitializations=1, solve_time=1.5,
                                             global_attacker_detection_probability=0.39, exploitability=0.01),
        "PtzState": m.PtzState(header=_header(), camera_id="cam1", plan_id="plan-42", commanded_pan=0.3,
                               measured_pan=0.31, measured_valid=True, tracking_error=0.01, commanded_rate=-0.17,
                               link_status=m.PtzState.LINK_DOWN, link_detail="retrying in 2.0 s",
                               measured_pan_stddev=0.02, calibration_status=m.PtzState.CALIBRATION_MISMATCH,
                               speed_ratio=0.8),
        "Sighting": _sighting(1),
        "SightingArray": m.SightingArray(header=_header(), sightings=[_sighting(1), _sighting(2)]),
        "CameraTruth": m.CameraTruth(header=_header(), camera_id="cam2", stream=3, frame=1200, pan=-2.5,
                                     status=m.CameraTruth.STATUS_OCCLUDED, u=320.25, v=-4.5, size=5.5, range=17.25),
        "FusedTrack": _track(1),
        "FusedTrackArray": m.FusedTrackArray(header=_header(), plan_id="plan-42", tracks=[_track(1), _track(2)],
                                             ended=[1, 2]),
    }


def test_sample_covers_every_message_type():
    """The exchange below must cover every message the package defines (guards against new types)."""
    defined = {name for name in dir(m) if not name.startswith("_") and isinstance(getattr(m, name), type)}
    assert defined == set(ECHOED_TYPES) == set(sample_messages())


def test_every_message_type_round_trips_between_processes(processes, ros):
    echo = processes.start("segame_sim", "interface_echo")
    echo.wait_for_output(f"echoing {len(ECHOED_TYPES)} segame_msgs types")
    ros.wait_for_node("interface_echo")

    samples = sample_messages()
    inboxes = {name: ros.collect(type(msg), f"/segame/echo/out/{name}", PLAN_QOS) for name, msg in samples.items()}
    publishers = {name: ros.node.create_publisher(type(msg), f"/segame/echo/in/{name}", PLAN_QOS)
                  for name, msg in samples.items()}
    # Publishers are latched, so a message published before the echo node matched still arrives.
    for name, msg in samples.items():
        publishers[name].publish(msg)
    assert ros.spin_until(lambda: all(inboxes.values()), timeout=20), \
        f"no echo for {[n for n, box in inboxes.items() if not box]}"
    for name, msg in samples.items():
        assert inboxes[name][0] == msg, f"{name} changed crossing DDS"

    # A subscriber created only now, after everything was published, gets the latched copies.
    late = {name: ros.collect(type(msg), f"/segame/echo/out/{name}", PLAN_QOS) for name, msg in samples.items()}
    assert ros.spin_until(lambda: all(late.values()), timeout=20), \
        f"late subscriber missed {[n for n, box in late.items() if not box]}"
    assert all(late[name][-1] == samples[name] for name in samples)
