"""Extrusion: boxes tile the occupied cells exactly, beat the greedy baseline, and compile."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from cgsim.paths import shared_maps_dir
from cgsim.world.extrude import (
    BOUNDARY_WALL_NAMES,
    FLOOR_GEOM_NAME,
    GOAL_MARKER_NAME,
    MARKER_GEOM_GROUP,
    OBSTACLE_GEOM_GROUP,
    extrude_boxes,
    world_geoms_xml,
)
from cgsim.world.formats import load_map
from cgsim.world.generators import GENERATOR_KINDS, generate
from cgsim.world.grid import OccupancyMap
from cgsim.world.ops import crop
from cgsim.world.presets import load_world
from cgsim.world.rectangles import greedy_row_merge, min_rectangle_partition

BERLIN = shared_maps_dir() / "movingai" / "Berlin_0_1024.map"
needs_berlin = pytest.mark.skipif(not BERLIN.is_file(), reason=f"shared map {BERLIN} not present")


def coverage(shape: tuple[int, int], cells: np.ndarray) -> np.ndarray:
    """How many rectangles cover each cell."""
    count = np.zeros(shape, dtype=np.int64)
    for x0, y0, x1, y1 in cells.tolist():
        assert x0 < x1 and y0 < y1
        count[y0:y1, x0:x1] += 1
    return count


def assert_exact(occ: np.ndarray, cells: np.ndarray) -> None:
    count = coverage(occ.shape, cells)
    assert count.max(initial=0) <= 1, "boxes overlap"
    assert np.array_equal(count == 1, occ), "union of boxes != occupied cells"


@settings(max_examples=300, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 14), st.integers(1, 14))))
def test_partition_is_exact_and_never_worse_than_greedy(occ: np.ndarray) -> None:
    cells = min_rectangle_partition(occ)
    assert_exact(occ, cells)
    assert len(cells) <= len(greedy_row_merge(occ))
    assert len(cells) <= len(min_rectangle_partition(occ.T))  # same optimum transposed


def test_partition_is_minimal_on_known_shapes() -> None:
    plus = np.zeros((3, 3), dtype=bool)
    plus[1, :] = plus[:, 1] = True
    assert len(min_rectangle_partition(plus)) == 3
    ring = np.ones((5, 5), dtype=bool)
    ring[1:4, 1:4] = False
    assert len(min_rectangle_partition(ring)) == 4
    # a 3-step staircase of 7 cells: no two rectangles cover it, three do
    stair = np.array([[1, 1, 0], [1, 1, 1], [0, 1, 1]], dtype=bool)
    assert len(min_rectangle_partition(stair)) == 3
    assert len(min_rectangle_partition(np.zeros((4, 4), dtype=bool))) == 0


@pytest.mark.parametrize("kind", GENERATOR_KINDS)
def test_generated_maps_extrude_exactly(kind: str) -> None:
    for seed in range(3):
        m = generate(kind, seed)
        boxes = extrude_boxes(m, 2.0)
        assert_exact(m.occupied, boxes.cells)


@needs_berlin
def test_berlin_crops_exact_and_few_boxes() -> None:
    berlin = load_map(BERLIN, 0.1)
    for ix, iy in ((640, 0), (0, 0), (0, 128), (384, 640)):
        m = crop(berlin, ix, iy, 256, 256)
        n_occ = int(m.occupied.sum())
        boxes = extrude_boxes(m, 2.0)
        assert_exact(m.occupied, boxes.cells)
        greedy = greedy_row_merge(m.occupied)
        assert len(boxes) <= len(greedy)  # measured 0.95-0.99 x greedy
        assert len(boxes) <= n_occ / 30  # measured n_occ / 43 .. n_occ / 61


def test_box_geometry_matches_cells() -> None:
    occ = np.zeros((4, 6), dtype=bool)
    occ[1:3, 2:5] = True  # one 3 x 2 block
    m = OccupancyMap(occ, 0.5, origin_xy=(10.0, -2.0))
    boxes = extrude_boxes(m, 3.0)
    assert boxes.cells.tolist() == [[2, 1, 5, 3]]
    np.testing.assert_allclose(boxes.center_w[0], [10.0 + 1.75, -2.0 + 1.0, 1.5])
    np.testing.assert_allclose(boxes.half_size[0], [0.75, 0.5, 1.5])


def _compile(xml_fragment: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(
        f"<mujoco><worldbody>{xml_fragment}</worldbody></mujoco>"
    )
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _ray(model: mujoco.MjModel, data: mujoco.MjData, pnt, vec) -> tuple[float, str | None]:
    groups = np.zeros(6, dtype=np.uint8)
    groups[OBSTACLE_GEOM_GROUP] = 1
    gid = np.array([-1], dtype=np.int32)
    dist = mujoco.mj_ray(
        model, data, np.asarray(pnt, float), np.asarray(vec, float), groups, 1, -1, gid
    )
    return dist, mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(gid[0]))


def test_world_xml_compiles_with_groups_and_walls() -> None:
    world = load_world("dead_end")
    boxes = extrude_boxes(world.map, world.obstacle_height_m)
    model, data = _compile(world_geoms_xml(world, boxes))
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(model.ngeom)]
    assert model.ngeom == 1 + len(boxes) + 4 + 2
    assert names[0] == FLOOR_GEOM_NAME and model.geom_group[0] == 0
    for i, name in enumerate(names):
        if name.startswith("obstacle_") or name in BOUNDARY_WALL_NAMES:
            assert model.geom_group[i] == OBSTACLE_GEOM_GROUP
            assert model.geom_contype[i] == 1 and model.geom_conaffinity[i] == 1
        if name.endswith("_marker"):
            assert model.geom_group[i] == MARKER_GEOM_GROUP
            assert model.geom_contype[i] == 0 and model.geom_conaffinity[i] == 0
    gx, gy = world.goal_xy
    mid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, GOAL_MARKER_NAME)
    np.testing.assert_allclose(data.geom_xpos[mid][:2], [gx, gy])
    sx, sy = world.start_xy
    z = world.altitude_m
    dist, name = _ray(model, data, [sx, sy, z], [-1, 0, 0])
    assert name == "boundary_west" and dist == pytest.approx(sx, abs=1e-6)
    x0, y0, x1, y1 = world.map.bounds_m
    dist, name = _ray(model, data, [sx, sy, z], [0, 1, 0])
    assert name is not None
    # the 3D ray agrees with the map: first occupied cell along the beam or the map edge
    ys = np.arange(sy, y1, 0.01)
    blocked = world.map.is_occupied_world(np.stack([np.full_like(ys, sx), ys], axis=1))
    expect = (ys[np.argmax(blocked)] if blocked.any() else y1) - sy
    assert dist == pytest.approx(expect, abs=0.011)
    dist, name = _ray(model, data, [sx, sy, z], [1, 0, 0])
    assert name.startswith("obstacle_")  # the U's back wall
    assert 10.0 < dist < 14.0  # measured 12.6 m
