"""Grid search: the bounded search a grid check runs finds what the full one finds, or nothing
when no path could be shorter than the bound; its stages find what one search finds."""

import numpy as np
from scipy.sparse.csgraph import dijkstra

from cgsim.grid.search import (
    _bounded_path,
    cell_path,
    ellipse_box,
    grid_graph,
    straight_runs_removed,
)
from cgsim.planning.rrt import GridPlanner, path_length_m
from cgsim.types import GridFrame


def _octile_cells(cells: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(cells, axis=0), axis=1).sum())


def _random_free(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    free = rng.random((60, 80)) > 0.3
    free[5, 5] = free[50, 70] = True
    return free


def test_bounded_search_finds_the_same_path_length_or_none():
    for seed in range(20):
        free = _random_free(seed)
        full = cell_path(free, (5, 5), (50, 70))
        if full is None:
            assert cell_path(free, (5, 5), (50, 70), max_cells=1e6) is None
            continue
        d = _octile_cells(full)
        bounded = cell_path(free, (5, 5), (50, 70), max_cells=d + 1e-6)
        assert bounded is not None
        assert np.isclose(_octile_cells(bounded), d)
        assert bounded[0].tolist() == [5, 5] and bounded[-1].tolist() == [50, 70]
        assert free[bounded[:, 0], bounded[:, 1]].all()
        assert cell_path(free, (5, 5), (50, 70), max_cells=d - 0.5) is None


def test_ellipse_box_holds_every_path_within_the_bound():
    for seed in range(20):
        free = _random_free(seed)
        full = cell_path(free, (5, 5), (50, 70))
        if full is None:
            continue
        y0, y1, x0, x1 = ellipse_box((5, 5), (50, 70), _octile_cells(full), free.shape)
        assert (full[:, 0] >= y0).all() and (full[:, 0] < y1).all()
        assert (full[:, 1] >= x0).all() and (full[:, 1] < x1).all()
    # shorter than the straight line: nothing to search
    assert ellipse_box((0, 0), (0, 10), 9.0, (20, 20)) is None
    # start = goal: a square round it
    assert ellipse_box((10, 10), (10, 10), 4.0, (20, 20)) == (7, 14, 7, 14)


def test_straight_runs_removed_keeps_the_ends_and_every_turn():
    cells = np.array([[0, 0], [0, 1], [0, 2], [1, 3], [2, 4], [3, 4], [4, 4]])
    assert straight_runs_removed(cells).tolist() == [[0, 0], [0, 2], [2, 4], [4, 4]]
    assert straight_runs_removed(cells[:2]).tolist() == [[0, 0], [0, 1]]


def test_grid_path_bounded_by_a_shorter_path_finds_nothing():
    frame = GridFrame((100, 100), 0.1, (0.0, 0.0))
    occ = np.zeros((100, 100), bool)
    occ[:, 48:52] = True
    occ[75:90, 48:52] = False  # one gap, in the north
    grid = GridPlanner(occ, frame, 0.25, np.array([1.0, 1.0]), np.array([9.0, 1.0]))
    full = grid.grid_path()
    assert full is not None
    length = path_length_m(full)
    bounded = grid.grid_path(shorter_than_m=length + 0.01)
    assert bounded is not None and np.isclose(path_length_m(bounded), length)
    # the straight line (8 m) is the only thing shorter than 0.9 x ~16 m: no grid path
    assert grid.grid_path(shorter_than_m=0.7 * length) is None


def _random_case(seed: int) -> tuple[np.ndarray, tuple[int, int], tuple[int, int], float]:
    """A random mask of random size and density, two of its free cells and a random bound."""
    rng = np.random.default_rng(seed)
    h, w = (int(v) for v in rng.integers(3, 90, 2))
    free = rng.random((h, w)) > rng.uniform(0.0, 0.5)
    ys, xs = np.nonzero(free)
    i, j = rng.integers(0, len(ys), 2)
    start, goal = (int(ys[i]), int(xs[i])), (int(ys[j]), int(xs[j]))
    bound = rng.uniform(0.5, 4.0) * float(np.hypot(h, w)) + rng.uniform(0.0, 4.0)
    return free, start, goal, bound


def _same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    return (a is None and b is None) or (
        a is not None and b is not None and a.shape == b.shape and bool((a == b).all())
    )


def test_staged_search_finds_the_path_one_search_finds():
    """The stages (small bounds first) return the very cells a single search at the caller's
    bound, or over the whole map, returns: flights do not change with them."""
    for seed in range(200):
        free, start, goal, bound = _random_case(seed)
        if not free.any():
            continue
        assert _same(cell_path(free, start, goal, bound), _bounded_path(free, start, goal, bound))
        assert _same(cell_path(free, start, goal), _bounded_path(free, start, goal, None))


def test_unbounded_search_of_a_walled_off_goal_finds_nothing():
    free = np.ones((40, 60), bool)
    free[:, 30] = False
    assert cell_path(free, (5, 5), (35, 55)) is None
    free[20, 30] = True  # a gap: one way through
    cells = cell_path(free, (5, 5), (35, 55))
    assert cells is not None and [20, 30] in cells.tolist()


def test_grid_graph_holds_each_free_neighbour_both_ways():
    rng = np.random.default_rng(3)
    free = rng.random((30, 40)) > 0.3
    graph = grid_graph(free)
    assert (graph != graph.T).nnz == 0
    assert graph.has_sorted_indices
    dense = graph.toarray()
    for iy, ix in [(0, 0), (10, 17), (29, 39), (15, 0)]:
        node = iy * 40 + ix
        expected = {}
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                y, x = iy + dy, ix + dx
                if (dy or dx) and 0 <= y < 30 and 0 <= x < 40 and free[iy, ix] and free[y, x]:
                    expected[y * 40 + x] = np.hypot(dy, dx)
        got = {int(j): float(dense[node, j]) for j in np.flatnonzero(dense[node])}
        assert got.keys() == expected.keys()
        assert np.allclose([got[k] for k in expected], list(expected.values()))
    # searched as a directed graph it gives the undirected distances
    start = int(np.flatnonzero(free.ravel())[0])
    directed = dijkstra(graph, directed=True, indices=start)
    assert np.array_equal(directed, dijkstra(graph, directed=False, indices=start))
