"""GridFrame: cell <-> world conversions, containment and extent of a map grid's frame."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cgsim.types import GridFrame

FRAME = GridFrame(shape=(4, 6), resolution_m=0.5, origin_xy=(-1.0, 2.0))  # 3 m wide, 2 m tall


def test_extent_and_bounds():
    assert FRAME.width_m == 3.0 and FRAME.height_m == 2.0
    assert FRAME.bounds_m == (-1.0, 2.0, 2.0, 4.0)


def test_world_to_cell_floors_from_the_south_west_corner():
    xy = np.array([[-1.0, 2.0], [-0.51, 2.49], [-0.5, 2.5], [1.99, 3.99], [-1.01, 1.99]])
    cells = FRAME.world_to_cell(xy)
    assert cells.dtype == np.int64
    assert cells.tolist() == [[0, 0], [0, 0], [1, 1], [5, 3], [-1, -1]]


def test_points_absurdly_far_off_the_grid_stay_off_it_without_overflow():
    far = np.array([[9.3e18, 2.5], [-1e300, 3.0], [0.0, 1e19]])
    with np.errstate(all="raise"):  # an overflowing int64 cast would raise here
        cells = FRAME.world_to_cell(far)
        assert not FRAME.contains_world(far).any()
    assert not FRAME.contains_cell(cells).any()
    assert cells[0, 0] > 0 and cells[1, 0] < 0 and cells[2, 1] > 0


def test_cell_to_world_gives_cell_centres():
    assert FRAME.cell_to_world(np.array([0, 0])).tolist() == [-0.75, 2.25]
    assert FRAME.cell_to_world(np.array([[5, 3]])).tolist() == [[1.75, 3.75]]


def test_contains_cell_and_world():
    cells = np.array([[0, 0], [5, 3], [6, 0], [0, 4], [-1, 2]])
    assert FRAME.contains_cell(cells).tolist() == [True, True, False, False, False]
    xy = np.array([[-1.0, 2.0], [1.999, 3.999], [2.0, 3.0], [0.0, 4.0], [-1.001, 3.0]])
    assert FRAME.contains_world(xy).tolist() == [True, True, False, False, False]


def test_frame_is_frozen_and_compares_by_value():
    assert FRAME == GridFrame((4, 6), 0.5, (-1.0, 2.0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        FRAME.resolution_m = 1.0  # type: ignore[misc]


frames = st.builds(
    GridFrame,
    shape=st.tuples(st.integers(1, 300), st.integers(1, 300)),
    resolution_m=st.sampled_from([0.05, 0.1, 0.2, 0.25, 0.5, 1.0]),
    origin_xy=st.tuples(st.floats(-500, 500), st.floats(-500, 500)),
)


@settings(max_examples=200, deadline=None)
@given(frame=frames, data=st.data())
def test_cell_world_round_trip(frame: GridFrame, data: st.DataObject):
    """A cell's centre maps back to the cell; a point lies within half a cell of its cell's
    centre; both agree with containment."""
    h, w = frame.shape
    ix = data.draw(st.integers(-5, w + 5))
    iy = data.draw(st.integers(-5, h + 5))
    cell = np.array([ix, iy])
    centre = frame.cell_to_world(cell)
    assert frame.world_to_cell(centre).tolist() == [ix, iy]
    assert bool(frame.contains_cell(cell)) == (0 <= ix < w and 0 <= iy < h)
    assert bool(frame.contains_world(centre)) == bool(frame.contains_cell(cell))

    x0, y0, x1, y1 = frame.bounds_m
    u = data.draw(st.floats(0.0, 1.0))
    v = data.draw(st.floats(0.0, 1.0))
    xy = np.array([x0 + u * (x1 - x0), y0 + v * (y1 - y0)])
    back = frame.cell_to_world(frame.world_to_cell(xy))
    assert np.all(np.abs(back - xy) <= 0.5 * frame.resolution_m + 1e-9)
