"""The fixed-sweep defender's walk along its polygon (mounts.ascend_on_boundary) and what it settles.

The walk is checked on an objective whose maximum on the walls is known by hand (minus the squared distance to
a target outside the building: its maximum on a convex polygon is the target's nearest point of the walls), and
in the alternation on the study site whose first start cycled when the answer jumped between a vertex and its
edges (docs/montecarlo.md, seed 6).
"""

from dataclasses import replace

import numpy as np
import pytest
from segame_planner.bilevel import GameSolver
from segame_planner.montecarlo.runner import StudyConfig
from segame_planner.montecarlo.scenario import scenario
from segame_planner.mounts import ascend_on_boundary, boundary_gaps
from segame_planner.site import bundled_site, load_site


def nearest_on_walls(p: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """The point of the closed polygon's edges nearest p, edge by edge."""
    best, where = np.inf, None
    for i in range(len(vertices)):
        a, e = vertices[i], vertices[(i + 1) % len(vertices)] - vertices[i]
        foot = a + np.clip(np.dot(p - a, e) / np.dot(e, e), 0.0, 1.0) * e
        if np.linalg.norm(p - foot) < best:
            best, where = float(np.linalg.norm(p - foot)), foot
    return where


@pytest.fixture(scope="module")
def site():
    return load_site(bundled_site("case_study"))


def walk_to(site, target: np.ndarray, starts: list[np.ndarray]) -> list[np.ndarray]:
    """Sensor 0 walked from each start under J_0 = -|x - target|^2; the other sensors see a flat objective."""
    others = np.array([site.building(s.building).vertices[0] for s in site.sensors], dtype=float)

    def gradient(p: np.ndarray) -> np.ndarray:
        g = np.zeros_like(p)
        g[0] = -2.0 * (p[0] - target)
        return g

    def value(p: np.ndarray) -> np.ndarray:
        v = np.zeros(len(p))
        v[0] = -float(np.sum((p[0] - target) ** 2))
        return v

    ends = []
    for start in starts:
        positions = others.copy()
        positions[0] = start
        out = ascend_on_boundary(site, positions, gradient, value)
        assert np.array_equal(out[1:], others[1:])  # a flat objective moves no other mount
        assert float(np.max(boundary_gaps(site, out))) <= 1e-9
        ends.append(out[0])
    return ends


def starts_round(b, vertex: int, offsets: tuple[float, ...]) -> list[np.ndarray]:
    arc = float(b.arc_starts[vertex])
    return [b.point_at(np.array([arc + d]))[0] for d in offsets]


def test_mounts_either_side_of_a_vertex_climb_to_the_same_corner_maximum(site):
    """A target in a vertex's outer cone: from both edges (and from the vertex) the walk ends at the vertex itself."""
    b = site.building(site.sensors[0].building)
    v = b.vertices
    outward = b.A[0] + b.A[-1]  # between the normals of the two edges meeting at vertex 0
    target = v[0] + 3.0 * outward / np.linalg.norm(outward)
    for end in walk_to(site, target, starts_round(b, 0, (-1.5, -0.2, 0.0, 0.2, 1.5))):
        assert np.array_equal(end, v[0])


def test_a_walk_crosses_vertices_to_an_edge_maximum(site):
    """A target off the middle of edge 1: from along edge 0 the walk goes round vertex 1, from edge 2 back round
    vertex 2, to the target's foot on edge 1, to the root's precision."""
    b = site.building(site.sensors[0].building)
    v = b.vertices
    middle = 0.5 * (v[1] + v[2])
    target = middle + 2.0 * b.A[1]
    foot = nearest_on_walls(target, v)
    for end in walk_to(site, target, starts_round(b, 1, (-14.7, -0.5, -0.05)) + starts_round(b, 2, (0.5,))):
        assert np.linalg.norm(end - foot) < 1e-6


def test_the_study_site_that_cycled_at_a_vertex_settles_in_its_first_start():
    """Seed 6 of the study: its first start (no restart, no descent) ends in a first-order LNE with every mount on
    its walls; with the answer polished by candidates at the nearest vertex it cycled (29 rounds)."""
    config = StudyConfig(schedule_rounds=0)
    options = replace(config.options(6), max_reinitializations=0, descent_rounds=0, unconverged_robust_rounds=0)
    site = scenario(6, config.ranges)
    sol = GameSolver(site, options).solve()
    assert sol.status == "converged", sol.status_text
    assert float(np.max(boundary_gaps(site, sol.positions))) <= 1e-6
