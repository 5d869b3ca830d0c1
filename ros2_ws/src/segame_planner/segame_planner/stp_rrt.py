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


class _SpaceTimeTree:
    """The tree's nodes (position [m], step, cost from the start, parent) and the best complete path so far."""

    def __init__(self, site: Site, positions: np.ndarray, radius: float, max_hop_steps: int) -> None:
        self.site, self.mission, self.positions = site, site.mission, positions
        self.consts = sensor_constants(site)
        self.radius, self.max_hop_steps = radius, max_hop_steps
        self.pos, self.step, self.cost, self.parent = [self.mission.start.copy()], [0], [0.0], [-1]
        self.best_total, self.best_node = np.inf, -1

    def free_segment(self, p: np.ndarray, q: np.ndarray) -> bool:
        return not any(segment_hits_building(p, q, b, self.mission.clearance) for b in self.site.buildings)

    def edge_cost(self, p: np.ndarray, kp: int, q: np.ndarray, kq: int) -> float:
        times = self.mission.step_times[kp:kq]
        return float(np.sum(hazard_at(_edge_points(p, kp, q, kq), times, self.positions, self.site, self.consts)))

    def within_reach(self, dist: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """Whether a hop of `dist` [m] over `steps` (> 0) steps is no faster than v_max and not too long."""
        m = self.mission
        return (steps > 0) & (dist <= m.max_speed * steps * m.dt + 1e-9) & (steps <= self.max_hop_steps)

    def try_goal(self, i: int) -> None:
        """The final hop from node i to (goal, N), kept when it completes the cheapest path so far."""
        m, k = self.mission, self.step[i]
        if np.linalg.norm(m.goal - self.pos[i]) <= m.max_speed * (m.steps - k) * m.dt + 1e-9 \
                and self.free_segment(self.pos[i], m.goal):
            total = self.cost[i] + self.edge_cost(self.pos[i], k, m.goal, m.steps)
            if total < self.best_total:
                self.best_total, self.best_node = total, i

    def extend(self, q: np.ndarray, k: int) -> None:
        """RRT*'s step for the sample (q, k): the cheapest parent among the near reachable nodes (the first
        reachable one when none is near), then later neighbours rewired through the new node."""
        P, S = np.array(self.pos), np.array(self.step)
        dist = np.linalg.norm(P - q, axis=1)
        reachable = self.within_reach(dist, k - S)
        near = reachable & (dist <= self.radius)
        candidates = np.flatnonzero(near) if near.any() else np.flatnonzero(reachable)[:1]
        best_parent, best_cost = -1, np.inf
        for i in candidates:
            if self.free_segment(P[i], q):
                c = self.cost[i] + self.edge_cost(P[i], int(S[i]), q, k)
                if c < best_cost:
                    best_parent, best_cost = int(i), c
        if best_parent < 0:
            return
        self.pos.append(q)
        self.step.append(k)
        self.cost.append(best_cost)
        self.parent.append(best_parent)
        new = len(self.pos) - 1
        for i in np.flatnonzero(self.within_reach(dist, S - k) & (dist <= self.radius)):
            if self.free_segment(q, P[i]):
                self._rewire(int(i), new, best_cost + self.edge_cost(q, k, P[i], int(S[i])))
        self.try_goal(new)

    def _rewire(self, i: int, new: int, through_new: float) -> None:
        """Node i's parent becomes `new` when that is cheaper; the saving propagates to i's subtree."""
        if through_new >= self.cost[i] - 1e-12:
            return
        delta = through_new - self.cost[i]
        self.parent[i] = new
        stack = [i]
        while stack:
            n = stack.pop()
            self.cost[n] += delta
            stack.extend(child for child, p in enumerate(self.parent) if p == n)

    def best_path(self) -> np.ndarray:
        """The cheapest complete path, interpolated at every step: (N+1, 2) [m]."""
        m = self.mission
        chain = [self.best_node]
        while self.parent[chain[-1]] >= 0:
            chain.append(self.parent[chain[-1]])
        chain.reverse()
        path = np.zeros((m.steps + 1, 2))
        for a, b in zip(chain, [*chain[1:], None], strict=True):
            pa, ka = self.pos[a], self.step[a]
            pb, kb = (m.goal, m.steps) if b is None else (self.pos[b], self.step[b])
            path[ka:kb] = _edge_points(pa, ka, pb, kb)
        path[m.steps] = m.goal
        return path


def stp_rrt_star(site: Site, positions: np.ndarray, rng: np.random.Generator, iterations: int = 1500,
                 neighbour_radius: float | None = None, max_hop_steps: int = 25) -> np.ndarray:
    """A collision-free, speed-feasible path z_0..z_N of low hazard against `positions` (N+1, 2) [m]."""
    m = site.mission
    x0, x1, y0, y1 = site.bounds
    tree = _SpaceTimeTree(site, positions, neighbour_radius or 0.15 * max(x1 - x0, y1 - y0), max_hop_steps)
    tree.try_goal(0)
    for _ in range(iterations):
        q = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
        if any(b.signed_distance(q) < m.clearance for b in site.buildings):
            continue
        tree.extend(q, int(rng.integers(1, m.steps)))
    if tree.best_node < 0:
        raise RuntimeError("STP-RRT* found no path to the goal; raise options.rrt_iterations or the horizon")
    return tree.best_path()
