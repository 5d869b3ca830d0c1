#!/usr/bin/env python3
"""The tracker on the whole simulated chain: two cameras of the shipped facility see one drone, and their
rays must fuse into one 3-D track; its position is scored against the sim's truth.

What runs is what a user runs: ros2_ws/src/segame_bringup/config/sim_facility.yaml through the supervisor (the
planner solving the airfield and publishing its plan, the sim serving the plan's cameras as fake RLC-823As, a
ptz_driver and a detector per camera, each its own process, from the shipped parameter files), and the
`tracker` with ros2_ws/src/segame_tracker/config/tracker.yaml. The only changes: the sim serves the two cameras
asked (`--cameras`) at `--width`x`--height`, `--fps`, and flies the drone on its pose input (as the red team
would). The drone holds a small circle (`--radius`, `--circle-period`) about the point both cameras see most of
their sweeps (`common_point`: within `--max-range` of both, in line of sight and inside both vertical views, rays
crossing at >= 30 deg), at the cameras' height unless `--altitude`, so it moves against the background. The
bench waits on events (the plan; each detector's judged frames and learnt background), not fixed sleeps, and
names why a camera reported nothing. With `--cue` the drivers cue (`cue_mode: on_confirm`) and each cue is scored:
the drone in the central third of the cued camera's frame, and the camera's return to psi(t) afterwards.

Printed: per camera, sightings, those on the drone (3 deg of truth at their stamp) and the capture-stamp lag
that fits truth best (a stamp late by L shows as a bearing error of L times the drone's angular rate); the
tracker's counters; the time from the drone's arrival to the first fused (3-D) track and to the first confirmed
one; the RMS position error of every fused track message against truth at its stamp, and of the filtered state
(the track at its last update), where two cameras updated it within 30 m; NEES and the tracker's NIS with their
95 % bands.

    python scripts/bench/bench_tracker_live.py [--seconds 60] [--cameras ptzcam01,ptzcam03]   # ~2-4 min of CPU
"""

from __future__ import annotations

import argparse
import math
import os
import random
import re
import secrets
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[2]
DESCRIPTION = REPO / "ros2_ws/src/segame_bringup/config/sim_facility.yaml"
SITE = REPO / "ros2_ws/src/segame_planner/sites/airfield.yaml"
TRACKER_PARAMS = REPO / "ros2_ws/src/segame_tracker/config/tracker.yaml"
DRONE_SPAN = 0.09  # [m] the sim's Crazyflie, rotor to rotor
MIN_CROSSING = math.radians(30.0)  # [rad] the two rays' horizontal crossing angle
MATCH = math.radians(3.0)  # [rad] a sighting on the drone
ON_DRONE = 2.0  # [m] a 3-D track whose median error is under this is the drone's
PLACEMENT_GAP = 1.0  # [s] the detector node's default max_state_gap


def two_camera_site() -> dict:
    """`--site two_cameras`: two huts 12 m apart, a camera on each one's south wall sweeping +-10 deg about the
    point between them (the planner puts the cameras on the huts' facing walls, 6 m apart: the drone 3.8 m from
    both, 14 px at 320 px across 30 deg). The airfield's cameras stand 29-38 m apart."""
    return {
        "name": "two_cameras",
        "map": {"x_min": 0.0, "x_max": 40.0, "y_min": 0.0, "y_max": 25.0},
        "attacker": {"start": [3.0, 3.0], "goal": [37.0, 3.0], "max_speed": 2.5, "horizon": 20.0, "steps": 20,
                     "clearance": 1.0},
        "sensor_types": {"directional": {"range": 35.0, "fov_deg": 30.0, "half_sweep_deg": 10.0}},
        "buildings": [{"id": "hut_west", "vertices": [[11, 13], [17, 13], [17, 17], [11, 17]]},
                      {"id": "hut_east", "vertices": [[23, 13], [29, 13], [29, 17], [23, 17]]}],
        "sensors": [{"id": "cam_west", "kind": "directional", "building": "hut_west", "psi0_deg": 320.2,
                     "pan_rate_deg_s": 2, "position": [14.0, 13.0]},
                    {"id": "cam_east", "kind": "directional", "building": "hut_east", "psi0_deg": 219.8,
                     "pan_rate_deg_s": 2, "position": [26.0, 13.0]}],
    }


def seconds_of(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def joint_view_fraction(points: np.ndarray, mounts: list, schedules: list, half_view: float,
                        horizon: float = 300.0) -> np.ndarray:
    """Share of the next `horizon` seconds during which every camera's view (its pan psi(t) +- `half_view`, each
    schedule (psi0, half_sweep, period, epoch)) holds each of `points` (n, 2)."""
    from segame_common.pan_schedule import pan_angle

    t = time.time() + np.arange(0.0, horizon, 0.1)
    inside = np.ones((len(points), len(t)), dtype=bool)
    for mount, (psi0, half, period, epoch) in zip(mounts, schedules, strict=True):
        bearing = np.arctan2(points[:, 1] - mount[1], points[:, 0] - mount[0])
        pan = pan_angle(t - epoch, psi0, half, period)
        off = (bearing[:, None] - pan[None, :] + math.pi) % (2 * math.pi) - math.pi
        inside &= np.abs(off) < half_view
    return inside.mean(axis=1)


def common_point(site, mounts: list, schedules: list, hfov: float, width: int, max_range: float,
                 altitude: float | None, min_pixels: float, height: int | None = None,
                 radius: float = 0.0) -> tuple[np.ndarray, float]:
    """The point at `altitude` (None: the mounts' mean height) both cameras see for the largest share of their
    sweeps (10% margin inside the view's edges), outside every building and in line of sight of both, no further
    than `max_range` and than where the drone spans `min_pixels`, its rays crossing at >= MIN_CROSSING, and inside
    both cameras' vertical view (the sim's cameras do not tilt: at 30 deg across 16:9 they see 8.6 deg above and
    below the horizon) with the same margin wherever the drone is on its circle of `radius`; and that share."""
    from segame_planner.site import segments_hit_building

    if altitude is None:
        altitude = float(np.mean([m[2] for m in mounts]))
    vertical = math.atan(math.tan(hfov / 2) * (height or width * 9 / 16) / width)  # [rad] half the vertical view
    reach = min(max_range, DRONE_SPAN / (min_pixels * hfov / width))
    a, b = (np.asarray(m[:2], dtype=float) for m in mounts)
    lo, hi = np.minimum(a, b) - reach, np.maximum(a, b) + reach
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0], 0.25), np.arange(lo[1], hi[1], 0.25))
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    ra, rb = np.linalg.norm(pts - a, axis=1), np.linalg.norm(pts - b, axis=1)
    ua, ub = (pts - a) / ra[:, None].clip(1e-9), (pts - b) / rb[:, None].clip(1e-9)
    crossing = np.arccos(np.clip(np.abs(np.einsum("ni,ni->n", ua, ub)), 0.0, 1.0))
    keep = (ra <= reach) & (rb <= reach) & (ra > 2.0) & (rb > 2.0) & (crossing >= MIN_CROSSING)
    for r, m in ((ra, mounts[0]), (rb, mounts[1])):  # the steepest the drone is seen at, nearest on its circle
        keep &= np.arctan2(abs(altitude - m[2]), np.maximum(r - radius, 1e-3)) <= 0.9 * vertical
    x0, x1, y0, y1 = site.bounds
    keep &= (pts[:, 0] > x0 + 1) & (pts[:, 0] < x1 - 1) & (pts[:, 1] > y0 + 1) & (pts[:, 1] < y1 - 1)
    pts, ra, rb = pts[keep], ra[keep], rb[keep]
    clear = np.ones(len(pts), dtype=bool)
    for building in site.buildings:
        inside = np.all(building.A @ pts.T <= building.b[:, None] + 0.5, axis=0)
        clear &= ~inside
        for m in (a, b):  # the mount is on a wall: the sight line starts 5 cm out towards the point
            start = m + 0.05 * (pts - m) / np.linalg.norm(pts - m, axis=1)[:, None]
            clear &= ~segments_hit_building(start, pts, building)
    pts, ra, rb = pts[clear], ra[clear], rb[clear]
    if not len(pts):
        raise SystemExit(f"no point within {reach:.1f} m of both cameras ({a}, {b}) is in the sight and the "
                         "vertical view of both")
    share = joint_view_fraction(pts, mounts, schedules, 0.9 * hfov / 2)
    best = np.lexsort((np.maximum(ra, rb), -np.round(share, 2)))[0]
    return np.array([*pts[best], altitude]), float(share[best])


class Listener:
    """What the chain publishes, collected by one rclpy node of this process."""

    def __init__(self, cameras: list[str]) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry
        from segame_common.qos import EVENT_QOS, PLAN_QOS, STATE_QOS
        from segame_msgs.msg import CameraTruth, FusedTrackArray, PtzState, SensorMountArray, SightingArray

        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node("bench_tracker_live")
        self.plans, self.odometry, self.sightings, self.tracks, self.diagnostics = [], [], [], [], {}
        self.history: dict[str, list[tuple[float, dict]]] = {}  # status name -> (arrival, values), every message
        self.truth = {c: [] for c in cameras}
        self.states = {c: [] for c in cameras}
        self.node.create_subscription(SensorMountArray, "/segame/plan/mounts", self.plans.append, PLAN_QOS)
        self.node.create_subscription(Odometry, "/segame/sim/truth", self.odometry.append, STATE_QOS)
        self.arrivals: list[float] = []  # [s] when each of `sightings` came
        self.node.create_subscription(SightingArray, "/segame/sightings", self._on_sightings, EVENT_QOS)
        self.node.create_subscription(FusedTrackArray, "/segame/tracks", self.tracks.append, STATE_QOS)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, EVENT_QOS)
        for c in cameras:
            self.node.create_subscription(CameraTruth, f"/segame/sim/{c}/truth", self.truth[c].append, EVENT_QOS)
            self.node.create_subscription(PtzState, f"/segame/ptz/{c}/state", self.states[c].append, STATE_QOS)

    def _on_sightings(self, msg) -> None:
        self.sightings.append(msg)
        self.arrivals.append(time.time())

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            self.diagnostics[status.name] = values
            self.history.setdefault(status.name, []).append((time.time(), values))

    def spin_for(self, seconds: float, poll=None) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.rclpy.spin_once(self.node, timeout_sec=0.02)
            if poll is not None:
                poll()

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def truth_arrays(odometry: list) -> tuple[np.ndarray, np.ndarray]:
    rows = sorted(((seconds_of(m.header.stamp), m.pose.pose.position) for m in odometry), key=lambda r: r[0])
    t = np.array([r[0] for r in rows])
    keep = np.concatenate(([True], np.diff(t) > 0))
    return t[keep], np.array([(p.x, p.y, p.z) for _, p in rows])[keep]


def truth_at(times: np.ndarray, positions: np.ndarray, t) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    return np.stack([np.interp(t, times, positions[:, i]) for i in range(3)], axis=-1)


def angle_errors(stamps: np.ndarray, measured: np.ndarray, mount, times: np.ndarray,
                 positions: np.ndarray) -> np.ndarray:
    """(bearing, elevation) measured less the truth's from `mount` at `stamps` (n, 2) [rad]."""
    d = truth_at(times, positions, stamps) - np.asarray(mount)
    true = np.stack([np.arctan2(d[:, 1], d[:, 0]), np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1]))], axis=1)
    e = measured - true
    e[:, 0] = (e[:, 0] + math.pi) % (2 * math.pi) - math.pi
    return e


def true_pans(listener: Listener, camera: str, stamps: np.ndarray) -> np.ndarray:
    """The camera's true pan (the sim's CameraTruth) at `stamps` [rad], unwrapped and interpolated."""
    rows = sorted((seconds_of(m.header.stamp), m.pan) for m in listener.truth[camera])
    t = np.array([r[0] for r in rows])
    return np.interp(stamps, t, np.unwrap([r[1] for r in rows])) if len(rows) > 1 else np.full(len(stamps), np.nan)


def camera_lines(listener: Listener, mounts: dict, times: np.ndarray, positions: np.ndarray, min_pixels: float,
                 min_rate: float) -> list[str]:
    """Per camera: sightings, those on the drone, their angle errors against the stated sigmas, the capture-stamp
    lag that fits truth best, and the pan the detector placed each frame at against the sim's true pan."""
    lines = []
    for cam, mount in mounts.items():
        own = [s for a in listener.sightings for s in a.sightings if s.camera_id == cam]
        own = [s for s in own if times[0] + 1 <= seconds_of(s.header.stamp) <= times[-1] - 1]
        stamps = np.array([seconds_of(s.header.stamp) for s in own])
        measured = np.array([(s.bearing, s.elevation) for s in own]).reshape(-1, 2)
        sigmas = np.array([(s.bearing_stddev, s.elevation_stddev) for s in own]).reshape(-1, 2)
        on = np.abs(angle_errors(stamps, measured, mount, times, positions)[:, 0]) < MATCH
        if not on.any():
            lines += [f"{cam}: {len(own)} sightings, none on the drone",
                      why_no_sightings(listener, cam, times[0] + 1, times[-1] - 1, min_pixels, min_rate),
                      state_line(listener, cam, times[0] + 1, times[-1] - 1)]
            continue
        e = angle_errors(stamps[on], measured[on], mount, times, positions)
        lags = np.arange(-1.0, 1.0001, 0.01)
        fit = [float(np.sqrt(np.mean(angle_errors(stamps[on] + lag, measured[on], mount, times, positions)[:, 0] ** 2)))
               for lag in lags]
        pan = np.array([s.pan_at_capture for s, o in zip(own, on, strict=True) if o])
        pan_error = (pan - true_pans(listener, cam, stamps[on]) + math.pi) % (2 * math.pi) - math.pi
        nis = float(np.mean(np.sum((e / sigmas[on]) ** 2, axis=1)))
        deg = math.degrees
        lines.append(
            f"{cam}: {len(own)} sightings, {int(on.sum())} on the drone; bearing error RMS "
            f"{deg(math.sqrt(np.mean(e[:, 0] ** 2))):.3f} deg, elevation {deg(math.sqrt(np.mean(e[:, 1] ** 2))):.3f} "
            f"deg (mean {deg(np.mean(e[:, 1])):+.3f}); stated sigmas median {deg(np.median(sigmas[:, 0])):.3f} / "
            f"{deg(np.median(sigmas[:, 1])):.3f} deg; mean NIS {nis:.1f} (2 expected); stamp lag fitting truth best "
            f"{lags[int(np.argmin(fit))]:+.2f} s; pan at capture less the sim's true pan: mean "
            f"{deg(np.nanmean(pan_error)):+.3f} deg, RMS {deg(math.sqrt(np.nanmean(pan_error ** 2))):.3f} deg")
        lines.append(state_line(listener, cam, times[0] + 1, times[-1] - 1))
    return lines


INTRINSICS = REPO / "ros2_ws/src/segame_detector/config/intrinsics_sim_640x360_30deg.yaml"  # facility_detector.yaml's


def stage_lines(listener: Listener, mounts: dict, times: np.ndarray, positions: np.ndarray, width: int,
                height: int) -> list[str]:
    """Each sighting on the drone taken apart against the sim's truth of the frame it was measured in (its
    CameraTruth, matched by stamp): the stamp (sighting less frame), the geometry (the ray the detector's intrinsics
    give the frame's true pixel at its true pan, less the direction from the plan's mount to the drone's truth at
    the frame's stamp: scaling, principal point, tilt, mount height), the centroid (sighting's pixel less the
    frame's), the pan (pan at capture less true), the conversion (the sighting's angles less the ray of its own
    pixel at its pan at capture) and the whole error against truth at the sighting's stamp. Elevation in px is
    the angle times the focal length."""
    from segame_detector.intrinsics import CameraGeometry, load_intrinsics

    g = CameraGeometry.from_file(load_intrinsics(INTRINSICS)).scaled_to(width, height)
    deg = math.degrees
    out = []
    for cam, mount in mounts.items():
        frames = sorted(((seconds_of(m.header.stamp), m) for m in listener.truth[cam]
                         if m.status == m.STATUS_IN_VIEW), key=lambda r: r[0])
        if not frames:
            continue
        ft = np.array([f[0] for f in frames])
        own = [s for a in listener.sightings for s in a.sightings if s.camera_id == cam
               and times[0] <= seconds_of(s.header.stamp) <= times[-1]]
        rows = []
        for s in own:
            t = seconds_of(s.header.stamp)
            k = int(np.argmin(np.abs(ft - t)))
            ft_k, m = frames[k]
            if abs(ft_k - t) > 0.05 or math.hypot(s.u - m.u, s.v - m.v) > max(3.0, m.size):
                continue
            d = truth_at(times, positions, ft_k) - np.asarray(mount)
            true = (math.atan2(d[1], d[0]), math.atan2(d[2], math.hypot(d[0], d[1])))
            b_px, e_px = g.bearing_elevation(np.array([[m.u, m.v]]), m.pan)
            b_own, e_own = g.bearing_elevation(np.array([[s.u, s.v]]), s.pan_at_capture)
            whole = angle_errors(np.array([t]), np.array([[s.bearing, s.elevation]]), mount, times, positions)[0]
            wrap = lambda a: (a + math.pi) % (2 * math.pi) - math.pi  # noqa: E731
            rows.append((t - ft_k, wrap(b_px[0] - true[0]), e_px[0] - true[1], s.u - m.u, s.v - m.v,
                         wrap(s.pan_at_capture - m.pan), wrap(s.bearing - b_own[0]), s.elevation - e_own[0],
                         whole[0], whole[1]))
        if not rows:
            out.append(f"stages {cam}: no sighting on the drone matched to a frame's truth")
            continue
        r = np.array(rows)
        ms = lambda x: f"{np.mean(x):+.3f} / {math.sqrt(np.mean(x ** 2)):.3f}"  # noqa: E731
        f = g.focal
        out.append(
            f"stages {cam} ({len(r)} sightings; mean / RMS): stamp less frame {ms(r[:, 0] * 1e3)} ms; geometry "
            f"bearing {ms(r[:, 1] * f)} px, elevation {ms(r[:, 2] * f)} px; centroid u {ms(r[:, 3])} px, v "
            f"{ms(r[:, 4])} px (v down); pan {ms(r[:, 5] * f)} px; conversion bearing {ms(r[:, 6] * f)} px, "
            f"elevation {ms(r[:, 7] * f)} px; whole error bearing {ms(r[:, 8] * f)} px, elevation "
            f"{ms(r[:, 9] * f)} px ({deg(math.sqrt(np.mean(r[:, 9] ** 2))):.3f} deg)")
    return out


def state_line(listener: Listener, cam: str, t0: float, t1: float) -> str:
    """The driver's PtzState readings placed at each of the sim's frame instants as the detector places a frame
    (segame_detector's PanHistory, with the node's default max_state_gap), against the sim's true pan of that
    frame, and the 1-sigma the placement states: the pan part of every sighting's bearing error, with or without
    sightings."""
    from segame_detector.pan_history import PanHistory

    history = PanHistory(max_gap=PLACEMENT_GAP, keep=math.inf)
    states = sorted((seconds_of(m.header.stamp), m.measured_pan, m.measured_pan_stddev) for m in listener.states[cam]
                    if m.measured_valid)
    for t, pan, sigma in states:
        history.add(t, pan, sigma)
    readings = np.array(sorted({t for t, _, _ in states}))
    frames = sorted({(seconds_of(m.header.stamp), m.pan) for m in listener.truth[cam]
                     if t0 <= seconds_of(m.header.stamp) <= t1})
    placed = [(history.placed(t), pan) for t, pan in frames]
    kept = [(p, pan) for p, pan in placed if p is not None]
    if len(readings) < 2 or not kept:
        return f"  {cam} PtzState: {len(readings)} readings, {len(kept)} of {len(frames)} frames placed"
    err = np.array([(p.pan - pan + math.pi) % (2 * math.pi) - math.pi for p, pan in kept])
    sigma = np.array([p.sigma for p, _ in kept])
    gaps = "/".join(f"{g:.3f}" for g in np.percentile(np.diff(readings), [50, 90, 100]))
    deg = math.degrees
    return (f"  {cam} PtzState: {len(readings)} readings, gaps median/90th/max {gaps} s; {len(kept)} of {len(frames)} "
            f"frames placed: pan less the true pan mean {deg(np.mean(err)):+.3f} deg, RMS "
            f"{deg(math.sqrt(np.mean(err ** 2))):.3f} deg; stated 1-sigma median {deg(np.median(sigma)):.3f} deg; "
            f"NIS {np.mean((err / sigma) ** 2):.2f} (1 expected)")


def track_lines(listener: Listener, times: np.ndarray, positions: np.ndarray, arrived: float,
                q: float, mounts: dict) -> list[str]:
    """The fused (3-D) tracks against truth: per track id, and over the drone's own (those whose median error is
    under ON_DRONE m; the others are tracks of clutter rays paired across the cameras)."""
    fused = [(seconds_of(m.header.stamp), t) for m in listener.tracks for t in m.tracks
             if t.kind == t.KIND_FUSED and times[0] <= seconds_of(m.header.stamp) <= times[-1]]
    ids = {t.track_id for m in listener.tracks for t in m.tracks}
    out = [f"tracks: {len(ids)} ids, {len({t.track_id for _, t in fused})} ever 3-D; "
           f"{len(fused)} fused track states published"]
    if not fused:
        return out
    stamps = np.array([s for s, _ in fused])
    pos = np.array([(t.position.x, t.position.y, t.position.z) for _, t in fused])
    err = np.linalg.norm(pos - truth_at(times, positions, stamps), axis=1)
    nees = np.array([float(d @ np.linalg.solve(np.array(t.covariance).reshape(6, 6)[0:3, 0:3], d))
                     for (_, t), d in zip(fused, pos - truth_at(times, positions, stamps), strict=True)])
    track_ids = np.array([t.track_id for _, t in fused])
    drone = np.zeros(len(fused), dtype=bool)
    for tid in sorted(set(track_ids)):
        own = track_ids == tid
        drone |= own & (np.median(err[own]) < ON_DRONE)
        out.append(f"  3-D track {tid}: {int(own.sum())} states over {np.ptp(stamps[own]):.1f} s, error median "
                   f"{np.median(err[own]):.2f} m, max {np.max(err[own]):.2f} m")
    if not drone.any():
        out.append(f"no 3-D track on the drone (median error under {ON_DRONE} m)")
        return out
    confirmed = [s for (s, t), d in zip(fused, drone, strict=True) if d and t.confirmed]
    out.append(f"first 3-D state of the drone {stamps[drone].min() - arrived:.1f} s after it reached its circle, "
               f"first confirmed {(min(confirmed) - arrived) if confirmed else math.nan:.1f} s; "
               f"{100 * drone.sum() / len(stamps[(stamps >= stamps[drone].min())]):.0f}% of the 3-D states since")
    e = err[drone]
    out.append(f"the drone's 3-D states against truth at their stamps: RMS {math.sqrt(np.mean(e ** 2)):.3f} m, "
               f"median {np.median(e):.3f} m, 95th pct {np.percentile(e, 95):.3f} m over {int(drone.sum())} states "
               f"({np.ptp(stamps[drone]):.0f} s); all 3-D states: RMS {math.sqrt(np.mean(err ** 2)):.3f} m")
    filtered = [filtered_state(t, s, q) for (s, t), d in zip(fused, drone, strict=True) if d]
    at = np.array([f[0] for f in filtered])
    d_f = np.array([f[1] for f in filtered]) - truth_at(times, positions, at)
    nees_f = np.array([float(d @ np.linalg.solve(f[2], d)) for f, d in zip(filtered, d_f, strict=True)])
    out.append(f"position NEES (3 expected): {nees_band(nees[drone], stamps[drone])} as published; "
               f"{nees_band(nees_f, at)} as filtered (each state taken back to its last update, "
               f"{np.median(stamps[drone] - at):.2f} s earlier at the median; error there RMS "
               f"{math.sqrt(np.mean(np.sum(d_f ** 2, axis=1))):.3f} m)")
    return out + [two_camera_line([t for (_, t), d in zip(fused, drone, strict=True) if d], stamps[drone],
                                  filtered, times, positions, mounts)]


def two_camera_line(tracks: list, stamps: np.ndarray, filtered: list, times: np.ndarray, positions: np.ndarray,
                    mounts: dict, reach: float = 30.0) -> str:
    """Issue 36's figure: the drone's 3-D states that two cameras updated (`cameras`), with the drone within `reach`
    of both, against truth, as published and as filtered (at their last update), with the filtered NEES."""
    both = np.array([len(t.cameras) >= 2 for t in tracks])
    truth = truth_at(times, positions, stamps)
    near = np.max([np.linalg.norm(truth - np.asarray(m), axis=1) for m in mounts.values()], axis=0) <= reach
    keep = both & near
    if not keep.any():
        return f"no 3-D state of the drone updated by two cameras within {reach:g} m"
    pub = np.array([(t.position.x, t.position.y, t.position.z) for t in tracks])[keep] - truth[keep]
    at = np.array([f[0] for f in filtered])[keep]
    d_f = np.array([f[1] for f in filtered])[keep] - truth_at(times, positions, at)
    nees_f = np.array([float(d @ np.linalg.solve(f[2], d)) for f, d in
                       zip([f for f, k in zip(filtered, keep, strict=True) if k], d_f, strict=True)])
    rms = lambda d: math.sqrt(np.mean(np.sum(d ** 2, axis=1)))  # noqa: E731
    return (f"two cameras, <= {reach:g} m from both: {int(keep.sum())} states; position error RMS {rms(d_f):.3f} m "
            f"filtered, {rms(pub):.3f} m as published; NEES as filtered {nees_band(nees_f, at)}")


CUE_LINE = re.compile(r"^\[\w+\] \[(?P<stamp>[0-9.]+)\] \[[^]]*\]: (\S+: )?cue on track (?P<track>\d+) "
                      r"(?P<what>for at most|ends after)")
BACK_WITHIN = math.radians(1.0)  # [rad] back on the schedule: within this of psi(t) ...
BACK_HOLD = 2.0  # [s] ... and staying so this long (bench_cue.py's definition)


def pair_line(listener: Listener, mounts: dict, times: np.ndarray, positions: np.ndarray, params: dict) -> str:
    """How close in capture time the two cameras' sightings of the drone (MATCH of truth) came: a 3-D track starts
    only from two rays within the tracker's pair_window."""
    stamps = []
    for cam, mount in mounts.items():
        own = [s for a in listener.sightings for s in a.sightings if s.camera_id == cam
               and times[0] <= seconds_of(s.header.stamp) <= times[-1]]
        t = np.array([seconds_of(s.header.stamp) for s in own])
        measured = np.array([(s.bearing, s.elevation) for s in own]).reshape(-1, 2)
        on = np.abs(angle_errors(t, measured, mount, times, positions)[:, 0]) < MATCH if len(t) else t.astype(bool)
        stamps.append(np.unique(t[on]))
    if not all(len(s) for s in stamps):
        return "two-camera pairs: a camera had no sighting on the drone"
    gap = np.abs(stamps[0][:, None] - stamps[1][None, :]).min(axis=1)
    window = params.get("pair_window", 0.3)
    return (f"two-camera pairs: closest {gap.min():.2f} s apart; {int(np.sum(gap <= window))} of {len(gap)} of the "
            f"first camera's sightings on the drone had the other's within pair_window {window:g} s, "
            f"{int(np.sum(gap <= 1.0))} within 1 s")


def cue_spans(log: Path) -> list[tuple[int, float, float]]:
    """(track id, start, end) of each cue a driver's log names [s, ROS time]; end NaN while it lasts."""
    spans: list[list] = []
    for line in log.read_text(errors="replace").splitlines() if log.exists() else []:
        m = CUE_LINE.match(line)
        if m and m["what"] == "for at most":
            spans.append([int(m["track"]), float(m["stamp"]), math.nan])
        elif m and spans and spans[-1][0] == int(m["track"]):
            spans[-1][2] = float(m["stamp"])
    return [tuple(x) for x in spans]


def cue_lines(log_dir: Path, listener: Listener, schedules: dict, width: int,
              misses: tuple[dict, float, np.ndarray, np.ndarray] | None = None) -> list[str]:
    """Each cue the drivers logged: the share of the cue's frames (the sim's CameraTruth of the cued camera) with
    the drone in the central third of the frame's width, and, after it ends, when the camera's true pan is back
    within BACK_WITHIN of psi(t) for BACK_HOLD s, against the sweep's period. With `misses` (mounts, hfov, truth
    times and positions), each cue's frames outside the central third taken apart (cue_miss_line)."""
    from segame_common.pan_schedule import pan_angle

    out = []
    for cam, (psi0, half, period, epoch) in schedules.items():
        rows = sorted(((seconds_of(m.header.stamp), m) for m in listener.truth[cam]), key=lambda r: r[0])
        t = np.array([r[0] for r in rows])
        spans = cue_spans(log_dir / f"ptz_{cam}.log")
        for k, (track, start, end) in enumerate(spans):
            following = spans[k + 1][1] if k + 1 < len(spans) else math.inf  # the next cue's start
            last = end if math.isfinite(end) else (t[-1] if len(t) else start)
            during = [m for s, m in rows if start <= s <= last]
            central = [m.status == m.STATUS_IN_VIEW and abs(m.u - 0.5 * (width - 1)) <= width / 6 for m in during]
            line = (f"cue {cam} on track {track}: {last - start:.1f} s, drone in the central third in "
                    f"{100 * np.mean(central) if central else math.nan:.1f}% of {len(during)} frames")
            if misses is not None:
                mounts, hfov, times, positions = misses
                why = cue_miss_line(listener, cam, track, [(s, m) for s, m in rows if start <= s <= last],
                                    mounts[cam], hfov, times, positions)
                line = line + "\n" + why
            if not math.isfinite(end):
                out.append(line + "; it had not ended when the flight did")
                continue
            after = (t > end) & (t < following)
            off = np.array([(m.pan - pan_angle(s - epoch, psi0, half, period) + math.pi) % (2 * math.pi) - math.pi
                            for s, m in rows if end < s < following])
            back = next((t[after][k] - end for k in range(len(off)) if np.all(
                np.abs(off[k:][t[after][k:] <= t[after][k] + BACK_HOLD]) < BACK_WITHIN)
                and t[after][-1] >= t[after][k] + BACK_HOLD), math.nan)
            at_period = off[t[after] <= end + period]
            whole = t[after][-1] >= end + period if after.any() else False
            out.append(line + f"; back within {math.degrees(BACK_WITHIN):g} deg of psi(t) (for {BACK_HOLD:g} s) "
                       f"{back:.1f} s after it ended (sweep period {period:.1f} s); off psi(t) "
                       + (f"one period after: {math.degrees(abs(at_period[-1])):.2f} deg" if whole and len(at_period)
                          else f"{math.degrees(abs(at_period[-1])) if len(at_period) else math.nan:.2f} deg "
                               f"{t[after][-1] - end if after.any() else 0:.1f} s after (the next cue or the "
                               "flight's end came first)"))
    return out or ["cues: none logged by the drivers"]


def cue_miss_line(listener: Listener, cam: str, track: int, during: list, mount: tuple, hfov: float,
                  times: np.ndarray, positions: np.ndarray) -> str:
    """Why the cue's frames outside the central third were: the cued track's bearing from the camera (its newest
    published state before the frame, predicted to the frame's stamp at its velocity; or the ray's bearing)
    against the drone's true bearing (`track off`), or the camera's true pan against that track bearing (`camera
    behind`), each beyond the central third's half-width; `no track` when no state of it came before the frame."""
    half = math.atan(math.tan(0.5 * hfov) / 3.0)  # [rad] the central third's half-width at the frame's centre
    states = sorted((seconds_of(m.header.stamp), t) for m in listener.tracks for t in m.tracks if t.track_id == track)
    stamps = np.array([s for s, _ in states])
    origin = np.array(mount)
    counts = {"outside": 0, "no track": 0, "track off": 0, "camera behind": 0, "both": 0, "other ray": 0}
    track_off, behind = [], []
    for s, m in during:
        true_bearing = math.atan2(*(truth_at(times, positions, s)[1::-1] - origin[1::-1]))
        if abs(wrap_angle(true_bearing - m.pan)) <= half:
            continue
        counts["outside"] += 1
        k = int(np.searchsorted(stamps, s, side="right")) - 1
        if k < 0:
            counts["no track"] += 1
            continue
        stamp, t = states[k]
        if t.kind != t.KIND_FUSED and math.dist((t.ray_origin.x, t.ray_origin.y), origin[0:2]) > 0.5:
            counts["other ray"] += 1  # the cue follows the other camera's ray at the last 3-D state's range
            continue
        if t.kind == t.KIND_FUSED:
            at = np.array([t.position.x, t.position.y]) + (s - stamp) * np.array([t.velocity.x, t.velocity.y])
            bearing = math.atan2(at[1] - origin[1], at[0] - origin[0])
        else:
            bearing = t.bearing
        off, lag = abs(wrap_angle(bearing - true_bearing)), abs(wrap_angle(m.pan - bearing))
        track_off.append(off)
        behind.append(lag)
        key = "both" if off > half and lag > half else "track off" if off > half else "camera behind" if lag > half \
            else "both"
        counts[key] += 1
    if not counts["outside"]:
        return f"  cue {cam} on track {track}: no frame outside the central third"
    return (f"  cue {cam} on track {track}: {counts['outside']} frames outside the central third (+-"
            f"{math.degrees(half):.1f} deg): the track's bearing over it off the drone's in {counts['track off']}, "
            f"the camera over it off the track's bearing in {counts['camera behind']}, each under it but adding up or "
            f"both over it in {counts['both']}, no state of the track yet in {counts['no track']}, the track the "
            f"other camera's ray in {counts['other ray']}; median |track - "
            f"truth| {math.degrees(float(np.median(track_off))) if track_off else math.nan:.1f} deg, median |pan - "
            f"track| {math.degrees(float(np.median(behind))) if behind else math.nan:.1f} deg")


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def nis_line(listener: Listener, t0: float, t1: float) -> str:
    """The tracker's NIS over the flight (its /diagnostics: the mean over each second's updates of 3-D tracks and
    their number), pooled, against the 95% band of a mean of that many chi-square(2) draws (scipy.stats)."""
    from scipy.stats import chi2

    rows = [(float(v["nis_mean"]), int(v["nis_updates"])) for t, v in listener.history.get("segame/tracker", [])
            if t0 <= t <= t1 and v.get("nis_mean") and v.get("nis_updates", "0").isdigit()
            and int(v["nis_updates"]) > 0]
    n = sum(k for _, k in rows)
    if not n:
        return "tracker NIS: no update of a 3-D track"
    band = chi2.ppf([0.025, 0.975], 2 * n) / n
    return (f"tracker NIS (2 dof) over the flight: mean {sum(m * k for m, k in rows) / n:.3f} over {n} updates, "
            f"95% band [{band[0]:.3f}, {band[1]:.3f}]")


def filtered_state(track, stamp: float, q: float) -> tuple[float, np.ndarray, np.ndarray]:
    """(time, position, position covariance) of a published track at its last update: the message is the filter's
    state there predicted to `stamp` by the constant-velocity model (x' = F x, P' = F P F^T + Q, Q the white
    acceleration's q [[dt^3/3, dt^2/2], [dt^2/2, dt]] per axis), undone here."""
    t = seconds_of(track.last_update)
    dt = max(0.0, stamp - t)
    eye = np.eye(3)
    f_inv = np.block([[eye, -dt * eye], [np.zeros((3, 3)), eye]])
    noise = q * np.block([[dt ** 3 / 3 * eye, dt ** 2 / 2 * eye], [dt ** 2 / 2 * eye, dt * eye]])
    x = f_inv @ np.array([track.position.x, track.position.y, track.position.z,
                          track.velocity.x, track.velocity.y, track.velocity.z])
    p = f_inv @ (np.array(track.covariance).reshape(6, 6) - noise) @ f_inv.T
    return t, x[:3], p[:3, :3]


def nees_band(nees: np.ndarray, stamps: np.ndarray, spacing: float = 2.0) -> str:
    """Mean NEES, the share of states inside chi-square(3)'s 95% interval, and the mean over states at least
    `spacing` s apart (nearly independent: the filter forgets in about a second) against the 95% band of a mean
    of that many (scipy.stats, independent of the tracker)."""
    from scipy.stats import chi2

    lo, hi = chi2.ppf([0.025, 0.975], 3)
    picked, last = [], -math.inf
    for k in np.argsort(stamps):
        if stamps[k] - last >= spacing:
            picked.append(k)
            last = stamps[k]
    n = len(picked)
    band = chi2.ppf([0.025, 0.975], 3 * n) / n
    return (f"mean {np.mean(nees):.2f}, {100 * np.mean((nees >= lo) & (nees <= hi)):.0f}% in [{lo:.2f}, {hi:.2f}]; "
            f"{n} states {spacing:g} s apart: mean {np.mean(nees[picked]):.2f}, band [{band[0]:.2f}, {band[1]:.2f}]")


def run(args: argparse.Namespace) -> int:
    from geometry_msgs.msg import PoseStamped
    from segame_bringup.description import NodeSpec
    from segame_bringup.supervisor import Facility
    from segame_common.qos import STATE_QOS
    from segame_planner.site import load_site

    cameras = args.cameras.split(",")
    tmp = Path(tempfile.mkdtemp(prefix="bench-tracker-live-"))
    creds = tmp / "camera.yaml"
    creds.write_text(f"username: admin\npassword: '{secrets.token_hex(8)}'\n")
    creds.chmod(0o600)
    domain = int(os.environ.get("ROS_DOMAIN_ID") or random.randint(101, 200))
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    overrides = {"sim": {"credentials_file": str(creds), "path_source": "pose", "cameras": cameras,
                         "video_width": args.width, "video_height": args.height, "video_fps": args.fps},
                 "ptz_${camera}": {"credentials_file": str(creds), "cue_mode": "on_confirm" if args.cue else "off"},
                 "detector_${camera}": {"credentials_file": str(creds)}}
    overrides["planner"] = {"solver.deadline": args.solve_deadline}
    if args.seed is not None:
        overrides["sim"]["seed"] = args.seed
    site_file = SITE
    if args.site == "two_cameras":
        site_file = tmp / "two_cameras.yaml"
        site_file.write_text(yaml.safe_dump(two_camera_site()))
        overrides["planner"]["site_file"] = str(site_file)
        overrides["sim"]["site_file"] = str(site_file)
        cameras = overrides["sim"]["cameras"] = ["cam_west", "cam_east"]
    if args.centroid_sigma is not None:
        overrides["detector_${camera}"]["centroid_sigma"] = args.centroid_sigma
    if args.clutter_model is not None:
        overrides["detector_${camera}"]["clutter_model_file"] = args.clutter_model
    tracker_params = tmp / "tracker.yaml"
    tracker_yaml = yaml.safe_load(TRACKER_PARAMS.read_text())
    if args.process_noise is not None:
        tracker_yaml["/**"]["ros__parameters"]["process_noise"] = args.process_noise
    tracker_params.write_text(yaml.safe_dump(tracker_yaml))
    site = load_site(site_file)
    listener = Listener(cameras)
    facility = Facility.from_file(DESCRIPTION, tmp / "logs", ros_domain_id=domain, overrides=overrides)
    print(f"bench_tracker_live: logs in {tmp / 'logs'}, ROS domain {domain}, load {load()}", flush=True)
    t_start = time.monotonic()
    with facility:
        facility.run(NodeSpec(name="tracker", package="segame_tracker", executable="tracker",
                              params_file=str(tracker_params)))
        while not facility.ready():
            listener.spin_for(0.1, facility.poll)
            if facility.dead() or time.monotonic() - t_start > args.ready_timeout:
                print(f"not ready: {facility.events()} dead {facility.dead()}", file=sys.stderr)
                return 1
        plan = listener.plans[-1]
        by_id = {m.sensor_id: m for m in plan.mounts}
        mounts = {c: (by_id[c].position.x, by_id[c].position.y, by_id[c].position.z) for c in cameras}
        schedules = [(by_id[c].schedule.psi0, by_id[c].schedule.half_sweep, by_id[c].schedule.period,
                      seconds_of(by_id[c].schedule.epoch)) for c in cameras]
        hfov = float(facility_hfov(facility))
        centre, share = common_point(site, list(mounts.values()), schedules, hfov, args.width, args.max_range,
                                     args.altitude, args.min_pixels, args.height, args.radius)
        ranges = [math.dist(centre, m) for m in mounts.values()]
        print(f"plan {plan.plan_id}: mounts {mounts}; the drone circles {args.radius} m about "
              f"({centre[0]:.2f}, {centre[1]:.2f}, {centre[2]:.2f}) at {ranges[0]:.1f} / {ranges[1]:.1f} m, in both "
              f"views {100 * share:.0f}% of the next 5 min; ready after "
              f"{time.monotonic() - t_start:.0f} s", flush=True)
        pose = listener.node.create_publisher(PoseStamped, "/segame/redteam/pose", STATE_QOS)

        def publish() -> None:
            a = 2 * math.pi * time.time() / args.circle_period
            msg = PoseStamped()
            msg.header.frame_id = "map"
            msg.pose.position.x = float(centre[0] + args.radius * math.cos(a))
            msg.pose.position.y = float(centre[1] + args.radius * math.sin(a))
            msg.pose.position.z = float(centre[2])
            msg.pose.orientation.w = 1.0
            pose.publish(msg)

        timer = listener.node.create_timer(0.1, publish)  # noqa: F841 - kept alive by the node
        warm = wait_warm(listener, cameras, facility.poll, args.ready_timeout)
        rates = ", ".join(f"{c} {judged(listener, c, 'fps'):.0f}" for c in cameras)
        print(f"detectors warm {warm:.0f} s after ready (frames judged in their last second: {rates}); "
              f"load {load()}", flush=True)
        arrived = wait_arrival(listener, centre, args.radius, facility.poll)
        print(f"the drone is on its circle {time.time() - arrived:.1f} s ago; flying {args.seconds:g} s", flush=True)
        flight = time.time()
        listener.spin_for(args.seconds, facility.poll)
        flight = (flight, time.time())
        dead = facility.dead()
    times, positions = truth_arrays([m for m in listener.odometry if seconds_of(m.header.stamp) >= arrived])
    if len(times) < 2:
        print("no truth after the drone's arrival", file=sys.stderr)
        return 1
    for line in camera_lines(listener, mounts, times, positions, args.min_pixels, args.min_judged_rate):
        print(line)
    for line in stage_lines(listener, mounts, times, positions, args.width, args.height):
        print(line)
    for cam in cameras:
        d = listener.diagnostics.get(f"segame detector {cam}", {})
        late = [came - seconds_of(a.header.stamp) for a, came in zip(listener.sightings, listener.arrivals, strict=True)
                if a.sightings and a.sightings[0].camera_id == cam]
        quartiles = "/".join(f"{q:.2f}" for q in np.percentile(late, [50, 90, 100])) if late else "-"
        print(f"detector {cam}: {d.get('fps', '-')} frames/s (its last /diagnostics); capture to arrival here "
              f"median/90th/max {quartiles} s over {len(late)} sighting messages; "
              + ", ".join(f"{k} {d.get(k, '-')}" for k in ("frames", "skipped_no_pan", "blobs_cut", "sightings",
                                                          "background_learnt_s")))
        rate = judged_rate(listener, cam, *flight)
        own = np.array(sorted(seconds_of(a.header.stamp) for a in listener.sightings
                              if a.sightings and a.sightings[0].camera_id == cam and a.header.stamp.sec
                              and seconds_of(a.header.stamp) >= arrived))
        gaps = "/".join(f"{g:.2f}" for g in np.percentile(np.diff(own), [50, 90, 100])) if len(own) > 2 else "-"
        print(f"detector {cam}: first sighting {own[0] - arrived if len(own) else math.nan:.1f} s after the drone "
              f"reached its circle; gaps between its sighting messages median/90th/max {gaps} s")
        print(f"detector {cam} judged {rate:.2f} frames/s over the flight"
              + (f" (under --min-judged-rate {args.min_judged_rate:g})" if rate < args.min_judged_rate else ""))
    print(pair_line(listener, mounts, times, positions, tracker_yaml["/**"]["ros__parameters"]))
    print("tracker:", {k: v for k, v in listener.diagnostics.get("segame/tracker", {}).items()})
    print(nis_line(listener, *flight))
    q = tracker_yaml["/**"]["ros__parameters"]["process_noise"]
    for line in track_lines(listener, times, positions, arrived, q, mounts):
        print(line)
    for line in cue_lines(tmp / "logs", listener, dict(zip(cameras, schedules, strict=True)), args.width,
                          (mounts, hfov, times, positions)):
        print(line)
    if args.save:
        save_run(args.save, listener, mounts, *truth_arrays(listener.odometry), plan.plan_id,
                 tracker_yaml["/**"]["ros__parameters"])
    print(f"dead nodes: {dead}; load {load()}; logs in {tmp / 'logs'}")
    listener.close()
    return 0


def save_run(path: str, listener: Listener, mounts: dict, times: np.ndarray, positions: np.ndarray, plan_id: str,
             params: dict) -> None:
    """The flight's sightings and truth (numpy .npz) for fit_tracker_noise.py to filter again: `sightings` (n, 10)
    capture time, camera index into `cameras`, bearing, elevation, their sigmas, detector track id, u, v, pan at
    capture; `mounts` (cameras, 3); `truth_t`, `truth_p` (the drone's truth, its flight to the circle too); `frames`
    (m, 7) every CameraTruth: stamp, camera index, true pan, status, u, v, span; `published` (k, 46) every 3-D track
    published: stamp, last update, track id, cameras, position, velocity, covariance (36, row-major); `states` (j, 6)
    every PtzState with a measured pan: stamp, camera index, measured pan, its 1-sigma, commanded pan, commanded
    rate (what a detector places its frames by)."""
    cameras = list(mounts)
    rows = [(seconds_of(s.header.stamp), cameras.index(s.camera_id), s.bearing, s.elevation, s.bearing_stddev,
             s.elevation_stddev, s.track_id, s.u, s.v, s.pan_at_capture)
            for a in listener.sightings for s in a.sightings if s.camera_id in mounts]
    frames = [(seconds_of(m.header.stamp), cameras.index(c), m.pan, m.status, m.u, m.v, m.size)
              for c in cameras for m in listener.truth[c]]
    published = [(seconds_of(m.header.stamp), seconds_of(t.last_update), t.track_id, len(t.cameras),
                  t.position.x, t.position.y, t.position.z, t.velocity.x, t.velocity.y, t.velocity.z, *t.covariance)
                 for m in listener.tracks for t in m.tracks if t.kind == t.KIND_FUSED]
    states = [(seconds_of(m.header.stamp), cameras.index(c), m.measured_pan, m.measured_pan_stddev, m.commanded_pan,
               m.commanded_rate) for c in cameras for m in listener.states[c] if m.measured_valid]
    np.savez(path, sightings=np.array(rows).reshape(-1, 10), cameras=np.array(cameras),
             mounts=np.array([mounts[c] for c in cameras]), truth_t=times, truth_p=positions, plan_id=plan_id,
             process_noise=params["process_noise"], frames=np.array(frames).reshape(-1, 7),
             published=np.array(published).reshape(-1, 46), states=np.array(states).reshape(-1, 6))
    print(f"saved {len(rows)} sightings and {len(times)} truth samples in {path}")


def load() -> str:
    return Path("/proc/loadavg").read_text().strip()


def facility_hfov(facility) -> float:
    from segame_bringup.cameras import read_cameras_file

    entries = read_cameras_file(facility.cameras_file("sim")).cameras
    return next(iter(entries.values())).hfov


def judged(listener: Listener, cam: str, key: str = "frames") -> float:
    """The newest value of a detector's /diagnostics counter `key` (0 before the first)."""
    value = listener.diagnostics.get(f"segame detector {cam}", {}).get(key, "0")
    try:
        return float(value)
    except ValueError:
        return 0.0


def wait_warm(listener: Listener, cameras: list[str], poll, timeout: float, learnt: float = 3.0,
              frames: int = 15) -> float:
    """Seconds until every camera's detector has judged `frames` frames and learnt its background for `learnt` s of
    stream time (its /diagnostics): the events a detector needs before it can report, waited for however slowly a
    loaded machine gets there; past `timeout` the bench stops, naming each detector's state."""
    t0 = time.monotonic()
    while min(min(judged(listener, c), judged(listener, c, "background_learnt_s") * frames / learnt)
              for c in cameras) < frames:
        if time.monotonic() - t0 > timeout:
            raise SystemExit(f"detectors not warm after {timeout:g} s: " + "; ".join(
                f"{c} " + ", ".join(f"{k} {listener.diagnostics.get(f'segame detector {c}', {}).get(k, '-')}"
                                   for k in ("stream_state", "frames", "background_learnt_s", "reconnects"))
                for c in cameras))
        listener.spin_for(0.2, poll)
    return time.monotonic() - t0


def judged_rate(listener: Listener, cam: str, t0: float, t1: float) -> float:
    """Frames a second the camera's detector judged between wall times t0 and t1 (its `frames` counter)."""
    rows = [(t, float(v.get("frames", "nan"))) for t, v in listener.history.get(f"segame detector {cam}", [])
            if t0 <= t <= t1]
    return (rows[-1][1] - rows[0][1]) / (rows[-1][0] - rows[0][0]) if len(rows) > 1 and rows[-1][0] > rows[0][0] \
        else math.nan


def counter_rise(listener: Listener, cam: str, key: str, t0: float, t1: float) -> str:
    rows = [v.get(key) for t, v in listener.history.get(f"segame detector {cam}", []) if t0 <= t <= t1]
    rows = [float(r) for r in rows if r not in (None, "")]
    return f"{rows[-1] - rows[0]:.0f}" if len(rows) > 1 else "-"


def why_no_sightings(listener: Listener, cam: str, t0: float, t1: float, min_pixels: float,
                     min_rate: float) -> str:
    """What the flight gave a camera that reported nothing on the drone (wall times t0..t1): the sim's frames with
    the drone in view and at least `min_pixels` across, and what its detector did with the frames it judged; and
    the first of those that explains it."""
    truth = [m for m in listener.truth[cam] if t0 <= seconds_of(m.header.stamp) <= t1]
    seen = [m for m in truth if m.status == m.STATUS_IN_VIEW and m.size >= min_pixels]
    rate = judged_rate(listener, cam, t0, t1)
    rise = {k: counter_rise(listener, cam, k, t0, t1) for k in ("frames", "skipped_no_pan", "blobs_cut",
                                                                 "reconnects", "unclocked")}
    learnt = judged(listener, cam, "background_learnt_s")
    if not seen:
        verdict = f"the drone was never in its view at >= {min_pixels:g} px"
    elif not rate > 0:
        verdict = "its detector judged no frame"
    elif rate < min_rate:
        verdict = f"its detector judged {rate:.2f} frames/s, under the {min_rate:g} it needs (CPU)"
    elif float(rise["skipped_no_pan"] if rise["skipped_no_pan"] != "-" else 0) > 0.5 * len(seen):
        verdict = "most frames had no PtzState to place them"
    elif learnt < 1.0:
        verdict = "its background kept starting over"
    else:
        verdict = "the detector refused the drone's blobs (blobs_cut) or its tracks"
    return (f"  {cam} no sightings on the drone: {verdict}. Sim frames {len(truth)}, the drone in view at >= "
            f"{min_pixels:g} px in {len(seen)} (median span {np.median([m.size for m in seen]) if seen else 0:.1f} "
            f"px); detector judged {rate:.2f} frames/s, " + ", ".join(f"{k} +{v}" for k, v in rise.items())
            + f", background learnt {learnt:.1f} s")


def wait_arrival(listener: Listener, centre: np.ndarray, radius: float, poll, timeout: float = 60.0) -> float:
    """Wall time the sim's drone came within 0.5 m of its circle."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        listener.spin_for(0.1, poll)
        if listener.odometry:
            p = listener.odometry[-1].pose.pose.position
            if abs(math.dist((p.x, p.y), centre[:2]) - radius) < 0.5 and abs(p.z - centre[2]) < 0.5:
                return seconds_of(listener.odometry[-1].header.stamp)
    raise SystemExit("the drone never reached its circle")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--site", choices=("airfield", "two_cameras"), default="airfield",
                    help="the shipped facility's airfield, or two cameras 12 m apart (two_camera_site)")
    ap.add_argument("--cameras", default="ptzcam02,ptzcam03", help="two directional cameras of the airfield plan")
    ap.add_argument("--seconds", type=float, default=60.0, help="[s] flown once the drone is on its circle")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=360)
    ap.add_argument("--fps", type=float, default=10.0)
    ap.add_argument("--max-range", type=float, default=12.0, help="[m] the common point's furthest camera")
    ap.add_argument("--min-pixels", type=float, default=5.0, help="[px] the drone's span there, in both cameras")
    ap.add_argument("--altitude", type=float, default=None,
                    help="[m] of the drone's circle; default the mounts' mean height (inside both vertical views)")
    ap.add_argument("--radius", type=float, default=0.6, help="[m] of the drone's circle")
    ap.add_argument("--circle-period", type=float, default=8.0, help="[s]")
    ap.add_argument("--ready-timeout", type=float, default=300.0,
                    help="[s] for the plan, and for the detectors to warm")
    ap.add_argument("--solve-deadline", type=float, default=30.0,
                    help="[s] the planner's solver.deadline (0 = none: minutes on a loaded machine)")
    ap.add_argument("--cue", action="store_true", help="drivers with cue_mode on_confirm: the cue figures")
    ap.add_argument("--centroid-sigma", type=float, default=None,
                    help="[px] the detectors' centroid_sigma (default: the shipped one)")
    ap.add_argument("--process-noise", type=float, default=None,
                    help="[m^2/s^3] the tracker's process_noise (default: config/tracker.yaml's)")
    ap.add_argument("--clutter-model", default=None,
                    help="the detectors' clutter_model_file ('none': the hand-set cues; default the shipped model)")
    ap.add_argument("--seed", type=int, default=None, help="the sim's seed (clutter, sensor noise; default its own)")
    ap.add_argument("--save", default="", help="keep the sightings and truth here (.npz) for fit_tracker_noise.py")
    ap.add_argument("--min-judged-rate", type=float, default=2.0,
                    help="[frames/s] a detector judging fewer is named as the reason it reports nothing")
    return run(ap.parse_args())


if __name__ == "__main__":
    sys.exit(main())
