"""The tracker core fusing two cameras' rays, checked against closed forms written here (not the tracker's
geometry): the intersection of two bearing lines by Cramer's rule, and a constant-velocity line."""

import math

import numpy as np
from scipy import stats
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


def fly(stamp_of, seconds: float = 6.0, south_latency: float = 0.8, arrival_of=None, noise: float = 0.0):
    """The drone on a line at 2.4 m/s; north's frames at 10 fps, south's at 15 fps from another phase, exact
    angles at each frame's capture time (plus `noise` times their sigmas, seeded); south's arrive `south_latency`
    after capture, north's 0.05 s (a loaded detector's and an idle one's; the tracker gets them in arrival order,
    and advances at 10 Hz as the node does). `stamp_of(camera, capture, arrival)` is the stamp the sighting
    carries; `arrival_of(camera, capture)`, when given, when it comes (None: never)."""
    start, velocity = np.array([6.0, 4.0, 6.0]), np.array([1.8, 1.6, 0.2])
    rng = np.random.default_rng(3)
    frames = [("north", t) for t in np.arange(0.0, seconds, 0.1)] + \
             [("south", t) for t in np.arange(0.033, seconds, 1 / 15)]
    arrival_of = arrival_of or (lambda cam, t: t + (south_latency if cam == "south" else 0.05))
    arrivals = [(arrival_of(cam, t), cam, t, rng.standard_normal(2)) for cam, t in frames]
    arrivals = [a for a in arrivals if a[0] is not None]
    arrivals += [(tick, "", 0.0, None) for tick in np.arange(0.0, seconds + 2.0, 0.1)]
    arrivals.sort(key=lambda a: (a[0], a[2]))
    tracker = FusedTracker()
    tracker.set_plan(PLAN, MOUNTS)
    for arrival, cam, t, draw in arrivals:
        if not cam:
            tracker.advance(arrival)
            continue
        s = exact(cam, start + velocity * t, t)
        tracker.add(Sighting(stamp_of(cam, t, arrival), s.camera_id, s.plan_id,
                             s.bearing + noise * draw[0] * s.bearing_sigma,
                             s.elevation + noise * draw[1] * s.elevation_sigma, s.bearing_sigma, s.elevation_sigma,
                             s.detector_track), arrival)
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


def stalled(cam: str, t: float) -> float | None:
    """South's detector stuck twice on one frame for 2 s (over max_reorder_delay, 1.5 s): that frame's ray
    comes 2 s after capture, the frames captured while it was stuck never (the detector judges the newest),
    and the next 0.3 s after capture again, in capture order. North's come 0.05 s after capture."""
    if cam == "north":
        return t + 0.05
    for stuck in (2.0, 4.0):
        if stuck <= t < stuck + 1 / 15:
            return t + 2.0
        if stuck + 1 / 15 <= t < stuck + 1.7:
            return None
    return t + 0.3


def test_a_ray_later_than_the_reorder_wait_is_filtered_at_its_capture_time():
    """The stuck frames' rays come after the track has filtered north's later ones: each is filtered from the
    track's state before its capture and north's later rays again after it, so the track ends exactly where the
    same rays filtered in capture order (south's all 0.3 s behind) put it. Dropped as late, it ends elsewhere."""
    capture = lambda cam, t, arrival: t  # noqa: E731
    tracker, track, truth, _ = fly(capture, arrival_of=stalled, noise=1.0)
    in_order = lambda cam, t: None if stalled(cam, t) is None else t + (0.3 if cam == "south" else 0.05)  # noqa: E731
    reference, ordered, _, _ = fly(capture, arrival_of=in_order, noise=1.0)
    assert tracker.counts["late"] == 0 and tracker.counts["refiltered"] >= 2
    assert reference.counts["refiltered"] == 0
    assert tracker.counts["filtered"] == reference.counts["filtered"] == reference.counts["received"]
    assert np.allclose(track.position, ordered.position, rtol=0.0, atol=1e-9)
    assert np.allclose(track.velocity, ordered.velocity, rtol=0.0, atol=1e-9)
    assert np.allclose(track.covariance, ordered.covariance, rtol=1e-9, atol=1e-12)
    error = track.position - truth  # within the track's own stated covariance (NEES, 3 dof, its 99.9 % quantile)
    assert error @ np.linalg.solve(track.covariance[0:3, 0:3], error) < stats.chi2.ppf(0.999, 3)
