"""The windowed distance update equals scipy's whole transform bit for bit, and the field cache
that uses it gives the fields a fresh cache computes, scan after scan of a growing map."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from cgsim.grid.incremental_edt import distance_with_added, distance_with_added_in_window
from cgsim.planning import field_cache
from cgsim.planning.field_cache import FieldCache, inflated_grid
from cgsim.planning.maps import PlanningMap


def growing_maps(seed: int, shape=(120, 150), steps=25):
    """Obstacle grids that only gain cells: wall stubs and blocks near a wandering point, as
    scans add them, inside a boundary wall (as the planner's padded grid has)."""
    rng = np.random.default_rng(seed)
    occ = np.zeros(shape, bool)
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    y, x = shape[0] // 2, shape[1] // 2
    for _ in range(steps):
        y = int(np.clip(y + rng.integers(-12, 13), 0, shape[0] - 1))
        x = int(np.clip(x + rng.integers(-12, 13), 0, shape[1] - 1))
        for _ in range(rng.integers(0, 4)):
            dy, dx = rng.integers(-20, 21, 2)
            hy, hx = rng.integers(1, 12, 2)
            occ[max(0, y + dy) : y + dy + hy, max(0, x + dx) : x + dx + hx] = True
        yield occ.copy()


def test_update_equals_the_whole_transform() -> None:
    used_window = 0
    for seed in range(4):
        previous = None
        for occ in growing_maps(seed):
            whole = ndimage.distance_transform_edt(~occ) if occ.any() else None
            if previous is not None and whole is not None:
                prev_occ, prev_dist = previous
                updated = distance_with_added(prev_dist, occ & ~prev_occ)
                if updated is not None:
                    used_window += 1
                    assert np.array_equal(updated, whole)  # bit for bit
                    buffer = prev_dist.copy()
                    again = distance_with_added(buffer, occ & ~prev_occ, in_place=True)
                    assert again is buffer and np.array_equal(buffer, whole)
            if whole is not None:
                previous = (occ, whole)
    assert used_window > 60  # most steps were windowed (measured 75 of 96)


def test_cache_fields_equal_fresh_ones_on_a_growing_certain_map(monkeypatch) -> None:
    windowed = []

    def counted(prev, added, in_place=False):
        out = distance_with_added(prev, added, in_place)
        windowed.append(out is not None)
        return out

    def counted_in_window(prev, added, in_place=False):
        out = distance_with_added_in_window(prev, added, in_place)
        windowed.append(out is not None)
        return out

    monkeypatch.setattr(field_cache, "distance_with_added", counted)
    monkeypatch.setattr(field_cache, "distance_with_added_in_window", counted_in_window)
    cache = FieldCache()
    goal = np.array([20.0, 9.0])
    for occ in growing_maps(7, shape=(110, 230), steps=30):
        pm = PlanningMap(occ.astype(np.float32), np.ones(occ.shape, np.float32), 0.1, (0.0, 0.0))
        frame, dist, rel = cache.obstacle_fields(pm, 0.5)
        fresh_frame, fresh_dist, fresh_rel = FieldCache().obstacle_fields(pm, 0.5)
        assert np.array_equal(dist, fresh_dist) and np.array_equal(rel, fresh_rel)
        grid = cache.inflated(occ, dist, frame, 0.25, goal)
        fresh = inflated_grid(occ, fresh_dist, fresh_frame, 0.25, (goal,))
        assert np.array_equal(grid.valid, fresh.valid)
        assert bytes(grid.clear_cells) == bytes(fresh.clear_cells)
    assert sum(windowed) > 20  # both fields (measured 36 of 36 tries)


def test_uncertain_obstacles_still_get_their_nearest_reliability() -> None:
    occ = np.zeros((40, 40), bool)
    occ[10, 5:30] = True
    rel = np.ones(occ.shape, np.float32)
    cache = FieldCache()
    cache.obstacle_fields(PlanningMap(occ.astype(np.float32), rel, 0.1, (0.0, 0.0)), 0.5)
    occ2 = occ.copy()
    occ2[30, 5:30] = True  # a predicted wall: reliability 0.2
    rel2 = rel.copy()
    rel2[30, 5:30] = 0.2
    pm = PlanningMap(occ2.astype(np.float32), rel2, 0.1, (0.0, 0.0))
    _, dist, got = cache.obstacle_fields(pm, 0.5)
    _, fresh_dist, want = FieldCache().obstacle_fields(pm, 0.5)
    assert np.array_equal(dist, fresh_dist) and np.array_equal(got, want)
    assert got[28, 15] == np.float32(0.2) and got[12, 15] == 1.0


def test_a_capped_field_is_the_capped_whole_field_and_its_windows_stay_small(monkeypatch) -> None:
    """With ``obstacle_cap_m`` the cache's obstacle distance is min(exact, cap) scan after scan
    (certain and uncertain obstacles alike), and in an open hall its windows stay small where
    the exact ones span most of the grid."""
    from cgsim.grid import incremental_edt

    windows: dict[str, list[float]] = {"capped": [], "exact": []}
    real_window = incremental_edt._window

    def recorded(box, margin, h, w):
        rows, cols = real_window(box, margin, h, w)
        last[0] = (rows.stop - rows.start) * (cols.stop - cols.start) / (h * w)
        return rows, cols

    last = [0.0]  # share of the grid of the window an update settled on (its last)

    monkeypatch.setattr(incremental_edt, "_window", recorded)
    cap_m = 0.6
    hall = np.zeros((400, 420), bool)
    hall[[0, -1], :] = hall[:, [0, -1]] = True
    hall[200:204, 180:240] = True  # one wall in a hall: most cells far from any obstacle
    steps = [hall.copy()]
    for k in range(12):  # a scan's worth of wall near the last, again and again
        hall[210 + 3 * k : 213 + 3 * k, 190 + 2 * k : 200 + 2 * k] = True
        steps.append(hall.copy())
    for maps in (list(growing_maps(11, shape=(300, 320), steps=20)), steps):
        capped, exact = FieldCache(obstacle_cap_m=cap_m), FieldCache()
        for occ in maps:
            pm = PlanningMap(occ.astype(np.float32), np.ones(occ.shape, np.float32), 0.1, (0, 0))
            last[0] = 0.0
            _, dist, _ = capped.obstacle_fields(pm, 0.5)
            windows["capped"].append(last[0])
            last[0] = 0.0
            _, want, _ = exact.obstacle_fields(pm, 0.5)
            windows["exact"].append(last[0])
            assert dist.max() >= cap_m  # capped above the cap, never below it
            assert np.array_equal(dist, np.minimum(want, dist.max()))
    # the hall's windows (the last 12 of each): a few percent of the grid against most of it
    assert max(windows["capped"][-12:]) < 0.05 and min(windows["exact"][-12:]) > 0.2
    # uncertain obstacles (whole transforms with the nearest one): capped the same way
    rel = np.ones(hall.shape, np.float32)
    rel[hall] = 0.3
    pm = PlanningMap(hall.astype(np.float32), rel, 0.1, (0.0, 0.0))
    _, dist, got = FieldCache(obstacle_cap_m=cap_m).obstacle_fields(pm, 0.5)
    _, want, want_rel = FieldCache().obstacle_fields(pm, 0.5)
    assert np.array_equal(dist, np.minimum(want, dist.max())) and dist.max() >= cap_m
    assert np.array_equal(got, want_rel)


@pytest.mark.slow  # two closed-loop flights
def test_capping_the_obstacle_field_leaves_a_flight_unchanged(monkeypatch) -> None:
    """The planner's readers of the obstacle distance all saturate below its horizon: the same
    seeded flight, capped (as shipped) and exact, is the same flight."""
    from cgsim.run.flight import FlightRequest, fly

    def summary() -> dict:
        result, _ = fly(FlightRequest(world="dead_end", planner="cn", seed=2, log_path=""))
        return {
            k: v
            for k, v in result.summary().items()
            if k not in ("wall_time_s", "real_time_factor")
        }

    capped = summary()
    real_init = FieldCache.__init__
    monkeypatch.setattr(
        FieldCache, "__init__", lambda self, obstacle_cap_m=None: real_init(self, None)
    )
    assert summary() == capped


def test_the_clearance_field_is_capped_and_its_update_stays_capped() -> None:
    """The inflated grid's clearance is min(exact, CLEARANCE_CAP_CELLS), fresh or updated."""
    cap = field_cache.CLEARANCE_CAP_CELLS
    n = int(3 * cap)
    occ = np.zeros((n, n), bool)
    occ[10, 10:15] = True  # the hall's middle is farther than the cap from anything
    frame_cells = (n, n)
    from cgsim.grid.fields import walled_edge_distance_m
    from cgsim.types import GridFrame

    frame = GridFrame(frame_cells, 0.1, (0.0, 0.0))
    dist, _ = walled_edge_distance_m(occ, 0.1)
    grid = inflated_grid(occ, dist, frame, 0.25)
    clear = np.frombuffer(grid.clear_cells, dtype=np.float64).reshape(occ.shape)
    exact = ndimage.distance_transform_edt(grid.valid)
    assert exact.max() > cap and np.array_equal(clear, np.minimum(exact, cap))
    cache = FieldCache()
    goal = np.array([1.0, 1.0])
    cache.inflated(occ, dist, frame, 0.25, goal)
    occ2 = occ.copy()
    occ2[n // 3, n // 3 : n // 3 + 5] = True
    dist2, _ = walled_edge_distance_m(occ2, 0.1)
    updated = cache.inflated(occ2, dist2, frame, 0.25, goal)
    fresh = inflated_grid(occ2, dist2, frame, 0.25, (goal,))
    assert bytes(updated.clear_cells) == bytes(fresh.clear_cells)


def test_metres_redone_in_the_window_equal_the_whole_conversion() -> None:
    """``edge_distance_m_updated``: the padded window (edges included) mapped onto the unpadded
    grid, the same float32 values as converting the whole grid."""
    from cgsim.grid.fields import edge_distance_m, edge_distance_m_updated

    rng = np.random.default_rng(4)
    old = rng.uniform(0, 50, (42, 57))
    previous_m = edge_distance_m(old, 0.05)
    for rows, cols in [
        (slice(0, 42), slice(0, 57)),
        (slice(0, 5), slice(50, 57)),
        (slice(10, 20), slice(0, 1)),
        (slice(41, 42), slice(3, 9)),
        (slice(7, 7), slice(2, 30)),
    ]:
        new = old.copy()
        new[rows, cols] = rng.uniform(0, 50, new[rows, cols].shape)
        got = edge_distance_m_updated(previous_m, new, 0.05, (rows, cols))
        assert got.dtype == np.float32 and np.array_equal(got, edge_distance_m(new, 0.05))
