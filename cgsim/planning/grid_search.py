"""Shortest paths on a grid of free cells: the complete planner behind RRT* and the metrics.

RRT* with a fixed iteration budget misses narrow passages (a 0.8 m corridor with 45-degree legs
leaves a 0.3 m band for the drone's centre once obstacles are inflated); a grid search over the
same valid cells finds every path the grid holds. It runs when RRT* fails and, with
``rrt.grid_check``, after every solve to check RRT*'s path; it is also the reference behind
``shortest_path_m`` and the real-map case finder.

A check only asks whether some path is shorter than one already known, so it is bounded
(``max_cells``): a path of octile length D stays inside the ellipse with foci start and goal and
major axis D, so the search runs on that ellipse's bounding box and stops at D. In octile
length the bound is exact: no path it misses is shorter (``GridPlanner.grid_path`` turns a
length in metres into cells with the octile stretch and a few spare cells).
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
    free: np.ndarray,
    start_yx: tuple[int, int],
    goal_yx: tuple[int, int],
    max_cells: float | None = None,
) -> np.ndarray | None:
    """(N, 2) [iy, ix] cells of a shortest 8-connected path over ``free``, start and goal
    included (both must be free); None when the goal is not connected to the start, or (with
    ``max_cells``) only by paths longer than that many cells."""
    if not (free[start_yx] and free[goal_yx]):
        return None
    if start_yx == goal_yx:
        return np.array([start_yx])
    y0, x0 = 0, 0
    if max_cells is not None:
        box = ellipse_box(start_yx, goal_yx, max_cells, free.shape)
        if box is None:
            return None
        y0, y1, x0, x1 = box
        free = free[y0:y1, x0:x1]
    h, w = free.shape
    start = (start_yx[0] - y0) * w + start_yx[1] - x0
    goal = (goal_yx[0] - y0) * w + goal_yx[1] - x0
    limit = np.inf if max_cells is None else max_cells
    _, pred = dijkstra(
        grid_graph(free), directed=False, indices=start, return_predecessors=True, limit=limit
    )
    if pred[goal] < 0:
        return None
    chain = [goal]
    while chain[-1] != start:
        chain.append(int(pred[chain[-1]]))
    cells = np.stack(np.unravel_index(np.asarray(chain[::-1]), (h, w)), axis=1)
    return cells + np.array([y0, x0])


def ellipse_box(
    start_yx: tuple[int, int], goal_yx: tuple[int, int], length: float, shape: tuple[int, int]
) -> tuple[int, int, int, int] | None:
    """[y0, y1, x0, x1) cells bounding every path from start to goal no longer than ``length``
    cells (the ellipse with those foci and major axis), clipped to the map; None if even the
    straight line is longer."""
    a = 0.5 * length
    dy, dx = goal_yx[0] - start_yx[0], goal_yx[1] - start_yx[1]
    f = 0.5 * float(np.hypot(dy, dx))
    if a < f:
        return None
    b2 = a * a - f * f
    # squared cosine and sine of the major axis' angle (any angle when start = goal: a circle)
    cos2, sin2 = ((dx / (2 * f)) ** 2, (dy / (2 * f)) ** 2) if f > 0 else (1.0, 0.0)
    half_x = np.sqrt(a * a * cos2 + b2 * sin2) + 1.0
    half_y = np.sqrt(a * a * sin2 + b2 * cos2) + 1.0
    cy, cx = 0.5 * (start_yx[0] + goal_yx[0]), 0.5 * (start_yx[1] + goal_yx[1])
    y0, y1 = max(0, int(np.floor(cy - half_y))), min(shape[0], int(np.ceil(cy + half_y)) + 1)
    x0, x1 = max(0, int(np.floor(cx - half_x))), min(shape[1], int(np.ceil(cx + half_x)) + 1)
    return y0, y1, x0, x1


def straight_runs_removed(cells_yx: np.ndarray) -> np.ndarray:
    """The cells of an 8-connected path where its direction changes, ends kept: the same cells
    are crossed, with far fewer vertices for a line-of-sight shortcut to try."""
    if len(cells_yx) <= 2:
        return cells_yx
    step = np.diff(cells_yx, axis=0)
    turn = np.any(step[1:] != step[:-1], axis=1)
    return cells_yx[np.concatenate([[True], turn, [True]])]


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
