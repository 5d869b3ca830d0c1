"""A flight scored again offline from its ROS 2 MCAP bag (segame_viewer's recorder in every `segame trial` flight).

The bag holds what the live listener took: /segame/sightings and /segame/sim/truth as the CDR bytes DDS
delivered. They are decoded with mcap_ros2 (no ROS needed) and go through the same conversions and the same
scorer as the live run, over the same window (the flight's plan file: its plan id, launch and duration), so a
bag re-scored gives the live record's figures when the recorder heard what the listener heard.
"""

from __future__ import annotations

from pathlib import Path

from .conversions import sightings_from_arrays, truth_from_odometry
from .flights import read_flight_plan
from .scoring import FlightScore, Sighting, Truth, score_flight

SIGHTINGS, TRUTH = "/segame/sightings", "/segame/sim/truth"
AGREE_FIELDS = ("detected", "sightings", "matched", "tracks", "false_tracks")
AGREE_RMS = 1e-4  # [rad] two listeners may hold different Odometry samples around a stamp (one dropped under load)


def read_bag(path: str | Path) -> tuple[list, list]:
    """(SightingArray messages, Odometry messages) of the bag, decoded, in log order."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    arrays, odometry = [], []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, msg in reader.iter_decoded_messages(topics=[SIGHTINGS, TRUTH]):
            (arrays if channel.topic == SIGHTINGS else odometry).append(msg)
    return arrays, odometry


def flight_inputs(bag: str | Path, plan_file: str | Path,
                  mounts: dict[str, tuple[float, float, float]]) -> tuple[list[Sighting], Truth]:
    """What the scorer takes from a flight's bag: the plan's sightings stamped inside its window, and the truth."""
    return flight_inputs_from(*read_bag(bag), read_flight_plan(plan_file), mounts)


def flight_inputs_from(arrays: list, odometry: list, plan,
                       mounts: dict[str, tuple[float, float, float]]) -> tuple[list[Sighting], Truth]:
    """flight_inputs of a bag already decoded: its SightingArray and Odometry messages, and the flight's plan
    (flights.FlightPlan)."""
    start, end = plan.launch_time, plan.launch_time + plan.times[-1]
    sightings = [s for s in sightings_from_arrays(_of_plan(arrays, plan.plan_id)) if start <= s.stamp <= end]
    return sightings, truth_from_odometry(odometry, mounts, start, end)


def rescore_flight(bag: str | Path, plan_file: str | Path,
                   mounts: dict[str, tuple[float, float, float]]) -> FlightScore:
    """The flight's score from its bag: the plan's sightings stamped inside its window, against the bag's truth."""
    return score_flight(*flight_inputs(bag, plan_file, mounts))


def score_cameras(arrays: list, odometry: list, mounts: dict[str, tuple[float, float, float]], start: float,
                  end: float) -> dict[str, FlightScore]:
    """Each camera's score over the window [start, end] [s]: its sightings stamped inside it against the truth
    around it (truth_from_odometry), whatever else the listener heard before or after; what a live run prints
    and what its bag re-scores to (the demo, scripts/demo_facility.py)."""
    truth = truth_from_odometry(odometry, mounts, start, end)
    sightings = [s for s in sightings_from_arrays(arrays) if start <= s.stamp <= end and s.camera_id in mounts]
    return {cam: score_flight([s for s in sightings if s.camera_id == cam], truth) for cam in sorted(mounts)}


def scores_agree(a, b) -> bool:
    """Whether two scores of one flight (FlightScore, or a trial's FlightRecord) give the same figures: every
    count exactly, the bearing RMS within AGREE_RMS."""
    if any(getattr(a, f) != getattr(b, f) for f in AGREE_FIELDS):
        return False
    if a.bearing_rms is None or b.bearing_rms is None:
        return a.bearing_rms is None and b.bearing_rms is None
    return abs(a.bearing_rms - b.bearing_rms) <= AGREE_RMS


class _Array:
    def __init__(self, sightings: list) -> None:
        self.sightings = sightings


def _of_plan(arrays: list, plan_id: str) -> list:
    return [_Array([s for s in a.sightings if s.plan_id == plan_id]) for a in arrays]
