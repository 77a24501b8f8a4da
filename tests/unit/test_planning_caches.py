"""The speed-ups of a replan give the same answers as the plain computations they replace."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from cgsim.grid.fields import obstacle_distance_m
from cgsim.planning.collision import BoxWorld, surely_clear, sweep_points
from cgsim.planning.field_cache import FieldCache, inflated_grid, with_start_carved
from cgsim.planning.maps import PlanningMap
from cgsim.planning.reward import EvaluationMap
from cgsim.planning.trajectory import PlanTrajectory, clamped_cubic_coefficients
from cgsim.types import GridFrame

RES = 0.1
FRAME = GridFrame((60, 80), RES, (0.0, 0.0))


def _occupied(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    occ = np.zeros(FRAME.shape, bool)
    for _ in range(12):
        x, y = rng.integers(0, 70), rng.integers(0, 50)
        occ[y : y + rng.integers(1, 8), x : x + rng.integers(1, 8)] = True
    return occ


def test_cached_obstacle_fields_equal_fresh_ones_and_follow_reliability() -> None:
    cache = FieldCache()
    occ = _occupied(0)
    rel = np.random.default_rng(1).random(FRAME.shape).astype(np.float32)
    pm = PlanningMap(occ, rel, RES, (0.0, 0.0))
    first = EvaluationMap.from_planning_map(pm, 0.5, cache)
    fresh = EvaluationMap.from_planning_map(pm)
    np.testing.assert_array_equal(first.distance_m, fresh.distance_m)
    np.testing.assert_array_equal(first.obstacle_reliability, fresh.obstacle_reliability)
    # same obstacles, new reliability: a cache hit that still reads the new reliability
    pm2 = PlanningMap(occ, rel * 0.5, RES, (0.0, 0.0))
    second = EvaluationMap.from_planning_map(pm2, 0.5, cache)
    assert (cache.hits, cache.misses) == (1, 1)
    inner = fresh.obstacle_reliability < 1.0  # cells whose nearest obstacle is the map edge read 1
    assert 0 < inner.sum() < inner.size
    np.testing.assert_allclose(
        second.obstacle_reliability[inner], 0.5 * fresh.obstacle_reliability[inner]
    )
    np.testing.assert_array_equal(second.obstacle_reliability[~inner], 1.0)
    # a new obstacle: recomputed
    occ3 = occ.copy()
    iy, ix = np.argwhere(~occ)[len(np.argwhere(~occ)) // 2]
    occ3[iy, ix] = True
    third = EvaluationMap.from_planning_map(PlanningMap(occ3, rel, RES, (0.0, 0.0)), 0.5, cache)
    assert cache.misses == 2 and third.distance_m[iy, ix] == 0.0
    assert first.distance_m[iy, ix] > 0.0


def test_start_carving_keeps_validity_exact_and_clearance_conservative() -> None:
    occ = _occupied(2)
    edge = obstacle_distance_m(occ, RES) - 0.5 * RES
    goal = np.array([7.5, 5.5])
    base = inflated_grid(occ, edge, FRAME, 0.25, (goal,))
    # starts next to obstacles (the disc adds cells) and in the open (it adds none)
    free_cells = np.argwhere((edge > 0.05) & (edge < 0.2))[:5].tolist() + [[5, 5]]
    for iy, ix in free_cells:
        start = np.array([(ix + 0.5) * RES, (iy + 0.5) * RES])
        fast = with_start_carved(base, FRAME, 0.25, start)
        exact = inflated_grid(occ, edge, FRAME, 0.25, (start, goal))
        np.testing.assert_array_equal(fast.valid, exact.valid)
        c_fast, c_exact = np.asarray(fast.clear_cells), np.asarray(exact.clear_cells)
        assert np.all((c_fast > 0) == (c_exact > 0))
        assert np.all(c_fast <= c_exact + 1e-12)  # never a longer step than the exact field
        # the carving is the whole-grid rule, done in the disc's window: the disc's non-obstacle
        # cells that were not valid become valid with clearance 1 cell, nothing else changes
        gy, gx = np.mgrid[0 : occ.shape[0], 0 : occ.shape[1]]
        radius = 0.25 / RES + 1.5
        added = ((gx - ix) ** 2 + (gy - iy) ** 2 <= radius**2) & ~occ & ~base.valid
        np.testing.assert_array_equal(fast.valid, base.valid | added)
        want = np.where(added.ravel(), 1.0, np.asarray(base.clear_cells))
        assert bytes(fast.clear_cells) == want.tobytes()


def test_surely_clear_never_claims_a_sweep_that_fcl_finds_colliding() -> None:
    occ = _occupied(3)
    pm = PlanningMap(occ, np.ones(FRAME.shape, np.float32), RES, (0.0, 0.0))
    evaluation = EvaluationMap.from_planning_map(pm)
    boxes = BoxWorld(FRAME, 2.0, 20.0)
    boxes.update(occ, np.array([4.0, 3.0]))
    rng = np.random.default_rng(4)
    claimed, collide = 0, 0
    for _ in range(300):
        a = rng.uniform([0.2, 0.2], [7.8, 5.8])
        b = np.clip(a + rng.normal(0, 0.6, 2), 0.05, [7.95, 5.95])
        pts = sweep_points(np.array([[*a, 1.0], [*b, 1.0]]), 0.1)
        hit = boxes.chain_collides(pts, 0.1)
        clear = surely_clear(pts[:, :2], 0.1, evaluation.distance_m, FRAME)
        assert not (clear and hit)
        claimed += clear
        collide += hit
    # the bound is useful, not only safe: measured 214 of 300 proven clear, 67 colliding
    assert claimed >= 150 and collide >= 30


def test_plan_spline_matches_scipy_clamped_cubic_spline() -> None:
    rng = np.random.default_rng(5)
    pts, v0 = rng.normal(size=(31, 3)), rng.normal(size=3)
    coef = clamped_cubic_coefficients(pts, 0.1, v0, np.zeros(3))
    ref = CubicSpline(0.1 * np.arange(31), pts, axis=0, bc_type=((1, v0), (1, np.zeros(3))))
    np.testing.assert_allclose(coef, np.moveaxis(ref.c, 0, 1), atol=1e-9)
    traj = PlanTrajectory(2.0, 0.1, pts, v0)
    for t in (2.0, 2.037, 3.5, 4.999):
        sp = traj.setpoint(t)
        np.testing.assert_allclose(sp.pos_w, ref(t - 2.0), atol=1e-12)
        np.testing.assert_allclose(sp.vel_w, ref(t - 2.0, 1), atol=1e-9)
        np.testing.assert_allclose(sp.acc_w, ref(t - 2.0, 2), atol=1e-7)
    np.testing.assert_array_equal(traj.setpoint(9.0).pos_w, pts[-1])  # holds the end


def test_bilinear_lookup_is_exact_on_a_linear_field() -> None:
    gy, gx = np.mgrid[0:60, 0:80]
    field = (0.3 * gx - 0.2 * gy).astype(float)  # per cell; centres at (i + 0.5) * RES
    pts = np.random.default_rng(6).uniform([0.1, 0.1], [7.9, 5.9], (200, 2))
    value, grad = FRAME.bilinear(field, pts)
    expect = 0.3 * (pts[:, 0] / RES - 0.5) - 0.2 * (pts[:, 1] / RES - 0.5)
    np.testing.assert_allclose(value, expect, atol=1e-9)
    np.testing.assert_allclose(grad, np.tile([3.0, -2.0], (200, 1)), atol=1e-9)


def test_map_edge_counts_as_a_certain_obstacle() -> None:
    """The simulator walls the map edge, so the planner keeps its clearance from it too."""
    free = np.zeros(FRAME.shape, bool)
    pm = PlanningMap(free, np.zeros(FRAME.shape, np.float32), RES, (0.0, 0.0))
    ev = EvaluationMap.from_planning_map(pm)
    assert ev.distance_m[0, 40] == pytest.approx(0.5 * RES)  # cell centre to the south edge
    assert ev.distance_m[30, 40] == pytest.approx(30 * RES - 0.5 * RES, abs=1e-6)
    assert ev.obstacle_reliability[0, 40] == 1.0


@pytest.mark.parametrize("threshold", [0.5, 0.3, 1.0])
def test_planning_map_of_bool_layers_equals_the_float_one(threshold: float) -> None:
    """Bool layers (the context-neutral and oracle maps) skip the clip and answer the
    thresholds from the layer as given: the same cells as the float32 map of the same values."""
    occ = _occupied(7)
    known = occ | (np.random.default_rng(7).random(FRAME.shape) < 0.4)
    fast = PlanningMap(occ, known, RES, (0.0, 0.0), "bool")
    plain = PlanningMap(occ.astype(np.float32), known.astype(np.float32), RES, (0.0, 0.0), "f32")
    for m in (fast, plain):
        assert m.occupancy.dtype == m.reliability.dtype == np.float32
    np.testing.assert_array_equal(fast.occupancy, plain.occupancy)
    np.testing.assert_array_equal(fast.reliability, plain.reliability)
    occupied = fast.occupied(threshold)
    np.testing.assert_array_equal(occupied, plain.occupied(threshold))
    assert fast.occupied(threshold) is occupied  # made once per threshold
    with pytest.raises(ValueError, match="read-only"):
        occupied[0, 0] = True  # shared by the replan's readers: nobody may change it
    np.testing.assert_array_equal(fast.certain(occupied), plain.certain(occupied))
    np.testing.assert_array_equal(fast.occupied(0.0), plain.occupied(0.0))  # every cell


def test_planning_map_clips_float_layers_into_a_new_array() -> None:
    occ = np.full(FRAME.shape, 1.5, np.float32)
    rel = np.full(FRAME.shape, -0.5, np.float32)
    m = PlanningMap(occ, rel, RES, (0.0, 0.0), "f32")
    assert m.occupancy.max() == 1.0 and m.reliability.min() == 0.0
    assert occ.max() == 1.5 and rel.min() == -0.5  # the caller's arrays as they were


@pytest.mark.parametrize("inflation", [0.25, 0.45])
def test_certain_inflated_equals_the_grid_a_planner_builds_itself(inflation: float) -> None:
    """The free search's cached grid (walls added scan by scan, the start moving, sometimes into
    inflated space) has the same valid cells and clearance as ``GridPlanner`` makes whole."""
    from cgsim.planning import field_cache
    from cgsim.planning.rrt import GridPlanner

    cache = FieldCache(obstacle_cap_m=1.0)
    rng = np.random.default_rng(3)
    occ = _occupied(11)
    goal = np.array([7.5, 5.5])
    windowed = 0
    updated = field_cache._updated_inflated

    def counting(*args):
        nonlocal windowed
        grid = updated(*args)
        windowed += grid is not None
        return grid

    field_cache._updated_inflated = counting
    try:
        for step in range(14):
            y, x = rng.integers(0, 56), rng.integers(0, 76)
            occ = occ.copy()
            occ[y : y + 3, x : x + 4] = True  # a wall seen
            start = np.array([0.5 + 0.5 * step, 0.5 + 0.3 * step])
            if occ[int(start[1] / RES), int(start[0] / RES)]:
                continue
            for _ in range(2):  # the second: the same cells, kept
                mine = cache.certain_inflated(occ, FRAME, inflation, (start, goal))
                ref = GridPlanner(occ, FRAME, inflation, start, goal)
                np.testing.assert_array_equal(mine.valid, ref.valid)
                np.testing.assert_array_equal(np.asarray(mine.clear_cells), np.asarray(ref._clear))
    finally:
        field_cache._updated_inflated = updated
    assert cache.hits > 0 and cache.misses > 0
    if inflation == 0.25:  # starts in free space: the clearance updated in windows, and equal
        assert windowed > 0
