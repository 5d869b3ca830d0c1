"""Covariance honesty of the tracker with late, out-of-order rays, by Monte Carlo with known truth: flights drawn
from the constant-velocity model the filter assumes (its q, its prior on the velocity), rays drawn with exactly
their stated sigmas and delivered as late as on the live chain (median 1.05 s, up to 2.65 s, in capture order per
camera). The normalised estimation error squared of the final state, one per flight, must average within
chi-square's 95% band for that many flights (scipy.stats, not the tracker's own quantiles), and so must the
normalised innovations of every update. Stamping the same rays on their arrival instead (filtering on arrival
time) must fall outside the band: the check can tell."""

import math
from dataclasses import replace

import numpy as np
from scipy import stats
from segame_tracker.config import TrackerConfig
from segame_tracker.synthetic import SweepCamera, constant_velocity_truth, observe
from segame_tracker.tracker import FUSED, FusedTracker, Sighting

PLAN = "plan-consistency"
Q = 0.05  # [m^2/s^3]
SPEED_SIGMA = 0.5  # [m/s] each axis
CAMERAS = [SweepCamera("west", (0.0, 0.0, 4.0), math.radians(45.0), fps=10.0),
           SweepCamera("east", (24.0, 0.0, 4.0), math.radians(135.0), fps=10.0, phase=0.037)]
LATENCY = (1.05, 1.8, 2.65)  # [s] median, 90th percentile, most: the live chain's (docs/tracker.md)
FLIGHTS = 16


def arrivals(seen, rng):
    median, p90, most = LATENCY
    spread = math.log(p90 / median) / stats.norm.ppf(0.9)
    last, out = {}, []
    for o in seen:  # time order
        cam = o.sighting.camera_id
        came = max(last.get(cam, -math.inf), o.sighting.t + min(most, median * math.exp(spread * rng.normal())))
        last[cam] = came
        out.append((came, o))
    return sorted(out, key=lambda a: a[0])


def flight(rng, on_arrival: bool):
    """(NEES of the final 3-D state, 6 dof; the tracker) of one flight; None when no 3-D track was held."""
    velocity = rng.normal(0.0, SPEED_SIGMA, 3)  # from the filter's own prior, as the state's noise is from its q
    start = np.array([12.0, 12.0, 6.0]) - 4.0 * velocity
    times, states = constant_velocity_truth(rng, start, velocity, 6.0, Q)
    seen = observe(CAMERAS, times, states[:, 0:3], rng, PLAN, sigmas=(0.004, 0.002), p_detect=1.0,
                   acquire_time=0.0)
    # the flights are one constant-velocity model's: both IMM modes are it
    tracker = FusedTracker(replace(TrackerConfig(), process_noise=Q, manoeuvre_noise=Q,
                                   initial_speed_sigma=SPEED_SIGMA))
    tracker.set_plan(PLAN, {c.camera_id: np.array(c.position) for c in CAMERAS})
    queue = arrivals(seen, rng)
    k = 0
    for now in np.arange(0.1, times[-1] + 3.0, 0.1):
        while k < len(queue) and queue[k][0] <= now:
            came, o = queue[k]
            s = o.sighting
            tracker.add(Sighting(came if on_arrival else s.t, s.camera_id, s.plan_id, s.bearing, s.elevation,
                                 s.bearing_sigma, s.elevation_sigma, s.detector_track), now)
            k += 1
        tracker.advance(now)
    fused = [t for t in tracker.tracks.values() if t.kind == FUSED]
    if len(fused) != 1:
        return None, tracker
    track = fused[0]
    truth = np.array([np.interp(track.t, times, states[:, i]) for i in range(6)])
    err = track.x - truth
    return float(err @ np.linalg.solve(track.p, err)), tracker


def run(on_arrival: bool, flights: int = FLIGHTS):
    rng = np.random.default_rng(20261224)
    nees, nis_sum, nis_count, late, refiltered = [], 0.0, 0, 0, 0
    for _ in range(flights):
        value, tracker = flight(rng, on_arrival)
        if value is not None:
            nees.append(value)
        nis_sum, nis_count = nis_sum + tracker.nis_sum, nis_count + tracker.nis_count
        late, refiltered = late + tracker.counts["late"], refiltered + tracker.counts["refiltered"]
    return np.array(nees), nis_sum / max(nis_count, 1), nis_count, late, refiltered


def band(samples: int, dof: int) -> tuple[float, float]:
    lo, hi = stats.chi2.ppf([0.025, 0.975], samples * dof) / samples
    return float(lo), float(hi)


def test_late_rays_keep_the_fused_track_honest():
    nees, nis, updates, late, refiltered = run(on_arrival=False)
    assert len(nees) >= FLIGHTS - 2, f"a 3-D track at the end of {len(nees)} of {FLIGHTS} flights"
    assert refiltered > 100 and late < 0.01 * updates, (refiltered, late, updates)
    lo, hi = band(len(nees), 6)
    assert lo <= float(np.mean(nees)) <= hi, f"NEES {np.mean(nees):.2f} outside [{lo:.2f}, {hi:.2f}]"
    lo, hi = band(updates, 2)
    assert lo <= nis <= hi, f"NIS {nis:.3f} outside [{lo:.3f}, {hi:.3f}] over {updates} updates"
    wrong, _, _, _, _ = run(on_arrival=True, flights=6)
    lo, hi = band(len(wrong), 6)
    assert not lo <= float(np.mean(wrong)) <= hi, f"rays stamped on arrival: NEES {np.mean(wrong):.2f} in band"
