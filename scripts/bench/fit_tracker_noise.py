#!/usr/bin/env python3
"""The tracker's noise from live flights: bench_tracker_live.py --save's sightings filtered again by segame_tracker's
core (FusedTracker, as the node runs it) under each candidate process noise q and scale of the stated sighting
sigmas, scored against the sim's truth. The FIT flights choose (q, scales) by the likelihood of the 3-D tracks'
innovations (no truth in it); the CHECK flights (other sim seeds) then give NEES and NIS at that choice, each
against its 95 % band.

    python scripts/bench/fit_tracker_noise.py --fit run_1.npz run_2.npz --check run_101.npz run_102.npz
        [--q 0.005 0.01 ...] [--bearing-scale 0.5 0.7 1 ...] [--elevation-scale ...]
    python scripts/bench/fit_tracker_noise.py --synthetic 2 [--seconds 60]   # flights drawn in this script

`--synthetic N`: N FIT and N CHECK flights of bench_tracker_live.py's two_cameras geometry drawn here
(segame_tracker.synthetic: the drone on a 0.6 m circle of 16 s, angles with exactly their stated noise), a check of
the script itself: the chosen q is the one that fits that circle, not a figure of the live chain.

Per flight and candidate: the drone's 3-D tracks (median error under ON_DRONE m) at each update, filtered: position
NEES (3 dof; the mean over states 2 s apart, nearly independent, against its band), the NIS of the updates (2 dof)
and the innovations' log-likelihood sum(-0.5 (log det 2 pi S + NIS)), S from the state before each update predicted
by q.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.stats import chi2

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_tracker_live import ON_DRONE, truth_at  # noqa: E402
from segame_tracker import kalman  # noqa: E402
from segame_tracker.config import TrackerConfig  # noqa: E402
from segame_tracker.tracker import FUSED, FusedTracker, Sighting  # noqa: E402

SPACING = 2.0  # [s] between the states the NEES band is taken over


def replay(run: dict, config: TrackerConfig, bearing_scale: float, elevation_scale: float) -> dict:
    """Every 3-D track's updates, keyed (track id, time, camera): (t, x, p, nis, S's log det, camera), as filtered
    in capture order by the core; the sightings fed in capture order, each at its own stamp (the core's clock)."""
    tracker = FusedTracker(config)
    cameras = [str(c) for c in run["cameras"]]
    tracker.set_plan(str(run["plan_id"]), {c: m for c, m in zip(cameras, run["mounts"], strict=True)})
    rows = run["sightings"][np.argsort(run["sightings"][:, 0], kind="stable")]
    steps: dict[tuple, tuple] = {}

    def collect() -> None:
        for track in tracker.tracks.values():
            if track.kind != FUSED:
                continue
            for before, step in zip(track.steps, track.steps[1:], strict=False):
                if step.sighting is None:
                    continue
                s = step.sighting
                origin = tracker.mounts[s.camera_id]
                x, p = kalman.predict(before.x, before.p, step.t - before.t, config.process_noise)
                h = kalman.angle_jacobian(x[None, 0:3], origin)[0]
                innovation = h @ p[0:3, 0:3] @ h.T + np.diag([s.bearing_sigma ** 2, s.elevation_sigma ** 2])
                steps[(track.track_id, step.t, s.camera_id)] = (step.t, step.x, step.p, step.nis,
                                                               float(np.linalg.slogdet(2 * math.pi * innovation)[1]))

    for row in rows:
        t = float(row[0])
        tracker.add(Sighting(t, cameras[int(row[1])], str(run["plan_id"]), float(row[2]), float(row[3]),
                             bearing_scale * float(row[4]), elevation_scale * float(row[5]), int(row[6])), t)
        tracker.advance(t)
        collect()
    tracker.advance(float(rows[-1, 0]) + 10.0)
    return steps


def score(run: dict, steps: dict) -> dict:
    """NEES, NIS and log-likelihood over the drone's tracks' updates (within the truth's span)."""
    times, positions = run["truth_t"], run["truth_p"]
    by_track: dict[int, list] = {}
    for (tid, _, _), v in steps.items():
        if times[0] <= v[0] <= times[-1]:
            by_track.setdefault(tid, []).append(v)
    keep = []
    for rows in by_track.values():
        err = [np.linalg.norm(x[0:3] - truth_at(times, positions, t)) for t, x, *_ in rows]
        if np.median(err) < ON_DRONE:
            keep += rows
    if not keep:
        return {"n": 0}
    keep.sort(key=lambda v: v[0])
    t = np.array([v[0] for v in keep])
    d = np.array([v[1][0:3] for v in keep]) - truth_at(times, positions, t)
    nees = np.array([float(e @ np.linalg.solve(v[2][0:3, 0:3], e)) for e, v in zip(d, keep, strict=True)])
    nis = np.array([v[3] for v in keep])
    picked, last = [], -math.inf
    for k in range(len(t)):
        if t[k] - last >= SPACING:
            picked.append(k)
            last = t[k]
    return {"n": len(keep), "t": t, "nees": nees, "nis": nis, "picked": np.array(picked),
            "loglik": float(np.sum(-0.5 * (np.array([v[4] for v in keep]) + nis))),
            "rms": math.sqrt(float(np.mean(np.sum(d ** 2, axis=1))))}


def pooled(scores: list[dict]) -> dict:
    scores = [s for s in scores if s["n"]]
    if not scores:
        return {"n": 0}
    nees = np.concatenate([s["nees"] for s in scores])
    spaced = np.concatenate([s["nees"][s["picked"]] for s in scores])
    nis = np.concatenate([s["nis"] for s in scores])
    m = len(spaced)
    return {"n": len(nees), "loglik": sum(s["loglik"] for s in scores), "nees": float(np.mean(nees)),
            "nees_spaced": float(np.mean(spaced)), "m": m, "nees_band": chi2.ppf([0.025, 0.975], 3 * m) / m,
            "nis": float(np.mean(nis)), "nis_band": chi2.ppf([0.025, 0.975], 2 * len(nis)) / len(nis),
            "in_nees": float(np.mean((nees >= chi2.ppf(0.025, 3)) & (nees <= chi2.ppf(0.975, 3)))),
            "rms": math.sqrt(float(np.mean([s["rms"] ** 2 for s in scores])))}


def line(name: str, q: float, sb: float, se: float, p: dict) -> str:
    if not p["n"]:
        return f"{name} q {q:g} scales {sb:g}/{se:g}: no 3-D state of the drone"
    return (f"{name} q {q:g} scales {sb:g}/{se:g}: {p['n']} updates; log-lik {p['loglik']:.1f}; NIS {p['nis']:.3f} "
            f"band [{p['nis_band'][0]:.2f}, {p['nis_band'][1]:.2f}]; NEES {p['nees']:.2f} ({100 * p['in_nees']:.0f}% "
            f"in chi2(3) 95%), {p['m']} states {SPACING:g} s apart {p['nees_spaced']:.2f} band "
            f"[{p['nees_band'][0]:.2f}, {p['nees_band'][1]:.2f}]; error RMS {p['rms']:.3f} m")


def synthetic_run(seed: int, seconds: float) -> dict:
    """A flight in bench_tracker_live.py --save's format, drawn with segame_tracker.synthetic: two level cameras 6 m
    apart on the two_cameras site's huts, each sweeping +-10 deg at 4 frames/s, the drone circling 0.6 m about
    the point 3.8 m from both every 16 s."""
    from segame_tracker.synthetic import SweepCamera, observe

    rng = np.random.default_rng([seed, 36])
    centre = np.array([20.0, 14.75, 4.0])
    cameras = [SweepCamera("cam_west", (17.0, 17.0, 4.0), math.radians(-45.0), math.radians(10.0), 20.0,
                           hfov=math.radians(30.0), vfov=math.radians(17.0), fps=4.0, phase=0.05),
               SweepCamera("cam_east", (23.0, 17.0, 4.0), math.radians(-135.0), math.radians(10.0), 20.0,
                           hfov=math.radians(30.0), vfov=math.radians(17.0), fps=4.0, phase=0.17)]
    t = np.arange(0.0, seconds, 0.02)
    a = 2 * math.pi * t / 16.0 + rng.uniform(0, 2 * math.pi)
    positions = centre + 0.6 * np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
    sigmas = (math.radians(0.12), math.radians(0.01))
    seen = observe(cameras, t, positions, rng, "synthetic", sigmas, p_detect=0.5)
    rows = [(o.sighting.t, [c.camera_id for c in cameras].index(o.sighting.camera_id), o.sighting.bearing,
             o.sighting.elevation, o.sighting.bearing_sigma, o.sighting.elevation_sigma, o.sighting.detector_track,
             0.0, 0.0, 0.0) for o in seen]
    return {"sightings": np.array(rows).reshape(-1, 10), "cameras": np.array([c.camera_id for c in cameras]),
            "mounts": np.array([c.position for c in cameras]), "truth_t": t, "truth_p": positions,
            "plan_id": np.array("synthetic")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fit", nargs="*", default=[], help="bench_tracker_live.py --save files the noise is fitted on")
    ap.add_argument("--check", nargs="*", default=[], help="flights of other seeds it is checked on")
    ap.add_argument("--q", type=float, nargs="+", default=[0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5])
    ap.add_argument("--bearing-scale", type=float, nargs="+", default=[1.0])
    ap.add_argument("--elevation-scale", type=float, nargs="+", default=[1.0])
    ap.add_argument("--synthetic", type=int, default=0, help="N FIT and N CHECK flights drawn here instead")
    ap.add_argument("--seconds", type=float, default=60.0, help="[s] of each synthetic flight")
    args = ap.parse_args()
    if args.synthetic:
        fit_runs = [synthetic_run(k, args.seconds) for k in range(1, 1 + args.synthetic)]
        check_runs = [synthetic_run(k, args.seconds) for k in range(101, 101 + args.synthetic)]
    else:
        fit_runs = [dict(np.load(f)) for f in args.fit]
        check_runs = [dict(np.load(f)) for f in args.check]
    if not fit_runs:
        ap.error("--fit files or --synthetic N")
    base = TrackerConfig()
    results = []
    for q in args.q:
        for sb in args.bearing_scale:
            for se in args.elevation_scale:
                config = replace(base, process_noise=q)
                p = pooled([score(r, replay(r, config, sb, se)) for r in fit_runs])
                print(line("FIT", q, sb, se, p), flush=True)
                if p["n"]:
                    results.append((p["loglik"] / p["n"], q, sb, se))
    if not results:
        return 1
    _, q, sb, se = max(results)
    print(f"chosen by the FIT flights' innovation likelihood: q {q:g} m^2/s^3, sigma scales bearing {sb:g}, "
          f"elevation {se:g}")
    config = replace(base, process_noise=q)
    for name, runs in (("CHECK", check_runs), ("CHECK at the shipped q", check_runs)):
        if not runs:
            continue
        c = config if name == "CHECK" else base
        scales = (sb, se) if name == "CHECK" else (1.0, 1.0)
        print(line(name, c.process_noise, *scales, pooled([score(r, replay(r, c, *scales)) for r in runs])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
