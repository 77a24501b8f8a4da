"""Mean path: RRT* on the inflated grid, the fallback link, and reuse of a valid path."""

import numpy as np
import pytest

from cgsim.grid.fields import obstacle_distance_m
from cgsim.planning.rrt import GridPlanner
from cgsim.types import GridFrame

RES = 0.1
FRAME = GridFrame((100, 100), RES, (0.0, 0.0))  # 10 m x 10 m


def _wall_map(gap: bool) -> np.ndarray:
    occ = np.zeros((100, 100), bool)
    occ[:, 48:52] = True  # a north-south wall at x = 4.8 .. 5.2 m
    if gap:
        occ[75:90, 48:52] = False  # a 1.5 m gap in the north
    return occ


def _min_edge_distance_along(occ: np.ndarray, path: np.ndarray) -> float:
    s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    q = np.linspace(0, s[-1], 2000)
    pts = np.stack([np.interp(q, s, path[:, 0]), np.interp(q, s, path[:, 1])], axis=1)
    dist = obstacle_distance_m(occ, RES) - 0.5 * RES
    return float(FRAME.lookup(dist, pts, off_map=0.0).min())


def test_rrt_star_finds_a_clear_path_through_the_gap():
    occ = _wall_map(gap=True)
    grid = GridPlanner(occ, FRAME, 0.25, np.array([1.0, 1.0]), np.array([9.0, 1.0]))
    mean = grid.plan(time_budget_s=10.0, range_m=3.0, goal_bias=0.1, iterations=1000, seed=1)
    assert mean.found and mean.method == "rrt*"
    np.testing.assert_allclose(mean.path_xy[0], [1, 1])
    np.testing.assert_allclose(mean.path_xy[-1], [9, 1])
    assert grid.path_free(mean.path_xy)
    # the path goes through the gap (y >= 7.5 m) and keeps the inflation (half a cell for the
    # sphere tracing's sampling); measured ~0.22-0.25 m
    assert mean.path_xy[:, 1].max() > 7.4
    assert _min_edge_distance_along(occ, mean.path_xy) >= 0.25 - 0.5 * RES
    length = np.sum(np.linalg.norm(np.diff(mean.path_xy, axis=0), axis=1))
    assert length < 1.3 * 16.2  # shortest ~16.2 m over the gap's corner; measured ~16.5 m


def test_direct_line_skips_rrt_and_reuse_keeps_a_valid_path():
    occ = _wall_map(gap=True)
    grid = GridPlanner(occ, FRAME, 0.25, np.array([1.0, 8.2]), np.array([9.0, 8.2]))
    assert grid.plan(0.05, 3.0, 0.1).method == "direct"
    grid = GridPlanner(occ, FRAME, 0.25, np.array([1.0, 1.0]), np.array([9.0, 1.0]))
    first = grid.plan(10.0, 3.0, 0.1, iterations=1000, seed=1)
    moved = GridPlanner(occ, FRAME, 0.25, first.path_xy[0] + [0.0, 0.3], np.array([9.0, 1.0]))
    again = moved.plan(0.05, 3.0, 0.1, previous=first)
    assert again.method == "reused" and again.found and moved.path_free(again.path_xy)


def test_fallback_links_the_closest_node_to_the_goal_when_blocked():
    occ = _wall_map(gap=False)
    goal = np.array([9.0, 1.0])
    grid = GridPlanner(occ, FRAME, 0.25, np.array([1.0, 1.0]), goal)
    mean = grid.plan(time_budget_s=10.0, range_m=3.0, goal_bias=0.1, iterations=1000, seed=1)
    assert not mean.found and mean.method == "fallback"
    np.testing.assert_allclose(mean.path_xy[-1], goal)
    assert mean.reachable == len(mean.path_xy) - 1
    last_reached = mean.path_xy[mean.reachable - 1]
    # the tree's closest node sits at the inflated wall face (x = 4.8 - 0.25); measured ~4.5 m
    assert 4.2 < last_reached[0] < 4.8
    assert abs(last_reached[1] - 1.0) < 1.5
    assert grid.path_free(mean.path_xy[: mean.reachable])


@pytest.mark.parametrize("goal_x", [4.75, 5.3])
def test_goal_inside_inflated_space_is_still_reachable(goal_x):
    occ = _wall_map(gap=True)
    goal = np.array([goal_x, 3.0])  # 0.05-0.1 m from the wall's face: inside the 0.25 m inflation
    grid = GridPlanner(occ, FRAME, 0.25, np.array([1.0, 1.0]), goal)
    mean = grid.plan(time_budget_s=10.0, range_m=3.0, goal_bias=0.2, iterations=1000, seed=1)
    assert mean.found
    np.testing.assert_allclose(mean.path_xy[-1], goal)


def test_reused_path_drops_vertices_behind_the_drone():
    """A reused path whose next vertex lies behind the drone would start with a hairpin."""
    from cgsim.planning.rrt import _rejoin

    previous = np.array([[12.35, 16.40], [11.75, 16.74], [21.0, 12.0]])
    out = _rejoin(previous, np.array([12.35, 16.40]), 0.1)
    np.testing.assert_allclose(out, [[12.35, 16.40], [21.0, 12.0]])
    # a vertex ahead is kept
    ahead = np.array([[0.0, 0.0], [2.0, 1.0], [4.0, 0.0]])
    np.testing.assert_allclose(_rejoin(ahead, np.array([0.5, 0.0]), 0.1)[-2:], ahead[1:])


def _zigzag_corridor() -> np.ndarray:
    """Walls everywhere but a 0.8 m corridor: east along y = 1, a 45-degree leg north-west, then
    north (the shape of the ``corridor_diagonal`` preset, on this test's 10 m grid)."""
    free = np.zeros((100, 100), bool)
    centre = np.concatenate(
        [
            np.stack([np.linspace(1.0, 7.0, 120), np.full(120, 1.0)], axis=1),
            np.stack([np.linspace(7.0, 2.0, 140), np.linspace(1.0, 6.0, 140)], axis=1),
            np.stack([np.full(80, 2.0), np.linspace(6.0, 9.0, 80)], axis=1),
        ]
    )
    iy, ix = np.mgrid[0:100, 0:100]
    cx, cy = (ix + 0.5) * RES, (iy + 0.5) * RES
    for x, y in centre:
        free |= (cx - x) ** 2 + (cy - y) ** 2 <= 0.4**2
    return ~free


def test_grid_search_finds_the_narrow_corridor_rrt_star_misses():
    """With a sampling budget too small for the 0.3 m band left by inflation, RRT* reaches no
    goal; the grid search over the same valid cells returns a free path instead of the
    straight-link fallback (which would lead back towards the start)."""
    occ = _zigzag_corridor()
    start, goal = np.array([1.0, 1.0]), np.array([2.0, 9.0])
    grid = GridPlanner(occ, FRAME, 0.25, start, goal)
    missed = grid.plan(1.0, 3.0, 0.1, iterations=50, grid_search=False)
    assert missed.method == "fallback" and not missed.found
    mean = grid.plan(1.0, 3.0, 0.1, iterations=50)
    assert mean.method == "grid" and mean.found
    np.testing.assert_allclose(mean.path_xy[0], start)
    np.testing.assert_allclose(mean.path_xy[-1], goal)
    assert grid.path_free(mean.path_xy)
    assert _min_edge_distance_along(occ, mean.path_xy) >= 0.25 - 0.5 * RES
    # along the corridor's centre line: 6 + 7.07 + 3 = 16.1 m; string pulling cuts the corners
    length = np.sum(np.linalg.norm(np.diff(mean.path_xy, axis=0), axis=1))
    assert 13.0 < length < 16.5


def test_grid_search_reports_a_goal_that_is_not_connected():
    grid = GridPlanner(
        _wall_map(gap=False), FRAME, 0.25, np.array([1.0, 1.0]), np.array([9.0, 1.0])
    )
    assert grid.grid_path() is None
    assert grid.plan(0.05, 3.0, 0.1, iterations=100).method == "fallback"


def test_grid_check_keeps_the_grid_path_through_a_gap_rrt_star_missed():
    """Two gaps in the wall: a 0.7 m one on the short way (a 0.2 m band once obstacles are
    inflated, rarely sampled) and a wide one in the north. RRT* on a small budget goes the long
    way; with ``grid_check`` the grid search runs too and its shorter path through the gap wins."""
    occ = _wall_map(gap=True)
    occ[18:25, 48:52] = False  # y = 1.8 .. 2.5 m
    start, goal = np.array([1.0, 5.0]), np.array([9.0, 0.5])
    grid = GridPlanner(occ, FRAME, 0.25, start, goal)
    rrt = grid.plan(10.0, 3.0, 0.1, iterations=200, seed=1)
    assert rrt.method == "rrt*" and rrt.path_xy[:, 1].max() > 7.4  # the long way, north
    checked = grid.plan(10.0, 3.0, 0.1, iterations=200, seed=1, grid_check=True)
    assert checked.method == "grid" and checked.found
    assert grid.path_free(checked.path_xy)
    assert checked.path_xy[:, 1].max() < 5.1  # through the narrow gap
    length = np.sum(np.linalg.norm(np.diff(checked.path_xy, axis=0), axis=1))
    assert length < 10.0  # ~9.3 m through the gap; ~13 m round by the north


def _dense_clearance_cells(grid: GridPlanner, a: np.ndarray, b: np.ndarray) -> float:
    """Least distance (cells) from points sampled every 0.01 cell along a-b to the centre of an
    invalid cell (off the map counts as invalid)."""
    n = max(2, int(np.linalg.norm(b - a) / (0.01 * RES)) + 1)
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    bad = np.argwhere(~grid.valid)[:, ::-1]  # (ix, iy)
    centres = (bad + 0.5) * RES
    d = np.linalg.norm(pts[:, None, :] - centres[None, :, :], axis=2).min() / RES
    inside = (pts >= 0.0).all() and (pts < 10.0).all()
    return float(d) if inside else 0.0


@pytest.mark.slow  # 300 segments against a dense reference
def test_segment_check_sees_every_blocked_cell_it_crosses_and_passes_clear_ones():
    # the sphere tracing's guarantees: a segment that keeps two cells from every invalid cell
    # centre is free; one that passes within a quarter cell of one is blocked
    rng = np.random.default_rng(3)
    occupied = np.zeros((100, 100), bool)
    for _ in range(12):
        x, y = rng.integers(5, 95, 2)
        occupied[y : y + rng.integers(1, 6), x : x + rng.integers(1, 6)] = True
    grid = GridPlanner(occupied, FRAME, 0.15, np.array([0.5, 0.5]), np.array([9.5, 9.5]))
    seen = {"free": 0, "blocked": 0}
    for _ in range(300):
        a = rng.uniform(0.3, 9.7, 2)
        b = np.clip(a + rng.normal(0.0, 2.5, 2), 0.3, 9.7)
        clearance = _dense_clearance_cells(grid, a, b)
        if clearance >= 2.0:
            assert grid.segment_free(a[0], a[1], b[0], b[1])
            seen["free"] += 1
        elif clearance <= 0.25:
            assert not grid.segment_free(a[0], a[1], b[0], b[1])
            seen["blocked"] += 1
    assert seen["free"] >= 20 and seen["blocked"] >= 20
