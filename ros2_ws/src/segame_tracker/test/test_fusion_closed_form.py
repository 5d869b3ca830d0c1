"""The tracker core fusing two cameras' rays, checked against closed forms written here (not the tracker's
geometry): the intersection of two bearing lines by Cramer's rule, and a constant-velocity line."""

import math

import numpy as np
from segame_tracker.tracker import FUSED, FusedTracker, Sighting

PLAN = "plan-closed-form"
MOUNTS = {"north": np.array([2.0, 31.0, 4.5]), "south": np.array([27.0, -1.0, 3.5])}
SIGMAS = (0.008, 0.002)  # [rad] bearing, elevation


def exact(camera: str, point: np.ndarray, t: float, track: int = 1) -> Sighting:
    d = np.asarray(point, dtype=float) - MOUNTS[camera]
    return Sighting(t, camera, PLAN, math.atan2(d[1], d[0]), math.atan2(d[2], math.hypot(d[0], d[1])), *SIGMAS, track)


def intersection(a: Sighting, b: Sighting) -> np.ndarray:
    """Where the two rays meet (they do: exact angles of one point), by Cramer's rule on the horizontal lines
    p = m_a + r_a (cos b_a, sin b_a) = m_b + r_b (cos b_b, sin b_b), then z from a's elevation."""
    ma, mb = MOUNTS[a.camera_id], MOUNTS[b.camera_id]
    ca, sa, cb, sb = math.cos(a.bearing), math.sin(a.bearing), math.cos(b.bearing), math.sin(b.bearing)
    det = -ca * sb + sa * cb
    dx, dy = mb[0] - ma[0], mb[1] - ma[1]
    ra = (-dx * sb + dy * cb) / det
    rb = (ca * dy - sa * dx) / det
    zb = mb[2] + rb * math.tan(b.elevation)
    za = ma[2] + ra * math.tan(a.elevation)
    assert abs(za - zb) < 1e-9  # one point: both elevations agree
    return np.array([ma[0] + ra * ca, ma[1] + ra * sa, za])


def fused(tracker: FusedTracker, now: float):
    tracks, _ = tracker.snapshot(now)
    return [t for t in tracks if t.kind == FUSED]


def test_two_cameras_rays_fuse_where_the_closed_form_puts_them():
    drone = np.array([14.0, 12.5, 7.25])
    a, b = exact("north", drone, 10.00), exact("south", drone, 10.04)
    tracker = FusedTracker()
    tracker.set_plan(PLAN, MOUNTS)
    assert tracker.add(b, 10.3) == "" and tracker.add(a, 10.3) == ""  # arrival order is not capture order
    tracker.advance(10.3 + tracker.cfg.max_reorder_delay)  # nothing newer comes: waited for no longer
    (track,) = fused(tracker, b.t)
    assert np.allclose(track.position, intersection(a, b), atol=1e-6)
    assert track.cameras == ("north", "south")


def fly(stamp_of, seconds: float = 6.0, south_latency: float = 0.8):
    """The drone on a line at 2.4 m/s; north's frames at 10 fps, south's at 15 fps from another phase, exact
    angles at each frame's capture time; south's arrive `south_latency` after capture, north's 0.05 s (a loaded
    detector's and an idle one's; the tracker gets them in arrival order, and advances at 10 Hz as the node
    does). `stamp_of(camera, capture, arrival)` is the stamp the sighting carries."""
    start, velocity = np.array([6.0, 4.0, 6.0]), np.array([1.8, 1.6, 0.2])
    frames = [("north", t) for t in np.arange(0.0, seconds, 0.1)] + \
             [("south", t) for t in np.arange(0.033, seconds, 1 / 15)]
    arrivals = sorted((t + (south_latency if cam == "south" else 0.05), cam, t) for cam, t in frames)
    arrivals += [(tick, "", 0.0) for tick in np.arange(0.0, seconds + 2.0, 0.1)]
    arrivals.sort(key=lambda a: a[0])
    tracker = FusedTracker()
    tracker.set_plan(PLAN, MOUNTS)
    for arrival, cam, t in arrivals:
        if not cam:
            tracker.advance(arrival)
            continue
        s = exact(cam, start + velocity * t, t)
        tracker.add(Sighting(stamp_of(cam, t, arrival), *[getattr(s, f) for f in
                                                            ("camera_id", "plan_id", "bearing", "elevation",
                                                             "bearing_sigma", "elevation_sigma", "detector_track")]),
                    arrival)
    (track,) = fused(tracker, seconds)
    return tracker, track, start + velocity * seconds, velocity


def test_rays_captured_at_different_instants_fuse_onto_the_line_by_their_capture_stamps():
    """Every ray is filtered (south's 0.8 s behind north's are not lost as late) at its capture stamp: the
    track is on the line."""
    tracker, track, truth, velocity = fly(lambda cam, capture, arrival: capture)
    assert tracker.counts["late"] == 0 and tracker.counts["filtered"] == tracker.counts["received"]
    assert track.cameras == ("north", "south")
    assert np.linalg.norm(track.position - truth) < 0.02
    assert np.linalg.norm(track.velocity - velocity) < 0.02
    # the same rays stamped on arrival put the drone elsewhere: the check above sees where in time each ray is
    _, late, truth, _ = fly(lambda cam, capture, arrival: arrival, south_latency=0.25)
    assert np.linalg.norm(late.position - truth) > 0.1
