"""Approach contexts: sensed along a route from a start towards a goal, as a flight sees a tile."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

from cgsim.errors import ConfigError
from cgsim.grid.search import grid_graph
from cgsim.predict.approach import (
    ApproachConfig,
    ContextsConfig,
    approach_window,
    fly_approach,
    safe_cells,
)
from cgsim.predict.dataset import cut_tiles, load_split
from cgsim.predict.sources import SourceMap

CELL_M = 0.2


def wall_map() -> np.ndarray:
    """A 24 x 16 m hall with a wall across its middle from the south edge to y = 12 m: every
    route between the west and east halves bends round the wall's north end."""
    occ = np.zeros((80, 120), bool)
    occ[:60, 59:61] = True
    return occ


def geodesic_m(safe: np.ndarray, yx: tuple[int, int]) -> np.ndarray:
    """(H, W) shortest 8-connected path length from cell ``yx`` over ``safe``, metres."""
    d = dijkstra(grid_graph(safe), directed=True, indices=yx[0] * safe.shape[1] + yx[1])
    return d.reshape(safe.shape) * CELL_M


def cell_of(xy: np.ndarray) -> tuple[int, int]:
    return int(xy[1] / CELL_M), int(xy[0] / CELL_M)


def test_shortest_route_scans_along_a_shortest_path_towards_the_goal():
    """Every scan pose lies on a shortest path from start to goal (arc length so far plus the
    geodesic distance left = the start's geodesic distance), each one nearer the goal."""
    occ = wall_map()
    cfg = ApproachConfig(straight_fraction=0.0)
    safe = safe_cells(occ, CELL_M, cfg.clearance_m)
    for seed in range(6):
        f = fly_approach(occ, CELL_M, np.random.default_rng(seed), cfg)
        assert f is not None and f.route == "shortest"
        assert cfg.min_goal_m - 0.3 <= np.hypot(*(f.goal_xy - f.start_xy)) <= cfg.max_goal_m + 0.3
        to_goal = geodesic_m(safe, cell_of(f.goal_xy))
        left = np.array([to_goal[cell_of(p)] for p in f.poses_xy])
        flown = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(f.poses_xy, axis=0).T))])
        assert np.allclose(flown + left, left[0], atol=0.08 * left[0] + 0.5)  # measured <= 0.55 m
        assert (np.diff(left) < 0.05).all()  # measured: never increases
        assert np.allclose(f.poses_xy[0], f.start_xy)
        steps = np.hypot(*np.diff(f.poses_xy, axis=0).T)
        assert (steps <= 1.3 * cfg.step_m + 1e-9).all()


def test_a_bending_route_stops_two_to_four_metres_before_the_corner():
    """Start and goal on opposite sides of the wall: the path bends round its end, and the
    approach stops 2-4 m (along the path) before that corner."""
    occ = wall_map()
    cfg = ApproachConfig(straight_fraction=0.0, bend_stop_prob=1.0, min_goal_m=10.0)
    crossed = 0
    for seed in range(12):
        f = fly_approach(occ, CELL_M, np.random.default_rng(seed), cfg)
        assert f is not None
        line = f.start_xy + np.outer(np.linspace(0, 1, 2000), f.goal_xy - f.start_xy)
        if not occ[(line[:, 1] / CELL_M).astype(int), (line[:, 0] / CELL_M).astype(int)].any():
            continue  # the wall is not in the way
        crossed += 1
        seg = np.hypot(*np.diff(f.path_xy, axis=0).T)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        here = f.poses_xy[-1]
        # arc length of the stop on the polyline (it lies on one of its segments)
        d = [
            np.hypot(*(here - a)) + np.hypot(*(b - here)) - s
            for a, b, s in zip(f.path_xy[:-1], f.path_xy[1:], seg, strict=True)
        ]
        k = int(np.argmin(d))
        stop = arc[k] + np.hypot(*(here - f.path_xy[k]))
        before = arc[1:-1] - stop
        assert before.size, "a route round the wall has a corner"
        # 2-4 m before one of the corners (or at the start when the corner is nearer than 2 m)
        assert ((before >= 2.0 - 1e-6) & (before <= 4.0 + 1e-6)).any() or stop == 0.0
    assert crossed >= 3  # measured 8 of 12


def test_straight_route_stops_before_the_first_obstacle_on_the_line():
    occ = wall_map()
    cfg = ApproachConfig(straight_fraction=1.0, min_goal_m=10.0)
    blocked = 0
    for seed in range(12):
        f = fly_approach(occ, CELL_M, np.random.default_rng(seed), cfg)
        assert f is not None and f.route == "straight"
        u = (f.goal_xy - f.start_xy) / np.hypot(*(f.goal_xy - f.start_xy))
        rel = f.poses_xy - f.start_xy
        assert np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0]).max() < 1e-6  # on the line
        line = f.start_xy + np.outer(np.linspace(0, 1, 2000), f.goal_xy - f.start_xy)
        hits = occ[(line[:, 1] / CELL_M).astype(int), (line[:, 0] / CELL_M).astype(int)]
        if hits.any():
            blocked += 1
            to_wall = np.hypot(*(line[np.argmax(hits)] - f.poses_xy[-1]))
            assert 2.0 <= to_wall <= 4.0 + cfg.clearance_m + 0.3  # measured 2.3-4.0 m
    assert blocked >= 3  # measured 8 of 12


def test_approach_context_is_what_the_scans_saw():
    """No observed cell contradicts the true map, and every observed cell is within the 4 m
    range of a scan pose."""
    occ = wall_map()
    rng = np.random.default_rng(0)
    occ[rng.random(occ.shape) < 0.02] = True
    cfg = ApproachConfig()
    yy, xx = np.mgrid[: occ.shape[0], : occ.shape[1]]
    centres = np.stack([(xx + 0.5) * CELL_M, (yy + 0.5) * CELL_M], axis=-1)
    for seed in range(4):
        f = fly_approach(occ, CELL_M, np.random.default_rng(seed), cfg)
        assert f is not None
        ctx = f.context
        wrong = (ctx.occupied & ~occ) | (ctx.free & occ)
        assert wrong.mean() < 0.002  # measured 0.0
        near = np.min([np.hypot(*(centres - p).transpose(2, 0, 1)) for p in f.poses_xy], axis=0)
        assert near[ctx.known].max() <= cfg.max_range_m + 2 * CELL_M


def test_window_puts_the_drone_behind_its_centre_facing_the_goal():
    occ = wall_map()
    cfg = ApproachConfig(lateral_jitter=0.0)
    rng = np.random.default_rng(3)
    for seed in range(6):
        f = fly_approach(occ, CELL_M, np.random.default_rng(seed), cfg)
        assert f is not None
        rows, cols = approach_window(f, occ.shape, 64, CELL_M, rng, cfg)
        assert rows.stop - rows.start == 64 and cols.stop - cols.start == 64
        here_c = f.poses_xy[-1] / CELL_M
        assert rows.start <= here_c[1] <= rows.stop and cols.start <= here_c[0] <= cols.stop
        u = f.goal_xy - f.poses_xy[-1]
        if np.hypot(*u) < 1.0:
            continue
        centre = np.array([(cols.start + cols.stop) / 2, (rows.start + rows.stop) / 2])
        ahead = (centre - here_c) @ (u / np.hypot(*u))
        inside = 0 < cols.start and cols.stop < occ.shape[1] and 0 < rows.start
        if inside and rows.stop < occ.shape[0]:  # not pushed back by the map edge
            assert 0.1 * 64 - 1 <= ahead <= 0.4 * 64 + 1


def test_cut_tiles_mixes_approaches_and_walks():
    """``approach_fraction`` 0 keeps the walk tiles exactly; 1 gives other contexts, as truthful."""
    occ = wall_map()
    src = SourceMap("wall", "test", occ, CELL_M)
    split = load_split("models/predictor/split_approach.toml")
    assert 0 < split.contexts.approach_fraction < 1
    walk_t, walk_c = cut_tiles(src, 4, 64, CELL_M, np.random.default_rng(0))
    none = ContextsConfig(approach_fraction=0.0)
    t0, c0 = cut_tiles(src, 4, 64, CELL_M, np.random.default_rng(0), none)
    assert np.array_equal(walk_t, t0) and np.array_equal(walk_c, c0)
    every = ContextsConfig(approach_fraction=1.0)
    t1, c1 = cut_tiles(src, 4, 64, CELL_M, np.random.default_rng(0), every)
    assert not np.array_equal(c1, walk_c)
    assert ((c1 == 1) <= t1).all() and ((c1 == 0) <= ~t1).all()
    assert (c1 >= 0).mean() > 0.05


def test_bad_contexts_table_names_file_and_field(tmp_path):
    base = "[real]\ntrain = []\nval = []\n[generated]\nkinds = []\ntrain_seeds = [0, 1]\n"
    base += "val_seeds = [1, 2]\n"
    p = tmp_path / "split.toml"
    p.write_text(base + "[contexts]\napproach_fraction = 1.5\n")
    with pytest.raises(ConfigError, match=r"split.toml: field 'contexts.approach_fraction'"):
        load_split(p)
    p.write_text(base + "[contexts.approach]\nstop_before_max_m = 1.0\n")
    with pytest.raises(ConfigError, match=r"split.toml.*contexts.approach.stop_before_max_m"):
        load_split(p)
    p.write_text(base + "[contexts]\napproach_fractoin = 0.5\n")
    with pytest.raises(ConfigError, match="unknown field"):
        load_split(p)
