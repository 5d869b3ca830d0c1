"""Least-cost assignment of tracks to proposals over the gated pairs, without the solver stack.

The node must not load SciPy (tests/test_package_boundaries.py), so the assignment is written here: shortest
augmenting paths with potentials (the Hungarian method in the form of Jonker and Volgenant), walked on the gated
pairs only. A frame's gates are sparse (a proposal lies in the gates of a few tracks) but chained: young tracks,
whose rate is unknown up to the target's top speed, gate widely, so on segame_scenegen's training clips most of a
frame's 100 proposals and 200 tracks are one connected group, and a walk over a dense matrix of that group cost a
vectorised pass over all its columns per step. Here a step is one pair taken off a heap and the edges of one row.

Every row may stay unassigned at no cost (its own column of cost 0): a pair is made only where it lowers the sum,
so a gated pair of positive cost is never made, and a pair is never made to let another be (the costs are the
caller's likelihood against the alternative of leaving both unpaired, tracks.Tracker._assign).
"""

from __future__ import annotations

import heapq

import numpy as np

UNASSIGNED = 0.0  # the cost of leaving a row without a pair


def assign(cost: np.ndarray, gated: np.ndarray) -> tuple[list[tuple[int, int]], int]:
    """Pairs (row, column) of least summed cost among the gated entries of cost (R, C), each row and column used at
    most once, a row or column left unpaired costing nothing (UNASSIGNED); and the steps taken (one column settled off
    the heap each: at most n (n + 1) / 2 for n = min(R, C), none for a row whose least-cost column no row before it
    took)."""
    if gated.shape[0] > gated.shape[1]:  # walk from the smaller side: its rows are placed one by one
        pairs, steps = assign(cost.T, gated.T)
        return [(i, j) for j, i in pairs], steps
    rows, cols = np.nonzero(gated)
    if not rows.size:
        return [], 0
    weights = cost[rows, cols]
    starts = np.searchsorted(rows, np.arange(gated.shape[0] + 1))
    edges = [list(zip(cols[a:b].tolist(), weights[a:b].tolist(), strict=True))
             for a, b in zip(starts[:-1].tolist(), starts[1:].tolist(), strict=True)]
    holder, steps = _augment(edges)
    return sorted((i, j) for j, i in holder.items() if j >= 0), steps


def _augment(edges: list[list[tuple[int, float]]]) -> tuple[dict[int, int], int]:
    """Column -> row of the least-cost assignment of every row of `edges` (row i's gated (column, cost) pairs) to a
    column of its own or to its own unassigned column (-1 - i); and the steps taken.

    Dual feasibility is kept throughout (cost - u[row] - v[column] >= 0 on every edge, 0 on those assigned). Warm
    start: u is each row's least cost and a row whose least-cost column is still free takes it; each row left over
    walks a shortest augmenting path (_walk)."""
    n = len(edges)
    edges = [e + [(-1 - i, UNASSIGNED)] for i, e in enumerate(edges)]
    u = [min(w for _, w in e) for e in edges]
    v: dict[int, float] = {}  # column -> potential (0 when absent)
    holder: dict[int, int] = {}  # column -> row
    held: list[int | None] = [None] * n  # row -> column
    left = []
    for i, e in enumerate(edges):
        j = min(e, key=lambda cw: cw[1])[0]
        if j in holder:
            left.append(i)
        else:
            holder[j], held[i] = i, j
    steps = sum(_walk(start, edges, u, v, holder, held) for start in left)
    return holder, steps


def _walk(start: int, edges: list[list[tuple[int, float]]], u: list[float], v: dict[int, float],
          holder: dict[int, int], held: list[int | None]) -> int:
    """Places row `start`: a Dijkstra tree over the reduced costs to the nearest free column, the potentials moved by
    the distances (the tree's edges stay feasible, the path's become tight), the path flipped. Returns its steps."""
    dist: dict[int, float] = {}  # column -> tentative distance
    parent: dict[int, int] = {}  # column -> the row it was reached from
    done: dict[int, float] = {}  # column -> final distance
    reached = {start: 0.0}  # row -> distance
    heap: list[tuple[float, int]] = []
    row, base = start, 0.0
    while True:
        for j, w in edges[row]:
            if j not in done:
                d = base + w - u[row] - v.get(j, 0.0)
                if d < dist.get(j, float("inf")):
                    dist[j], parent[j] = d, row
                    heapq.heappush(heap, (d, j))
        while True:
            base, j = heapq.heappop(heap)
            if j not in done:
                break
        done[j] = base
        if j not in holder:
            break
        row = holder[j]
        reached[row] = base
    for k, dk in reached.items():
        u[k] += base - dk
    for col, dc in done.items():
        v[col] = v.get(col, 0.0) - (base - dc)
    while True:  # flip the path from the free column back to the start
        row = parent[j]
        previous = held[row]
        holder[j], held[row] = row, j
        if row == start:
            return len(done)
        j = previous
