"""STP-RRT*: sampling-based space-time planner for the attacker's first path (paper Sec. III-A).

The tree grows in (x, y, step) space from (start, 0). A node at step k may connect to one at
step k' > k when the straight segment is collision-free (with clearance) and no faster than
v_max; the edge cost is the hazard at the steps the segment passes. New nodes choose the
cheapest reachable parent in a space-time neighbourhood and rewire neighbours (with cost
propagation to their subtrees), the RRT* steps. Each node also tries the final hop to
(goal, N); the cheapest complete path is returned, interpolated at every step.
"""

from __future__ import annotations

import numpy as np

from .model import hazard_at, sensor_constants
from .site import Site, segment_hits_building


def _edge_points(p: np.ndarray, kp: int, q: np.ndarray, kq: int) -> np.ndarray:
    """Positions at steps kp..kq-1 along the segment p -> q."""
    s = (np.arange(kp, kq) - kp) / (kq - kp)
    return p + s[:, None] * (q - p)


def stp_rrt_star(site: Site, positions: np.ndarray, rng: np.random.Generator, iterations: int = 1500,
                 neighbour_radius: float | None = None, max_hop_steps: int = 25) -> np.ndarray:
    """A collision-free, speed-feasible path z_0..z_N of low hazard against `positions` (N+1, 2) [m]."""
    m = site.mission
    N, dt, vmax = m.steps, m.dt, m.max_speed
    times = m.step_times
    consts = sensor_constants(site)
    x0, x1, y0, y1 = site.bounds
    radius = neighbour_radius or 0.15 * max(x1 - x0, y1 - y0)

    def free_segment(p: np.ndarray, q: np.ndarray) -> bool:
        return not any(segment_hits_building(p, q, b, m.clearance) for b in site.buildings)

    def edge_cost(p: np.ndarray, kp: int, q: np.ndarray, kq: int) -> float:
        return float(np.sum(hazard_at(_edge_points(p, kp, q, kq), times[kp:kq], positions, site, consts)))

    pos = [m.start.copy()]
    step = [0]
    cost = [0.0]
    parent = [-1]
    best_total, best_node = np.inf, -1

    def try_goal(i: int) -> None:
        nonlocal best_total, best_node
        k = step[i]
        if np.linalg.norm(m.goal - pos[i]) <= vmax * (N - k) * dt + 1e-9 and free_segment(pos[i], m.goal):
            total = cost[i] + edge_cost(pos[i], k, m.goal, N)
            if total < best_total:
                best_total, best_node = total, i

    try_goal(0)
    for _ in range(iterations):
        q = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
        if any(b.signed_distance(q) < m.clearance for b in site.buildings):
            continue
        k = int(rng.integers(1, N))
        P = np.array(pos)
        S = np.array(step)
        dist = np.linalg.norm(P - q, axis=1)
        reachable = (S < k) & (dist <= vmax * (k - S) * dt + 1e-9) & (k - S <= max_hop_steps)
        near = reachable & (dist <= radius)
        candidates = np.flatnonzero(near) if near.any() else np.flatnonzero(reachable)[:1]
        best_parent, best_cost = -1, np.inf
        for i in candidates:
            if not free_segment(P[i], q):
                continue
            c = cost[i] + edge_cost(P[i], int(S[i]), q, k)
            if c < best_cost:
                best_parent, best_cost = int(i), c
        if best_parent < 0:
            continue
        pos.append(q)
        step.append(k)
        cost.append(best_cost)
        parent.append(best_parent)
        new = len(pos) - 1
        # rewire later-in-time neighbours through the new node
        later = np.flatnonzero((S > k) & (dist <= radius) & (dist <= vmax * (S - k) * dt + 1e-9)
                               & (S - k <= max_hop_steps))
        for i in later:
            if not free_segment(q, P[i]):
                continue
            c = best_cost + edge_cost(q, k, P[i], int(S[i]))
            if c < cost[i] - 1e-12:
                delta = c - cost[i]
                parent[i] = new
                stack = [int(i)]
                while stack:  # propagate the saving to the subtree
                    n = stack.pop()
                    cost[n] += delta
                    stack.extend(c2 for c2, p2 in enumerate(parent) if p2 == n)
        try_goal(new)
    if best_node < 0:
        raise RuntimeError("STP-RRT* found no path to the goal; raise options.rrt_iterations or the horizon")
    chain = [best_node]
    while parent[chain[-1]] >= 0:
        chain.append(parent[chain[-1]])
    chain.reverse()
    path = np.zeros((N + 1, 2))
    for a, b in zip(chain, [*chain[1:], None], strict=True):
        pa, ka = pos[a], step[a]
        pb, kb = (m.goal, N) if b is None else (pos[b], step[b])
        path[ka:kb] = _edge_points(pa, ka, pb, kb)
    path[N] = m.goal
    return path
