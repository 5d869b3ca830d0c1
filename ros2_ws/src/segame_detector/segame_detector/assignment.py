"""Least-cost assignment of tracks to proposals over the gated pairs, without the solver stack.

The node must not load SciPy (tests/test_package_boundaries.py), so the assignment is written here: the gated pairs
are split into their connected groups (a track and the proposals in its gate, the tracks whose gates hold those,
and so on), a group of one track or one proposal is solved by its least cost, and a larger group by the Hungarian
method (shortest augmenting paths with potentials, Kuhn-Munkres in the form of Jonker and Volgenant), one
vectorised pass over the group's columns per step. Every group is assigned as many pairs as its gates allow
before costs are weighed (an ungated pair costs more than any sum of gated ones).
"""

from __future__ import annotations

import numpy as np

UNGATED = 1e9  # the cost of a pair outside the gates: above any sum of gated costs


def assign(cost: np.ndarray, gated: np.ndarray) -> tuple[list[tuple[int, int]], int]:
    """Pairs (row, column) of least summed cost among the gated entries of cost (R, C), each row and column used at
    most once and as many pairs as the gates allow; and the steps taken (one vectorised pass over a group's
    columns each, at most n (n + 1) / 2 for a group whose smaller side is n)."""
    rows, cols = np.flatnonzero(gated.any(axis=1)), np.flatnonzero(gated.any(axis=0))
    if not rows.size:
        return [], 0
    g = gated[np.ix_(rows, cols)]
    c = np.where(g, cost[np.ix_(rows, cols)], UNGATED)
    row_group, col_group = _groups(g)
    pairs, steps = [], 0
    for label in np.unique(row_group):
        r, k = np.flatnonzero(row_group == label), np.flatnonzero(col_group == label)
        sub = c[np.ix_(r, k)]
        if r.size == 1 or k.size == 1:
            i, j = np.unravel_index(int(np.argmin(sub)), sub.shape)
            found, n = [(int(i), int(j))], 1
        elif r.size <= k.size:
            found, n = _hungarian(sub)
        else:
            found, n = _hungarian(sub.T)
            found = [(j, i) for i, j in found]
        steps += n
        pairs += [(int(rows[r[i]]), int(cols[k[j]])) for i, j in found if sub[i, j] < UNGATED]
    return pairs, steps


def _groups(gated: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Connected groups of the bipartite graph of gated pairs (every row and column holds one): each side takes the
    least label across its pairs until none changes, as many rounds as the longest chain of gates."""
    n, m = gated.shape
    row, col = np.arange(n), np.full(m, n)
    big = n + m
    while True:
        new_col = np.minimum(col, np.where(gated, row[:, None], big).min(axis=0))
        new_row = np.minimum(row, np.where(gated, new_col[None, :], big).min(axis=1))
        if np.array_equal(new_row, row) and np.array_equal(new_col, col):
            return row, col
        row, col = new_row, new_col


def _hungarian(a: np.ndarray) -> tuple[list[tuple[int, int]], int]:
    """Least-cost assignment of every row of a (n, m), n <= m, to its own column; and the steps taken."""
    n, m = a.shape
    u, v = np.zeros(n + 1), np.zeros(m + 1)
    p = np.zeros(m + 1, int)  # p[j]: the row (1-based) holding column j; column 0 is the row being placed
    way = np.zeros(m + 1, int)
    steps = 0
    for i in range(1, n + 1):
        p[0], j0 = i, 0
        minv, used = np.full(m + 1, np.inf), np.zeros(m + 1, bool)
        while True:
            steps += 1
            used[j0] = True
            i0 = p[j0]
            reduced = a[i0 - 1] - u[i0] - v[1:]
            free = ~used[1:]
            better = free & (reduced < minv[1:])
            minv[1:][better] = reduced[better]
            way[1:][better] = j0
            j1 = int(np.argmin(np.where(free, minv[1:], np.inf))) + 1
            delta = minv[j1]
            u[p[used]] += delta
            v[used] -= delta
            minv[~used] -= delta
            j0 = j1
            if p[j0] == 0:
                break
        while j0:
            j1 = way[j0]
            p[j0] = p[j1]
            j0 = j1
    return [(int(p[j]) - 1, j - 1) for j in range(1, m + 1) if p[j]], steps
