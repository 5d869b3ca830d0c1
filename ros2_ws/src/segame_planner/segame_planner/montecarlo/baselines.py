"""Baseline placements the paper never compared against: greedy coverage and evenly spaced mounts, both within the
site's mounting rules (mounting.py: mountable segments, the separation between sensors)."""

from __future__ import annotations

import numpy as np

from .. import mounting
from ..defender import perimeter_points, sensor_candidates
from ..model import headings, sensor_constants, sensor_hazard
from ..site import Site


def evenly_spaced_placement(site: Site) -> np.ndarray:
    """The sensors of each building at equal arc-length spacing along its perimeter (M, 2) [m]."""
    out = np.zeros((len(site.sensors), 2))
    for bi, b in enumerate(site.buildings):
        members = [j for j, s in enumerate(site.sensors) if s.building == b.id]
        if not members:
            continue
        pts = perimeter_points(site, bi, 1000 * len(members))
        for n, j in enumerate(members):
            out[j] = pts[int((n + 0.5) * 1000)]
    return mounting.enforce(site, out)


def greedy_coverage_placement(site: Site, cells: int = 25, time_samples: int = 12, candidates: int = 100) -> np.ndarray:
    """Sensor by sensor, the boundary point that adds the most space-time coverage.

    Coverage = sum over a cells x cells grid of the map and `time_samples` instants of the sweep of
    the probability that at least one placed sensor detects in one step there (1 - prod(1 - K)).
    """
    consts = sensor_constants(site)
    x0, x1, y0, y1 = site.bounds
    gx, gy = np.meshgrid(np.linspace(x0, x1, cells), np.linspace(y0, y1, cells))
    zx, zy = gx.ravel()[None, :, None], gy.ravel()[None, :, None]  # (1, G, 1)
    times = np.linspace(site.mission.step_times[0], site.mission.step_times[-1], time_samples)
    cos_h, sin_h = headings(consts, times)
    miss = np.ones((1, gx.size, time_samples))  # prod(1 - K) of sensors placed so far
    out = np.zeros((len(site.sensors), 2))
    separation = mounting.site_rules(site).separation
    for j, cand in enumerate(sensor_candidates(site, candidates)):
        h = sensor_hazard(zx, zy, cand[:, 0, None, None], cand[:, 1, None, None], cos_h[j][None, None, :],
                          sin_h[j][None, None, :], j, consts, site)  # (C, G, T)
        new_miss = miss * np.exp(-h)
        gain = np.sum(1.0 - new_miss, axis=(1, 2))
        # a candidate too near a sensor placed before it is not a mount (two cameras on one bracket)
        near = np.any(np.linalg.norm(cand[:, None, :] - out[None, :j], axis=2) < separation[j, :j], axis=1)
        gain[near] = -np.inf
        best = int(np.argmax(gain))
        out[j] = cand[best]
        miss = new_miss[best:best + 1]
    return mounting.enforce(site, out)  # the rules whatever the candidates held (segments, fixed sensors)
