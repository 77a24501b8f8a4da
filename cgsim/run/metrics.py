"""Flight metrics: shortest reference path, SPL, navigation efficiency, map-prediction accuracy."""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from cgsim.planning.fields import obstacle_distance_m
from cgsim.world.grid import OccupancyMap


def grid_graph(free: np.ndarray):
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


def shortest_path_length_m(
    world_map: OccupancyMap,
    start_xy: np.ndarray | tuple[float, float],
    goal_xy: np.ndarray | tuple[float, float],
    clearance_m: float = 0.0,
) -> float:
    """Length of the shortest 8-connected path on the map keeping ``clearance_m`` from obstacles.

    The start and goal cells are always allowed (they may lie within the clearance band).
    Returns ``inf`` when the goal is unreachable.
    """
    free = obstacle_distance_m(world_map.occupied, world_map.resolution_m) > clearance_m
    start = tuple(world_map.world_to_cell(np.asarray(start_xy))[::-1])
    goal = tuple(world_map.world_to_cell(np.asarray(goal_xy))[::-1])
    free[start] = free[goal] = True
    h, w = free.shape
    index = np.arange(h * w).reshape(h, w)
    graph = grid_graph(free)
    _, pred = dijkstra(graph, directed=False, indices=index[start], return_predecessors=True)
    if pred[index[goal]] < 0 and index[goal] != index[start]:
        return float("inf")
    chain = [index[goal]]
    while chain[-1] != index[start]:
        chain.append(pred[chain[-1]])
    cells_yx = np.stack(np.unravel_index(np.asarray(chain[::-1]), (h, w)), axis=1)
    # 8-connected paths overestimate true lengths by up to 8 %; pull the string taut along
    # lines of sight through the free (clearance-respecting) cells
    taut = _string_pull(cells_yx, free)
    return float(np.linalg.norm(np.diff(taut, axis=0), axis=1).sum()) * world_map.resolution_m


def _line_free(a: np.ndarray, b: np.ndarray, free: np.ndarray) -> bool:
    n = int(np.ceil(np.abs(b - a).max() * 4)) + 1
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = np.rint(a + (b - a) * t).astype(int)
    return bool(free[pts[:, 0], pts[:, 1]].all())


def _string_pull(cells_yx: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Greedy shortcutting of a grid path: from each kept cell jump to the farthest visible one."""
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


def spl(success: bool, shortest_m: float, flown_m: float) -> float:
    """Success weighted by path length: S * l / max(l, p).

    A success with nothing to fly and nothing flown (l = p = 0: the start is at the goal) is
    1.0; an unreachable goal (l infinite) is 0.0.
    """
    if not success or not np.isfinite(shortest_m):
        return 0.0
    longest = max(shortest_m, flown_m)
    return float(shortest_m / longest) if longest > 0 else 1.0


def navigation_efficiency(d0_m: float, d_m: float, explored_m2: float) -> float:
    """The paper's N_eff(t) = (d(0) - d(t)) / explored_area(t), metres of progress per m^2 seen."""
    return float((d0_m - d_m) / explored_m2) if explored_m2 > 0 else 0.0


def map_accuracy(
    truth: np.ndarray, predicted: np.ndarray, observed: np.ndarray
) -> tuple[float, float]:
    """(accuracy over unobserved cells, accuracy over the whole map) of a bool predicted map."""
    correct = truth == predicted
    unobserved = ~observed
    acc_unobs = float(correct[unobserved].mean()) if unobserved.any() else 1.0
    return acc_unobs, float(correct.mean())
