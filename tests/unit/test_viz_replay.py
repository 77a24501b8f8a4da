"""Pure parts of the viewers: the plots' time cursor, the drone model and beacon, the walls."""

from __future__ import annotations

import numpy as np
import pytest

from cgsim.record import scene_entities as E
from cgsim.viz import scene as S
from cgsim.viz.primitives import Frame, Lines, Mesh, Sphere
from cgsim.viz.replay import cursor_plot_data
from cgsim.world.grid import OccupancyMap


def test_cursor_is_a_vertical_line_at_the_time_and_the_series_is_unchanged():
    t = np.linspace(0.0, 4.0, 41)
    v = np.sin(t)
    v[5] = np.nan  # a missing value is drawn as 0, as before
    x, cursor, series = cursor_plot_data(t, v, 1.23)
    assert len(x) == len(t) + 4 and np.all(np.diff(x) >= 0)
    vertical = np.flatnonzero(cursor != series)
    assert np.all(x[vertical] == 1.23) and len(vertical) == 2
    clean = np.nan_to_num(v)
    assert sorted(cursor[vertical]) == [clean.min(), clean.max()]
    # the series at the cursor is interpolated, so its line is the same as without the cursor
    keep = np.ones(len(x), bool)
    keep[vertical.min() - 1 : vertical.max() + 2] = False
    np.testing.assert_array_equal(series[keep], clean)
    assert series[vertical[0]] == pytest.approx(np.interp(1.23, t, clean))
    assert np.isfinite(cursor).all() and np.isfinite(series).all()  # uPlot breaks on NaN
    # past the ends the cursor stays on the plot
    x, cursor, series = cursor_plot_data(t, v, 99.0)
    assert x[np.flatnonzero(cursor != series)][0] == 4.0


def test_drone_model_is_large_and_its_beacon_rises_above_the_walls():
    prims = {
        p.name: p
        for p in S.drone_primitives(
            np.array([2.0, 3.0, 1.0]), np.array([1.0, 0, 0, 0]), S.beacon_top_m(2.0)
        )
    }
    assert isinstance(prims["/drone"], Frame)
    parts = [prims[f"/drone/{n}"] for n in ("frame", "front", "rear")]
    assert all(isinstance(p, Mesh) for p in parts)
    verts = np.concatenate([p.vertices for p in parts])
    span = verts[:, :2].max(axis=0) - verts[:, :2].min(axis=0)
    assert np.all(span > 0.4)  # 5x the Crazyflie's ~0.1 m: seen from metres away
    assert (
        prims["/drone/front"].vertices[:, 0].min() > 0 > prims["/drone/rear"].vertices[:, 0].max()
    )
    beacon, pole, top = prims["/beacon"], prims["/beacon/pole"], prims["/beacon/top"]
    assert isinstance(pole, Lines) and isinstance(top, Sphere)
    np.testing.assert_allclose(beacon.position, [2.0, 3.0, 1.0])
    assert beacon.position[2] + top.center[2] == pytest.approx(2.0 + S.BEACON_ABOVE_M)
    assert tuple(top.color) == S.BEACON_RGB
    assert "/beacon" not in {
        p.name for p in S.drone_primitives(np.zeros(3), np.array([1.0, 0, 0, 0]))
    }


def test_walls_enclose_the_map_like_the_simulators():
    m = OccupancyMap(np.zeros((10, 20), bool), 0.5, (1.0, -2.0), "empty")
    walls = E.boundary_wall_boxes(m, 2.0)
    lo = (walls.center - walls.size / 2).min(axis=0)
    hi = (walls.center + walls.size / 2).max(axis=0)
    np.testing.assert_allclose(lo, [1.0 - 0.1, -2.0 - 0.1, 0.0])  # 0.1 m thick, outside
    np.testing.assert_allclose(hi, [11.0 + 0.1, 3.0 + 0.1, 2.0])
    prims = {p.name: p for p in S.world_primitives(m, 2.0)}
    mesh = prims["/world/walls"]
    assert isinstance(mesh, Mesh) and mesh.opacity < 1 and len(mesh.faces) == 4 * 12
    np.testing.assert_allclose(mesh.vertices.min(axis=0), lo, atol=1e-6)
