"""The ray sigma a sighting states from its blob (DetectorConfig.ray_centroid_sigma, ray_centroid_sigma_per_span)
against the renderer's truth at a small and a large drone, on clips of bench_centroid_sigma.py's CHECK set (seeds
and ranges the fit did not see): the mean normalised squared error of the centroid on each axis is not over the
top of its chi-square 95 % band (the sigma is not understated; the old constant 0.09 px is, in bearing at 15 px),
and the bearing's, which grows with the blob, not under 0.25 (its sigma at most twice the error). The lower side
of the band is not asked: a clip's sightings share its drone's blur and background, so they are fewer independent
samples than sightings; the elevation's error stays at 0.03-0.10 px whatever the span, its sigma over it. The stated
sigmas are read back from each sighting's bearing and elevation sigmas (Detector.track, the pan exact)."""

from __future__ import annotations

import numpy as np
import pytest
from segame_testing.centroid_clips import centroid_errors, hover_clip, nis_band, skyline_clip

OVERSTATED = 0.25  # mean NIS under this: the stated sigma more than twice the error


@pytest.mark.parametrize("range_m", [2.0, 7.0])  # [m]: the drone 15 and 4 px across
def test_stated_centroid_sigma_is_honest_by_span(range_m):
    e = np.concatenate([centroid_errors(hover_clip(range_m, seed)) for seed in (101, 102)])
    assert len(e) >= 15, f"{len(e)} sightings on the drone"
    _, high = nis_band(len(e))
    for axis, name in ((0, "bearing (u)"), (1, "elevation (v)")):
        nis = np.mean((e[:, axis] / e[:, 5 + axis]) ** 2)
        low = OVERSTATED if axis == 0 else 0.0
        assert low <= nis <= high, (f"span {np.mean(e[:, 4]):.1f} px: {name}'s mean NIS {nis:.2f} outside "
                                           f"[{low}, {high:.2f}] over {len(e)}")


def test_centroid_on_a_skyline():
    # the drone on the horizon, 14 px across: its upper half against the sky differs from the model by three times
    # what its lower half against the ground does; its centroid is its silhouette's all the same (weighed by the
    # difference it sat 0.70 px high on these seeds)
    e = np.concatenate([centroid_errors(skyline_clip(3.8, seed)) for seed in (2, 12)])
    assert len(e) >= 15, f"{len(e)} sightings on the drone"
    assert abs(np.mean(e[:, 1])) <= 0.2 and np.sqrt(np.mean(e[:, 1] ** 2)) <= 0.3, (
        f"elevation (v) error mean {np.mean(e[:, 1]):+.3f} px, RMS {np.sqrt(np.mean(e[:, 1] ** 2)):.3f} px")
