#!/usr/bin/env python3
"""The reported centroid's error against the drone's projection, by the drone's span, on rendered clips (segame_sim's
renderer, H.264 through libx264 and back): fits DetectorConfig's ray sigma, per axis sqrt(a^2 + (b * extent)^2) [px]
with the blob box's width (u, bearing) or height (v, elevation) as its extent, on a FIT set of clips, and checks it
on a CHECK set (other seeds, other ranges) by the mean normalised squared error of each axis against its
chi-square 95 % band, beside the constant 0.09 px it replaces.

  python scripts/bench/bench_centroid_sigma.py [--fit-ranges 2 3 ...] [--check-ranges ...] [--seeds 3]
                                               [--seconds 3] [--size 640x360] [--save FILE.npz]

The clips: segame_testing.centroid_clips.hover_clip (the drone crossing at a fixed range at 0.2-2 m/s, the camera
sweeping at 1.5-6 deg/s); FIT seeds 1..N, CHECK seeds 101..100+N.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy import optimize
from segame_detector.detector import DetectorConfig
from segame_testing.centroid_clips import centroid_errors, hover_clip, nis_band

BINS = ((0, 3), (3, 5), (5, 8), (8, 12), (12, 18), (18, math.inf))  # [px] of the drone's true span


def collect(ranges: list[float], seeds: range, size: tuple[int, int], seconds: float) -> np.ndarray:
    parts = [centroid_errors(hover_clip(r, s, *size, duration=seconds)) for r in ranges for s in seeds]
    return np.concatenate(parts) if parts else np.zeros((0, 7))


def model(a: float, b: float, span: np.ndarray) -> np.ndarray:
    return np.sqrt(a * a + (b * span) ** 2)


def fit(e: np.ndarray) -> tuple[float, float]:
    """Maximum likelihood: du and dv zero-mean Gaussian, each with the sigma of its axis's extent."""
    d2 = np.concatenate([e[:, 0] ** 2, e[:, 1] ** 2])
    extent = np.concatenate([e[:, 2], e[:, 3]])

    def nll(x: np.ndarray) -> float:
        s2 = model(*np.exp(x), extent) ** 2
        return float(np.sum(np.log(s2) + d2 / s2))

    res = optimize.minimize(nll, np.log([0.05, 0.005]), method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-9})
    a, b = np.exp(res.x)
    return float(a), float(b)


def table(name: str, e: np.ndarray, sigmas: dict[str, tuple[float, float]]) -> None:
    print(f"{name}: {len(e)} sightings on the drone")
    head = "| true span [px] | n | box w x h [px] | RMS u [px] | mean u | RMS v [px] | mean v |" + "".join(
        f" NIS u, v mean ({k}) |" for k in sigmas) + " 95 % band |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for lo, hi in BINS:
        d = e[(e[:, 4] >= lo) & (e[:, 4] < hi)]
        if not len(d):
            continue
        cells = [f"{lo:g}-{hi:g}", f"{len(d)}", f"{np.mean(d[:, 2]):.1f} x {np.mean(d[:, 3]):.1f}",
                 f"{np.sqrt(np.mean(d[:, 0] ** 2)):.3f}", f"{np.mean(d[:, 0]):+.3f}",
                 f"{np.sqrt(np.mean(d[:, 1] ** 2)):.3f}", f"{np.mean(d[:, 1]):+.3f}"]
        for a, b in sigmas.values():
            cells.append(f"{np.mean(d[:, 0] ** 2 / model(a, b, d[:, 2]) ** 2):.2f}, "
                         f"{np.mean(d[:, 1] ** 2 / model(a, b, d[:, 3]) ** 2):.2f}")
        low, high = nis_band(len(d))
        cells.append(f"[{low:.2f}, {high:.2f}]")
        print("| " + " | ".join(cells) + " |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fit-ranges", type=float, nargs="*", default=[1.8, 2.2, 2.8, 3.5, 4.5, 6.0, 8.0, 12.0, 18.0])
    ap.add_argument("--check-ranges", type=float, nargs="*", default=[2.0, 2.5, 3.2, 4.0, 5.2, 7.0, 10.0, 15.0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--save", default="", help="keep both sets' rows here (numpy .npz: fit, check)")
    args = ap.parse_args()
    size = tuple(int(x) for x in args.size.split("x"))
    cpu = time.process_time()
    fit_set = collect(args.fit_ranges, range(1, 1 + args.seeds), size, args.seconds)
    check_set = collect(args.check_ranges, range(101, 101 + args.seeds), size, args.seconds)
    if args.save:
        np.savez(args.save, fit=fit_set, check=check_set)
    old = (DetectorConfig().ray_centroid_sigma, 0.0)
    sigmas = {"shipped": (DetectorConfig().ray_centroid_sigma, DetectorConfig().ray_centroid_sigma_per_span),
              "old 0.09 px": old}
    if len(fit_set) >= 2:
        a, b = fit(fit_set)
        sigmas = {"fit": (a, b), **sigmas}
        print(f"fit on {len(fit_set)} sightings: sigma = sqrt(a^2 + (b extent)^2), a = {a:.4f} px, b = {b:.5f}")
    table("FIT set", fit_set, sigmas)
    table("CHECK set", check_set, sigmas)
    print(f"CPU {time.process_time() - cpu:.1f} s")


if __name__ == "__main__":
    main()
