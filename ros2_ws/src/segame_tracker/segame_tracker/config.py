"""The tracker's settings: one dataclass whose field metadata (description, range) the node declares
its ROS parameters from, so the defaults, the ranges and the core agree in one place."""

from __future__ import annotations

from dataclasses import dataclass

from segame_common.settings import check_settings, setting


@dataclass(frozen=True)
class TrackerConfig:
    process_noise: float = setting(
        0.02, "spectral density q of the quiet (straight-leg) constant-velocity mode's white acceleration, each axis "
             "[m^2/s^3]", 1e-6, 1e3)
    manoeuvre_noise: float = setting(
        1.0, "spectral density q of the manoeuvring (turning) constant-velocity mode's white acceleration, each axis; "
             "equal to process_noise: one constant-velocity filter [m^2/s^3]", 1e-6, 1e3)
    quiet_time: float = setting(
        10.0, "mean time a drone flies in the quiet mode before it manoeuvres: the IMM's switching rate [s]",
        0.01, 1e4)
    manoeuvre_time: float = setting(
        1.0, "mean duration of a manoeuvre: the IMM's rate back to the quiet mode [s]", 0.01, 1e4)
    initial_speed_sigma: float = setting(
        2.0, "1-sigma of each velocity component when a track is first triangulated [m/s]", 0.01, 100.0)
    max_speed: float = setting(
        5.0, "fastest a drone is taken to fly: the motion allowed between two cameras' rays [m/s]", 0.0, 100.0)
    gate_probability: float = setting(
        0.999, "probability that the true track passes a gate (chi-square on angle residuals) [-]", 0.5,
        0.999999)
    pair_window: float = setting(
        0.3, "longest time between two cameras' sightings triangulated together [s]", 0.0, 5.0)
    max_range: float = setting(
        100.0, "a triangulated point further than this from a camera is not a drone it sees [m]", 1.0, 1e5)
    max_initial_sigma: float = setting(
        5.0, "a triangulation whose largest position 1-sigma exceeds this does not start a 3-D track (rays "
             "nearly parallel) [m]", 0.01, 1e4)
    max_position_sigma: float = setting(
        25.0, "a 3-D track whose largest position 1-sigma grows past this ends [m]", 0.1, 1e5)
    lost_timeout: float = setting(
        2.0, "a track no sighting has updated for this long ends; a camera that has not updated a track for "
             "this long no longer contributes to it [s]", 0.05, 600.0)
    single_camera_hold: float = setting(
        2.0, "a 3-D track that only one camera has updated for this long is a ray again (range unknown): one "
             "camera's angles alone let the filter's range walk, even onto the camera [s]", 0.0, 600.0)
    coast_frames: int = setting(
        6, "a cued track is kept on its prediction past lost_timeout while the sightings it misses are at most this "
           "many of its cue camera's frame intervals (the camera's recent interval between sightings), and while "
           "its predicted bearing's gate from that camera still fits in the camera's view [-]", 1, 1000)
    confirm_updates: int = setting(
        10, "sightings a 3-D track takes, from at least two cameras, before it is confirmed [-]", 1, 100000)
    max_misses: int = setting(
        5, "consecutive sightings of one detector track outside its fused track's gate before the two are "
           "unlinked [-]", 1, 1000)
    max_tracks: int = setting(32, "most tracks held at once; sightings that would start more are counted and "
                                  "dropped [-]", 1, 10000)
    reorder_delay: float = setting(
        0.2, "sightings are filtered in capture-time order once at least this old, and once no camera can still "
             "send an earlier one (each camera's recent latency), so that cameras with different latencies "
             "interleave correctly [s]", 0.0, 10.0)
    max_reorder_delay: float = setting(
        1.5, "longest a sighting waits for a slower camera's; a camera later than this loses its sightings as "
             "late [s]", 0.0, 60.0)
    retrodiction_window: float = setting(
        5.0, "a sighting later than max_reorder_delay is still filtered at its capture time, the 3-D track going "
             "back to its state before it and filtering the later sightings again, if it is at most this older "
             "than the track's newest update [s]", 0.0, 60.0)
    max_pending: int = setting(
        5000, "most sightings waiting for reorder_delay; more are counted and dropped [-]", 1, 10 ** 7)
    max_future: float = setting(
        1.0, "a sighting stamped further ahead of the tracker's clock than this is refused [s]", 0.0, 3600.0)
    cue_cameras: int = setting(
        1, "most cameras of the plan assigned a cue at once (docs/tracker.md, cue policy) [-]", 0, 1000)

    def __post_init__(self) -> None:
        check_settings(self)
        if self.max_reorder_delay < self.reorder_delay:
            raise ValueError(f"max_reorder_delay: {self.max_reorder_delay!r} is below reorder_delay "
                             f"{self.reorder_delay!r}")
