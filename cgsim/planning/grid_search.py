"""Shortest paths on a grid of free cells: the complete planner behind RRT* and the metrics.

RRT* with a fixed iteration budget misses narrow passages (a 0.8 m corridor with 45-degree legs
leaves a 0.3 m band for the drone's centre once obstacles are inflated); a grid search over the
same valid cells finds every path the grid holds. It runs only when RRT* fails, and it is the
reference behind ``shortest_path_m`` and the real-map case finder.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra


def grid_graph(free: np.ndarray) -> csr_matrix:
    """Sparse 8-connected graph of the free cells of a (H, W) mask; node = iy * W + ix, edge cost
    in cells (1 or sqrt 2)."""
    h, w = free.shape
    index = np.arange(h * w).reshape(h, w)
    rows, cols, costs = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        # cells (y, x) and their neighbours (y + dy, x + dx), both on the map
        src = (slice(0, h - dy), slice(max(0, -dx), w - max(0, dx)))
        dst = (slice(dy, h), slice(max(0, dx), w - max(0, -dx)))
        ok = free[src] & free[dst]
        rows.append(index[src][ok])
        cols.append(index[dst][ok])
        costs.append(np.full(int(ok.sum()), np.hypot(dx, dy)))
    return coo_matrix(
        (np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w)
    ).tocsr()


def cell_path(
    free: np.ndarray, start_yx: tuple[int, int], goal_yx: tuple[int, int]
) -> np.ndarray | None:
    """(N, 2) [iy, ix] cells of a shortest 8-connected path over ``free``, start and goal
    included (both must be free); None when the goal is not connected to the start."""
    h, w = free.shape
    if not (free[start_yx] and free[goal_yx]):
        return None
    start, goal = start_yx[0] * w + start_yx[1], goal_yx[0] * w + goal_yx[1]
    if start == goal:
        return np.array([start_yx])
    _, pred = dijkstra(grid_graph(free), directed=False, indices=start, return_predecessors=True)
    if pred[goal] < 0:
        return None
    chain = [goal]
    while chain[-1] != start:
        chain.append(int(pred[chain[-1]]))
    return np.stack(np.unravel_index(np.asarray(chain[::-1]), (h, w)), axis=1)


def string_pull(cells_yx: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Greedy shortcutting of a grid path: from each kept cell jump to the farthest visible one
    (lines of sight sampled at quarter cells through ``free``)."""
    pts = cells_yx.astype(float)
    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        j = len(pts) - 1
        while j > i + 1 and not _line_free(pts[i], pts[j], free):
            j = max(i + 1, i + (j - i) // 2) if j - i > 64 else j - 1
        out.append(pts[j])
        i = j
    return np.asarray(out)


def _line_free(a: np.ndarray, b: np.ndarray, free: np.ndarray) -> bool:
    n = int(np.ceil(np.abs(b - a).max() * 4)) + 1
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = np.rint(a + (b - a) * t).astype(int)
    return bool(free[pts[:, 0], pts[:, 1]].all())
