#!/usr/bin/env python3
"""Fused-track accuracy and covariance honesty of segame_tracker on synthetic sightings.

The cameras are the bundled case study's directional mounts as the solver places them (each at its
mount_height, sweeping its planned schedule with an RLC-823A's 87 x 49 deg view, 15 fps, sightings
within 35 m). Sightings carry the angles of the true position plus Gaussian noise of exactly the
stated 1-sigmas (the detector's: 0.7 px centroid, a calibrated pan's 0.45 deg), after the detector's
1 s acquisition, each frame detected with probability 0.9, delivered 0.1-0.15 s after capture (`--latency
chain`: as late as on the live chain, lognormal with its median and 90th percentile, capped at its most, in
capture order per camera, so that many come after the tracker's wait and after the other camera's later ones).

Two kinds of flight, each with two cameras (d1, d3: 29 m apart) and three (d1, d2, d3):
- `cv`: Monte Carlo flights drawn from the filter's own model (constant velocity with white
  acceleration of the same q, the velocity drawn from the filter's prior for a new track), through the
  cameras' common ground; here the normalised estimation
  error squared (NEES) must sit in its chi-square band: at each instant, the mean over the flights
  that hold a 3-D track then lies in [chi2(0.025, M n) / M, chi2(0.975, M n) / M] (M flights, n = 6
  for the state, 3 for the position); about 95% of instants should, by construction of the band.
- paths: the plan's own attacker path (the LNE path a*, which keeps away from the sensors), the
  straight path a0 from start to goal, and a 20 m square loitered over the first two cameras' midpoint
  (90 deg turns), at 2 m/s and 8 m, repeated under fresh noise, with the tracker's default q.
Position error is scored against truth where at least two cameras report the drone (a sighting in
the last 0.2 s each) and every such camera is within 30 m; the figure is the RMS over those
instants, of the filtered state (at the newest filtered sighting) and of the state as published
(predicted `reorder_delay` ahead to the publish time).

    python scripts/bench/bench_tracker.py                 # ~1-2 min of CPU
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numpy as np
from scipy import stats
from segame_planner.bilevel import solve_game
from segame_planner.site import bundled_site, load_site
from segame_tracker import kalman
from segame_tracker.config import TrackerConfig
from segame_tracker.synthetic import SweepCamera, constant_velocity_truth, detector_sigmas, observe
from segame_tracker.tracker import FUSED, FusedTracker, Sighting

PLAN = "bench-plan"
TICK = 0.1  # [s] the node's publication period
SEEN_WINDOW = 0.2  # [s] a camera reports the drone if it sighted it this recently
SCORED_RANGE = 30.0  # [m]
CV_SPEED_SIGMA = 0.7  # [m/s] each axis: the cv flights' velocity, drawn from the filter's prior (set to this)


def case_study_cameras() -> tuple[dict[str, SweepCamera], np.ndarray]:
    site = load_site(bundled_site("case_study"))
    sol = solve_game(site)
    cams = {}
    for j, s in enumerate(site.sensors):
        if s.directional:
            x, y = sol.positions[j]
            cams[s.id] = SweepCamera(s.id, (float(x), float(y), s.mount_height), s.psi0, s.half_sweep, s.period,
                                     phase=0.013 * j)
    return cams, sol.path


LATENCY = {"chain": None}  # --latency chain: (median, 90th percentile, most) [s] of the live chain's rays


def arrival_times(seen: list, rng: np.random.Generator) -> list[tuple[float, int]]:
    """(arrival, index) of each sighting in `seen`, in arrival order. By default 0.10-0.15 s after capture; with
    --latency chain, lognormal with the live chain's median and 90th percentile, capped at its most, and in
    capture order per camera (one detector thread publishes its frames in turn: a ray held up holds up the
    camera's next ones too), so that many come after the tracker's wait and after later rays of the other."""
    chain = LATENCY["chain"]
    if chain is None:
        return sorted((o.sighting.t + rng.uniform(0.1, 0.15), i) for i, o in enumerate(seen))
    median, p90, most = chain
    spread = math.log(p90 / median) / stats.norm.ppf(0.9)
    last: dict[str, float] = {}
    out = []
    for i, o in sorted(enumerate(seen), key=lambda io: io[1].sighting.t):
        cam = o.sighting.camera_id
        came = max(last.get(cam, -math.inf), o.sighting.t + min(most, median * math.exp(spread * rng.normal())))
        last[cam] = came
        out.append((came, i))
    return sorted(out)


def with_false_blobs(seen: list, rng: np.random.Generator, rate: float, offset: float) -> tuple[list, set[int]]:
    """`seen` with, beside a `rate` fraction of its sightings, a false blob in the same frame under the same detector
    track, `offset` [rad] above the drone at its bearing (seed 101's cam_west on the live chain: 45 px, 2.25 deg);
    and the ids of the false blobs' Sighting objects."""
    out, false = [], set()
    for o in seen:
        out.append(o)
        if rng.random() < rate:
            s = o.sighting
            blob = Sighting(s.t, s.camera_id, s.plan_id, s.bearing, s.elevation + offset, s.bearing_sigma,
                            s.elevation_sigma, s.detector_track)
            out.append(type(o)(blob, o.truth))
            false.add(id(blob))
    return out, false


def innovations(tracker: FusedTracker, into: dict, false: set[int]) -> None:
    """Every update of every 3-D track into `into`, keyed (track, capture time, camera, arrival): (NIS, log det 2 pi S
    with S from the state before it, whether its sighting is a false blob)."""
    for track in tracker.tracks.values():
        if track.kind != FUSED:
            continue
        for before, step in zip(track.steps, track.steps[1:], strict=False):
            s = step.sighting
            if s is None:
                continue
            dt = step.t - before.t
            x, p = kalman.predict(before.x, before.p, dt, float(tracker.imm.effective_noise(before.modes.mu, dt)))
            h = kalman.angle_jacobian(x[None, 0:3], tracker.mounts[s.camera_id])[0]
            innovation = h @ p[0:3, 0:3] @ h.T + np.diag([s.bearing_sigma ** 2, s.elevation_sigma ** 2])
            into[(track.track_id, step.t, s.camera_id, id(s))] = (
                step.nis, float(np.linalg.slogdet(2 * math.pi * innovation)[1]), id(s) in false)


def fly(tracker: FusedTracker, cameras: list[SweepCamera], times: np.ndarray, states: np.ndarray,
        rng: np.random.Generator, blobs: tuple[float, float] = (0.0, 0.0)) -> list[dict]:
    """Run the tracker over one flight; one record per tick at which it holds a 3-D track (the last also holds the
    flight's updates, `innovations`, and its false blobs' count). `blobs`: (rate, offset) of with_false_blobs."""
    seen = observe(cameras, times, states[:, 0:3], rng, PLAN)
    seen, false = with_false_blobs(seen, rng, *blobs) if blobs[0] > 0 else (seen, set())
    updates: dict = {}
    arrivals = arrival_times(seen, rng)
    mounts = {c.camera_id: np.array(c.position) for c in cameras}
    tracker.set_plan(PLAN, mounts)
    cfg = tracker.cfg
    out, a = [], 0
    cam_times = {c.camera_id: np.array([o.sighting.t for o in seen if o.sighting.camera_id == c.camera_id])
                 for c in cameras}
    for now in np.arange(times[0] + TICK, times[-1] + 3.0, TICK):  # 3 s more: the late rays come in
        while a < len(arrivals) and arrivals[a][0] <= now:
            tracker.add(seen[arrivals[a][1]].sighting, now)
            a += 1
        tracker.advance(now)
        innovations(tracker, updates, false)
        tau = now - cfg.reorder_delay
        filtered, _ = tracker.snapshot(tau)
        published, _ = tracker.snapshot(now)
        fused = [(f, p) for f, p in zip(filtered, published, strict=True) if f.kind == FUSED]
        if not fused:
            continue
        if tau > times[-1]:
            continue
        truth_tau = np.array([np.interp(tau, times, states[:, i]) for i in range(6)])
        truth_now = np.array([np.interp(now, times, states[:, i]) for i in range(6)])
        f, p = min(fused, key=lambda fp: float(np.linalg.norm(fp[0].position - truth_tau[0:3])))
        reporting = [c for c in cameras
                     if np.any((cam_times[c.camera_id] <= tau) & (cam_times[c.camera_id] > tau - SEEN_WINDOW))]
        ranges = [float(np.linalg.norm(truth_tau[0:3] - np.array(c.position))) for c in reporting]
        err = np.concatenate((f.position, f.velocity)) - truth_tau
        out.append({"t": round(float(now - times[0]), 6), "two": len(reporting) >= 2 and max(ranges) <= SCORED_RANGE,
                    "err": float(np.linalg.norm(err[0:3])),
                    "err_now": float(np.linalg.norm(p.position - truth_now[0:3])),
                    "nees": float(err @ np.linalg.solve(f.covariance, err)),
                    "nees_pos": float(err[0:3] @ np.linalg.solve(f.covariance[0:3, 0:3], err[0:3]))})
    if out:
        out[-1].update(nis_sum=getattr(tracker, "nis_sum", 0.0), nis_count=getattr(tracker, "nis_count", 0),
                       late=tracker.counts["late"], refiltered=tracker.counts.get("refiltered", 0),
                       received=tracker.counts["received"], updates=updates, false_blobs=len(false),
                       gate_miss=tracker.counts["gate_miss"])
    return out


def cv_flights(cams: list[SweepCamera], runs: int, q: float, seed: int) -> list[list[dict]]:
    """Flights of the constant-velocity model, each through the cameras' common ground."""
    rng = np.random.default_rng(seed)
    centre = np.mean([c.position for c in cams[:2]], axis=0)
    out = []
    for _ in range(runs):
        velocity = rng.normal(0.0, CV_SPEED_SIGMA, 3)  # the filter's own prior on a new track's velocity
        speed = float(np.linalg.norm(velocity[0:2]))
        start = centre + np.array([0.0, 0.0, rng.uniform(4.0, 8.0)]) - 15.0 * velocity * np.array([1, 1, 0]) \
            / max(speed, 1e-9) + rng.normal(0.0, 3.0, 3) * np.array([1, 1, 0])
        times, states = constant_velocity_truth(rng, start, velocity, 30.0, q)
        tracker = FusedTracker(replace(TrackerConfig(), process_noise=q, manoeuvre_noise=q,
                                       initial_speed_sigma=CV_SPEED_SIGMA))
        out.append(fly(tracker, cams, times, states, rng))
    return out


def path_states(path: np.ndarray, speed: float, altitude: float = 8.0) -> tuple[np.ndarray, np.ndarray]:
    """Times (n,) and states (n, 6) along the polyline `path` (k, 2) at `speed` [m/s] and `altitude` [m]."""
    knots = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1)))) / speed
    times = np.arange(0.0, knots[-1], 0.01)
    pos = np.stack((np.interp(times, knots, path[:, 0]), np.interp(times, knots, path[:, 1]),
                    np.full(len(times), altitude)), axis=1)
    return times, np.concatenate((pos, np.gradient(pos, times, axis=0)), axis=1)


def path_flights(cams: list[SweepCamera], path: np.ndarray, speed: float, runs: int, seed: int,
                 altitude: float = 8.0) -> list[list[dict]]:
    """Flights along the polyline `path` (k, 2) at `speed` [m/s] and `altitude` [m], the tracker's defaults."""
    rng = np.random.default_rng(seed)
    times, states = path_states(path, speed, altitude)
    return [fly(FusedTracker(), cams, times, states, rng) for _ in range(runs)]


def clutter_cost(cams: list[SweepCamera], seconds: float, rate: float, seed: int) -> None:
    """CPU per sighting with the tracker at its cap: every camera reports `rate` rays a second in random
    directions, each under a detector track of its own for 1 s, so tracks start, pair and end all the time."""
    rng = np.random.default_rng(seed)
    tracker = FusedTracker()
    tracker.set_plan(PLAN, {c.camera_id: np.array(c.position) for c in cams})
    n, spent, peak = 0, 0.0, 0
    for k in range(int(seconds * rate)):
        t = k / rate
        batch = [Sighting(t, c.camera_id, PLAN, rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 0.6),
                          0.008, 0.002, 1 + int(t) * 1000 + int(rng.integers(0, 40))) for c in cams]
        start = time.process_time()
        for s in batch:
            tracker.add(s, t)
        tracker.advance(t)
        tracker.snapshot(t)
        spent += time.process_time() - start
        n += len(batch)
        peak = max(peak, len(tracker.tracks))
    print(f"clutter: {n} random rays from {len(cams)} cameras at {rate:.0f} Hz each: {1e6 * spent / n:.0f} us CPU "
          f"per sighting, at most {peak} tracks held (cap {tracker.cfg.max_tracks}), {tracker.counts['track_cap']} "
          f"refused at the cap, {tracker.counts['promoted']} false promotions")


FIT_SEEDS = tuple(range(1, 5))  # the training flights q is chosen on (innovations only, no truth)
CHECK_SEEDS = tuple(range(101, 109))  # the flights NEES and NIS are then shown on
HONESTY_SPEED = 2.0  # [m/s] the planner's attacker speed on its paths
SPACING = 2.0  # [s] between the states a flight's NEES mean is taken over (nearly independent)


def honesty_paths(pair: list[SweepCamera], path: np.ndarray) -> dict[str, np.ndarray]:
    """The planner's kinds of target, each where both cameras of `pair` see it: 10 m off their baseline's middle
    (on the baseline itself their rays are collinear), a straight 50 m leg along the baseline; a 20 m square
    loitered twice over the middle (90 deg corners); and the LNE path a*'s own shape, 20 m either side of its
    sharpest turn (its last 10 m, the hook onto the goal, left out), moved so that turn is at the leg's middle
    (a* itself keeps away from the sensors: no two cameras see it)."""
    a, b = (np.array(c.position[0:2]) for c in pair)
    along = (b - a) / np.linalg.norm(b - a)
    side = 0.5 * (a + b) + 10.0 * np.array([-along[1], along[0]])
    arc = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))))
    heading = np.unwrap(np.arctan2(np.diff(path[:, 1]), np.diff(path[:, 0])))
    turn = np.abs(np.convolve(np.diff(heading), np.ones(5), "same"))  # [rad] over 5 vertices
    turn[arc[1:-1] > arc[-1] - 10.0] = 0.0
    centre = int(np.argmax(turn)) + 1
    near = np.abs(arc - arc[centre]) <= 20.0
    return {"straight": side + np.outer([-25.0, 25.0], along),
            "turning": 0.5 * (a + b) + 10.0 * np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]] * 2 + [[1, 1]]),
            "planner path": path[near] - path[centre] + side}


def honesty_flights(pair: list[SweepCamera], polyline: np.ndarray, q: float | dict, seeds: tuple[int, ...],
                    blobs: tuple[float, float]) -> list[list[dict]]:
    """`q`: the single filter's q (both IMM modes), or a dict of TrackerConfig fields."""
    times, states = path_states(polyline, HONESTY_SPEED)
    cfg = replace(TrackerConfig(), **(q if isinstance(q, dict) else {"process_noise": q, "manoeuvre_noise": q}))
    return [fly(FusedTracker(cfg), pair, times, states, np.random.default_rng([seed, 36]), blobs) for seed in seeds]


def innovation_score(flights: list[list[dict]]) -> tuple[float, int, float, int, int]:
    """Over the flights' 3-D tracks' updates: mean log-likelihood of the innovations, their number, mean NIS, the
    false blobs taken into a 3-D track and the false blobs drawn."""
    rows = [v for f in flights if f and "updates" in f[-1] for v in f[-1]["updates"].values()]
    if not rows:
        return math.nan, 0, math.nan, 0, 0
    loglik = float(np.mean([-0.5 * (logdet + nis) for nis, logdet, _ in rows]))
    return (loglik, len(rows), float(np.mean([nis for nis, _, _ in rows])), sum(blob for _, _, blob in rows),
            sum(f[-1]["false_blobs"] for f in flights if f and "false_blobs" in f[-1]))


def spaced_nees(flights: list[list[dict]], key: str = "nees_pos") -> np.ndarray:
    """Each flight's NEES at ticks SPACING apart (nearly independent draws)."""
    out = []
    for flight in flights:
        last = -math.inf
        for rec in flight:
            if rec["t"] - last >= SPACING:
                out.append(rec[key])
                last = rec["t"]
    return np.array(out)


def honesty(cams: dict[str, SweepCamera], path: np.ndarray, grid: list[float], blobs: tuple[float, float]) -> None:
    """q chosen on FIT_SEEDS' flights of every kind by their NIS (no truth): the q whose mean NIS is nearest its
    expected 2; NEES and NIS against their 95 % bands on CHECK_SEEDS' flights, at that q and at the shipped default.
    (The innovations' likelihood per update, printed too, is no fair judge here: the gate drops the updates a small
    q cannot explain, so a smaller q keeps fewer and likelier ones.)"""
    pair = [cams["d1"], cams["d3"]]
    kinds = honesty_paths(pair, path)
    print(f"honesty: cameras d1, d3; {HONESTY_SPEED:g} m/s at 8 m; false blobs beside {100 * blobs[0]:.0f}% of the "
          f"sightings, {math.degrees(blobs[1]):.2f} deg above the drone; FIT seeds {FIT_SEEDS}, CHECK seeds "
          f"{CHECK_SEEDS}")
    fitted = []
    for q in grid:
        loglik, n, nis, taken, drawn = innovation_score(
            [f for poly in kinds.values() for f in honesty_flights(pair, poly, q, FIT_SEEDS, blobs)])
        print(f"  FIT q {q:g}: {n} updates, innovation log-likelihood {loglik:.3f} per update, NIS {nis:.3f}, "
              f"false blobs taken {taken} of {drawn}", flush=True)
        fitted.append((abs(nis - 2.0), q))
    chosen = min(fitted)[1]
    print(f"  chosen by the FIT flights' NIS nearest its expected 2: q {chosen:g} m^2/s^3")
    for q in dict.fromkeys((chosen, TrackerConfig().process_noise)):
        for kind, poly in kinds.items():
            check_line(f"CHECK q {q:g}, {kind}", honesty_flights(pair, poly, q, CHECK_SEEDS, blobs))


def honesty_imm(cams: dict[str, SweepCamera], path: np.ndarray, grid: list[dict], blobs: tuple[float, float],
                only: list[str]) -> None:
    """IMM settings chosen on FIT_SEEDS' flights of every kind (or those named in `only`) by truth (training
    flights): the setting whose worst kind's mean position NEES is nearest its expected 3 (|log(NEES / 3)|); then
    CHECK_SEEDS once at that setting."""
    pair = [cams["d1"], cams["d3"]]
    kinds = {k: v for k, v in honesty_paths(pair, path).items() if not only or k in only}
    print(f"honesty (IMM): cameras d1, d3; FIT seeds {FIT_SEEDS}, CHECK seeds {CHECK_SEEDS}")
    fitted = []
    for setting in grid:
        worst, parts = 0.0, []
        for kind, poly in kinds.items():
            flights = honesty_flights(pair, poly, setting, FIT_SEEDS, blobs)
            nees, nis = spaced_nees(flights), innovation_score(flights)[2]
            worst = max(worst, abs(math.log(np.mean(nees) / 3.0)) if len(nees) else math.inf)
            parts.append(f"{kind} NEES {np.mean(nees):.2f} NIS {nis:.3f}")
        print(f"  FIT {setting}: {'; '.join(parts)}; worst |log(NEES/3)| {worst:.3f}", flush=True)
        fitted.append((worst, len(fitted)))
    chosen = grid[min(fitted)[1]]
    print(f"  chosen on the FIT flights: {chosen}")
    for kind, poly in kinds.items():
        check_line(f"CHECK {kind}", honesty_flights(pair, poly, chosen, CHECK_SEEDS, blobs))


DIAGNOSE_SEEDS = 1000  # the first seed of --diagnose's flights: neither FIT nor CHECK flights


def diagnose(cams: dict[str, SweepCamera], path: np.ndarray, grid: list[dict], blobs: tuple[float, float],
             only: list[str], flights: int) -> None:
    """Each setting's mean position NEES on `flights` flights of each kind (seeds from DIAGNOSE_SEEDS on), with the
    standard error of the flights' own means: enough flights to tell a NEES of 2.3 from 3 where FIT's 4 and CHECK's 8
    cannot; nothing is chosen on them."""
    pair = [cams["d1"], cams["d3"]]
    kinds = {k: v for k, v in honesty_paths(pair, path).items() if not only or k in only}
    seeds = tuple(range(DIAGNOSE_SEEDS, DIAGNOSE_SEEDS + flights))
    for setting in grid:
        for kind, poly in kinds.items():
            flown = honesty_flights(pair, poly, setting, seeds, blobs)
            nees = spaced_nees(flown)
            means = [np.mean(spaced_nees([f])) for f in flown if f]
            print(f"  DIAGNOSE {setting}, {kind}: NEES (position, 3 dof) {np.mean(nees):.2f} over {len(nees)} states "
                  f"{SPACING:g} s apart of {len(means)} flights (seeds {seeds[0]}-{seeds[-1]}); the flights' means "
                  f"{np.mean(means):.2f} +- {np.std(means) / math.sqrt(len(means)):.2f} (standard error); NIS "
                  f"{innovation_score(flown)[2]:.3f}", flush=True)
            print(f"    {truth_acceleration_line(poly)}; {nees_by_age_line(flown)}", flush=True)


def truth_acceleration_line(polyline: np.ndarray) -> str:
    """The flight's true acceleration (its velocity's finite differences), away from and at its corners: whether a
    leg the filter's model gives white acceleration is flown with none."""
    times, states = path_states(polyline, HONESTY_SPEED)
    accel = np.linalg.norm(np.diff(states[:, 3:6], axis=0), axis=1) / np.diff(times)
    corner = accel > 1e-6
    return (f"truth: |acceleration| {np.max(accel[~corner]) if (~corner).any() else math.nan:.1e} m/s^2 at most on "
            f"{100 * np.mean(~corner):.1f} % of the flight, a velocity step of up to "
            f"{np.max(accel) * np.diff(times)[0] if corner.any() else 0.0:.2f} m/s at each of {int(corner.sum())} "
            "samples (its corners)")


AGE_BINS = (0.0, 2.0, 5.0, 10.0, math.inf)  # [s] since the flight's first 3-D track state


def nees_by_age_line(flights: list[list[dict]]) -> str:
    """Every tick's position NEES by the time since the flight's first 3-D state (a filter still converging from its
    triangulation would stand out in the first bin), where two cameras report and where one does."""
    rows = [(r["t"] - f[0]["t"], r["nees_pos"], r["two"]) for f in flights if f for r in f]
    age, nees, two = (np.array(c) for c in zip(*rows, strict=True))
    parts = []
    for lo, hi in zip(AGE_BINS, AGE_BINS[1:], strict=False):
        m = (age >= lo) & (age < hi)
        if m.any():
            both, one = m & two, m & ~two
            parts.append(f"{lo:g}-{hi:g} s {np.mean(nees[m]):.2f} ({m.sum()}; two cameras "
                         f"{np.mean(nees[both]) if both.any() else math.nan:.2f}, one "
                         f"{np.mean(nees[one]) if one.any() else math.nan:.2f})")
    return "every tick's NEES by age: " + ", ".join(parts)


def check_line(name: str, flights: list[list[dict]]) -> None:
    _, n, nis, taken, drawn = innovation_score(flights)
    nees = spaced_nees(flights)
    if not n or not len(nees):
        print(f"  {name}: no 3-D track")
        return
    nis_band = stats.chi2.ppf([0.025, 0.975], 2 * n) / n
    nees_band_m = stats.chi2.ppf([0.025, 0.975], 3 * len(nees)) / len(nees)
    frac, instants, _, _ = nees_band(flights, "nees_pos", 3)
    recs = [r for f in flights for r in f]
    rms = math.sqrt(np.mean([r["err"] ** 2 for r in recs]))
    two = spaced_nees([[r for r in f if r["two"]] for f in flights])
    one = spaced_nees([[r for r in f if not r["two"]] for f in flights])
    print(f"  {name}: NEES (position, 3 dof) {np.mean(nees):.2f} over {len(nees)} states {SPACING:g} s apart, band "
          f"[{nees_band_m[0]:.2f}, {nees_band_m[1]:.2f}]; {100 * frac:.1f}% of {instants} instants inside the band of "
          f"the mean over flights; largest {np.max(nees):.1f}; NIS {nis:.3f} over {n} updates, band "
          f"[{nis_band[0]:.3f}, {nis_band[1]:.3f}]; false blobs taken {taken} of {drawn}; error RMS {rms:.3f} m; NEES "
          f"where two cameras report {np.mean(two) if len(two) else math.nan:.2f} ({len(two)}), elsewhere "
          f"{np.mean(one) if len(one) else math.nan:.2f} ({len(one)})", flush=True)


def nees_band(flights: list[list[dict]], key: str, dof: int) -> tuple[float, int, float, float]:
    """Fraction of instants whose mean NEES over the flights holding a track is inside its 95% band,
    the number of instants, and the mean NEES over all samples with its band (as if independent)."""
    by_t: dict[float, list[float]] = {}
    for flight in flights:
        for rec in flight:
            by_t.setdefault(rec["t"], []).append(rec[key])
    inside = total = 0
    for values in by_t.values():
        m = len(values)
        if m < 5:
            continue
        lo, hi = stats.chi2.ppf([0.025, 0.975], m * dof) / m
        total += 1
        inside += lo <= float(np.mean(values)) <= hi
    everything = [v for vals in by_t.values() for v in vals]
    return inside / max(total, 1), total, float(np.mean(everything)), float(np.median(everything)) if everything \
        else math.nan


def report(name: str, flights: list[list[dict]], nees: bool) -> None:
    recs = [r for f in flights for r in f]
    two = [r for r in recs if r["two"]]
    rms = math.sqrt(np.mean([r["err"] ** 2 for r in two])) if two else math.nan
    rms_now = math.sqrt(np.mean([r["err_now"] ** 2 for r in two])) if two else math.nan
    p95 = float(np.percentile([r["err"] for r in two], 95)) if two else math.nan
    print(f"{name}: {len(flights)} flights, {len(recs)} ticks with a 3-D track, {len(two)} where >= 2 cameras "
          f"within {SCORED_RANGE:.0f} m report it")
    if not two:
        return
    print(f"  position error there: RMS {rms:.3f} m filtered (95th percentile {p95:.3f} m), RMS {rms_now:.3f} m "
          f"as published ({TrackerConfig().reorder_delay:.1f} s ahead)")
    ends = [f[-1] for f in flights if f and "nis_count" in f[-1]]
    n_nis = sum(e["nis_count"] for e in ends)
    if n_nis:
        lo, hi = stats.chi2.ppf([0.025, 0.975], 2 * n_nis) / n_nis
        print(f"  NIS of the updates of 3-D tracks (2 dof): mean {sum(e['nis_sum'] for e in ends) / n_nis:.3f} over "
              f"{n_nis}, 95% band of such a mean [{lo:.3f}, {hi:.3f}] (as if independent); sightings "
              f"{sum(e['received'] for e in ends)}, late {sum(e['late'] for e in ends)}, refiltered tracks "
              f"{sum(e['refiltered'] for e in ends)} times")
    if nees:
        for key, dof in (("nees", 6), ("nees_pos", 3)):
            frac, total, mean, median = nees_band(flights, key, dof)
            print(f"  NEES ({'state, 6' if dof == 6 else 'position, 3'} dof): mean {mean:.2f} (median {median:.2f}); "
                  f"{100 * frac:.1f}% of {total} instants inside the 95% band of the mean over flights")
        for key, dof in (("nees", 6), ("nees_pos", 3)):
            values = [r[key] for r in two]
            if values:
                inside = np.mean(np.array(values) <= stats.chi2.ppf(0.95, dof))
                print(f"  where two cameras report: {key} mean {np.mean(values):.2f} (expected {dof}), "
                      f"{100 * inside:.1f}% of samples below chi2(0.95, {dof})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40, help="Monte Carlo flights per camera set (cv)")
    ap.add_argument("--plan-runs", type=int, default=5, help="noise draws of the plan's path")
    ap.add_argument("--q", type=float, default=0.05, help="white-acceleration density of the cv flights and filter")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--latency", default="", help="'chain': rays as late as on the live chain (MEDIAN,P90,MOST "
                                                  "of --chain-latency), else 0.10-0.15 s")
    ap.add_argument("--chain-latency", default="1.05,1.8,2.65", help="[s] median, 90th percentile and most")
    ap.add_argument("--honesty", action="store_true", help="only q's fit on FIT_SEEDS and NEES/NIS on CHECK_SEEDS")
    ap.add_argument("--fit-q", type=float, nargs="+", default=[0.01, 0.02, 0.05, 0.1, 0.2, 0.5],
                    help="[m^2/s^3] the process noise densities the FIT flights choose among")
    ap.add_argument("--imm", type=str, nargs="+", default=[],
                    help="with --honesty: IMM settings to fit, each 'q_low,q_high,quiet_time,manoeuvre_time'")
    ap.add_argument("--kinds", nargs="+", default=[], choices=["straight", "turning", "planner path"],
                    help="with --imm: only these kinds of flight (default all)")
    ap.add_argument("--diagnose", type=int, default=0,
                    help="with --imm: only each setting's NEES on this many flights of each kind (seeds 1000 on)")
    ap.add_argument("--blob-rate", type=float, default=0.05, help="fraction of sightings with a false blob beside")
    ap.add_argument("--blob-offset", type=float, default=2.25, help="[deg] the false blob's elevation above the drone")
    args = ap.parse_args()
    if args.latency == "chain":
        LATENCY["chain"] = tuple(float(v) for v in args.chain_latency.split(","))
    t0 = time.process_time()
    cams, path = case_study_cameras()
    if args.honesty:
        blobs = (args.blob_rate, math.radians(args.blob_offset))
        if args.imm:
            names = ("process_noise", "manoeuvre_noise", "quiet_time", "manoeuvre_time")
            grid = [dict(zip(names, map(float, s.split(",")), strict=True)) for s in args.imm]
            if args.diagnose:
                diagnose(cams, path, grid, blobs, args.kinds, args.diagnose)
            else:
                honesty_imm(cams, path, grid, blobs, args.kinds)
        else:
            honesty(cams, path, args.fit_q, blobs)
        print(f"CPU {time.process_time() - t0:.1f} s")
        return
    sb, se = detector_sigmas()
    straight = np.array([path[0], path[-1]])
    print("case study mounts: " + ", ".join(f"{k} ({c.position[0]:.1f}, {c.position[1]:.1f}, {c.position[2]:.1f})"
                                              for k, c in cams.items()))
    print(f"sighting 1-sigma: bearing {math.degrees(sb):.3f} deg, elevation {math.degrees(se):.3f} deg")
    for label, ids in (("two cameras (d1, d3)", ["d1", "d3"]), ("three cameras (d1, d3, d2)", ["d1", "d3", "d2"])):
        subset = [cams[i] for i in ids]
        report(f"cv flights, q {args.q}, {label}", cv_flights(subset, args.runs, args.q, args.seed), nees=True)
        middle = np.mean([c.position[0:2] for c in subset[:2]], axis=0)
        loiter = middle + 10.0 * np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]] * 3 + [[1, 1]])
        for name, poly, speed in (("the LNE path a*", path, 2.0), ("the straight path a0", straight, 2.0),
                                  ("a 20 m square loiter, 3 laps, over the first two cameras' midpoint", loiter,
                                   2.0)):
            report(f"{name} at 2 m/s, 8 m, default q {TrackerConfig().process_noise}, {label}",
                   path_flights(subset, poly, speed, args.plan_runs, args.seed), nees=True)
    clutter_cost([cams[i] for i in ("d1", "d3", "d2")], 20.0, 30.0, args.seed)
    print(f"CPU {time.process_time() - t0:.1f} s")


if __name__ == "__main__":
    main()
