"""The exact segment geometry (all segments against all faces at once) against brute force: points sampled
densely along each segment and along the polygon's boundary, with no clipping and no closed form."""

import math

import numpy as np
from segame_planner.geodesic import point_clearances, segment_distances, segments_clear
from segame_planner.site import building_from_vertices, segments_hit_building

SAMPLES = 200  # points along each segment and each polygon edge


def hexagon():
    angles = np.radians([10.0, 70.0, 130.0, 190.0, 250.0, 310.0])
    return building_from_vertices("hex", [[20 + 6 * math.cos(a), 10 + 4 * math.sin(a)] for a in angles],
                                  "buildings[0].vertices")


def random_segments(rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray]:
    a = rng.uniform([8.0, -2.0], [32.0, 22.0], (count, 2))
    b = a + rng.normal(0.0, 6.0, (count, 2))
    b[: count // 10, 1] = a[: count // 10, 1]  # parallel to the x axis
    b[count // 10: count // 5] = a[count // 10: count // 5]  # zero length
    return a, b


def brute_distance(a: np.ndarray, b: np.ndarray, building) -> float:
    s = np.linspace(0.0, 1.0, SAMPLES)[:, None]
    along = a + s * (b - a)
    if np.any(np.all(along @ building.A.T <= building.b, axis=1)):
        return 0.0
    v = building.vertices
    boundary = np.concatenate([v[i] + s * (v[(i + 1) % len(v)] - v[i]) for i in range(len(v))])
    return float(np.min(np.linalg.norm(along[:, None] - boundary[None], axis=-1)))


def test_segment_distances_match_dense_sampling():
    building, rng = hexagon(), np.random.default_rng(3)
    a, b = random_segments(rng, 150)
    exact = segment_distances(a, b, building.vertices, building.A, building.b)
    brute = np.array([brute_distance(a[i], b[i], building) for i in range(len(a))])
    resolution = (np.linalg.norm(b - a, axis=1) + 12.0) / SAMPLES  # one sample spacing, segment and edge
    assert np.all(exact <= brute + 1e-9)  # the exact minimum is never above a sampled one
    assert np.all(brute - exact <= resolution), np.max(brute - exact - resolution)
    assert 0 < np.sum(exact == 0.0) < len(a)  # both kinds were drawn


def test_segments_clear_is_the_distance_against_the_clearance():
    building, rng = hexagon(), np.random.default_rng(4)
    a, b = random_segments(rng, 150)
    brute = np.array([brute_distance(a[i], b[i], building) for i in range(len(a))])
    decided = np.abs(brute - 1.5) > 0.1  # leave out the ones sampling cannot call
    clear = segments_clear(a, b, [building], 1.5)
    assert np.array_equal(clear[decided], brute[decided] >= 1.5)


def test_segments_hit_building_matches_sampled_points_in_the_grown_half_spaces():
    building, rng = hexagon(), np.random.default_rng(5)
    a, b = random_segments(rng, 150)
    s = np.linspace(0.0, 1.0, SAMPLES)[:, None]
    depth = np.array([np.max(np.min(building.b + 1.0 - (a[i] + s * (b[i] - a[i])) @ building.A.T, axis=1))
                      for i in range(len(a))])  # how deep the segment's deepest sample is inside [m]
    decided = np.abs(depth) > 0.05
    hits = segments_hit_building(a, b, building, clearance=1.0)
    assert np.array_equal(hits[decided], depth[decided] > 0.0)
    assert 0 < np.sum(hits) < len(a)


def test_point_clearances_are_exact_below_the_cap_and_the_cap_beyond():
    building, rng = hexagon(), np.random.default_rng(6)
    points = rng.uniform([0.0, -10.0], [40.0, 30.0], (300, 2))
    brute = np.array([brute_distance(p, p, building) for p in points])
    d = point_clearances(points, [building], cap=5.0)
    assert np.all(d <= brute + 1e-9)  # never above the true distance: it may stand in for it in a bound
    near = brute < 5.0 - 12.0 / SAMPLES
    assert np.all(brute[near] - d[near] <= 12.0 / SAMPLES)  # exact (to the sampling) below the cap
    assert np.all(d[brute >= 5.0] == 5.0)
    assert 0 < np.sum(d == 0.0) < np.sum(near) < len(points)  # inside, near and far were all drawn
