"""Shortest paths on an 8-connected grid of free cells (Dijkstra over a sparse graph).

The complete search behind RRT* (it finds the narrow passages a sampling budget misses), the
metrics' reference path and the real-map case finder. A search for a path shorter than a known
one is bounded (``max_cells``): such a path lies inside the ellipse with foci start and goal and
major axis the bound, so the search runs on that ellipse's bounding box, leaves out the cells whose
octile distances to start and goal add up to more than the bound, and stops there; in octile
length no shorter path is missed. The bound grows in stages from 1.5 times the octile distance, so
the cost follows the path rather than the bound given; each stage is exact, so the path is the one
a single search at the caller's bound finds.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import label
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

SQRT2 = math.sqrt(2.0)
FIRST_STAGE_STRETCH = 1.5
"""The first stage's bound: this times the octile distance from start to goal (plus spare)."""
FIRST_STAGE_SPARE_CELLS = 8.0
STAGE_GROWTH = 2.0
"""Each further stage's bound over the last: the stages' total work stays within 4/3 of the
last stage's."""
_STEPS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
"""The 8 neighbours (dy, dx), in the order of the node numbers they lead to."""
_EIGHT_CONNECTED = np.ones((3, 3), dtype=bool)


def grid_graph(free: np.ndarray) -> csr_matrix:
    """Sparse 8-connected graph of the free cells of a (H, W) mask, every edge in both
    directions (search it with ``directed=True``); node = iy * W + ix, edge cost in cells (1 or
    sqrt 2). Built row by row in node order, so it needs no sorting."""
    h, w = free.shape
    padded = np.zeros((h + 2, w + 2), dtype=bool)
    padded[1:-1, 1:-1] = free
    edge = np.empty((h, w, len(_STEPS)), dtype=bool)
    for k, (dy, dx) in enumerate(_STEPS):
        np.logical_and(free, padded[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w], out=edge[:, :, k])
    indptr = np.zeros(h * w + 1, dtype=np.int32)
    np.cumsum(edge.sum(axis=2).ravel(), out=indptr[1:])
    offsets = np.array([dy * w + dx for dy, dx in _STEPS], dtype=np.int32)
    costs = np.array([SQRT2 if dy and dx else 1.0 for dy, dx in _STEPS])
    nodes = np.arange(h * w, dtype=np.int32).reshape(h, w, 1)
    keep = edge.reshape(-1)
    indices = (nodes + offsets).reshape(-1)[keep]
    data = np.broadcast_to(costs, edge.shape).reshape(-1)[keep]
    return csr_matrix((data, indices, indptr), shape=(h * w, h * w))


def octile_cells(
    a_yx: tuple[int, int], b_y: int | np.ndarray, b_x: int | np.ndarray
) -> float | np.ndarray:
    """Octile distance in cells from cell ``a_yx`` to cells (b_y, b_x) (scalars or arrays)."""
    dy, dx = np.abs(b_y - a_yx[0]), np.abs(b_x - a_yx[1])
    return np.maximum(dy, dx) + (SQRT2 - 1.0) * np.minimum(dy, dx)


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
    if max_cells is None and not _connected(free, start_yx, goal_yx):
        return None
    whole_map = (0, free.shape[0], 0, free.shape[1])
    bound = float(octile_cells(start_yx, *goal_yx)) * FIRST_STAGE_STRETCH
    bound += FIRST_STAGE_SPARE_CELLS
    while max_cells is None or bound < max_cells:
        if max_cells is None and ellipse_box(start_yx, goal_yx, bound, free.shape) == whole_map:
            break  # the stages reach the map's edge: the last one is the whole map
        cells = _bounded_path(free, start_yx, goal_yx, bound)
        if cells is not None:
            return cells
        bound *= STAGE_GROWTH
    return _bounded_path(free, start_yx, goal_yx, max_cells)


def _bounded_path(
    free: np.ndarray, start_yx: tuple[int, int], goal_yx: tuple[int, int], bound: float | None
) -> np.ndarray | None:
    """One Dijkstra search: within ``bound`` cells (the cells that could lie on such a path
    only), or over the whole map (None)."""
    y0, x0 = 0, 0
    if bound is not None:
        box = ellipse_box(start_yx, goal_yx, bound, free.shape)
        if box is None:
            return None
        y0, y1, x0, x1 = box
        ys, xs = np.ogrid[y0:y1, x0:x1]
        within = octile_cells(start_yx, ys, xs) + octile_cells(goal_yx, ys, xs) <= bound
        free = free[y0:y1, x0:x1] & within
    h, w = free.shape
    start = (start_yx[0] - y0) * w + start_yx[1] - x0
    goal = (goal_yx[0] - y0) * w + goal_yx[1] - x0
    if not (free.flat[start] and free.flat[goal]):
        return None
    limit = np.inf if bound is None else bound
    _, pred = dijkstra(
        grid_graph(free), directed=True, indices=start, return_predecessors=True, limit=limit
    )
    if pred[goal] < 0:
        return None
    chain = [goal]
    while chain[-1] != start:
        chain.append(int(pred[chain[-1]]))
    cells = np.stack(np.unravel_index(np.asarray(chain[::-1]), (h, w)), axis=1)
    return cells + np.array([y0, x0])


def _connected(free: np.ndarray, a_yx: tuple[int, int], b_yx: tuple[int, int]) -> bool:
    """Whether two free cells are 8-connected (a labelling costs far less than a search that
    finds nothing)."""
    labels, _ = label(free, structure=_EIGHT_CONNECTED)
    return bool(labels[a_yx] == labels[b_yx])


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
