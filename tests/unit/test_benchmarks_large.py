"""The large-grid benchmark's hall: the world it flies is the one its docstring describes."""

from __future__ import annotations

import numpy as np

from cgsim.benchmarks.large import HALL_CELL_M, hall_world


def test_hall_has_walls_round_it_and_one_across_the_straight_line() -> None:
    world = hall_world(400)
    occ = world.map.occupied
    assert occ.shape == (400, 400) and world.map.resolution_m == HALL_CELL_M
    assert occ[0].all() and occ[-1].all() and occ[:, 0].all() and occ[:, -1].all()
    (x0, y0), (x1, y1) = world.start_xy, world.goal_xy
    assert y0 == y1 and x1 - x0 == 7.0  # 3 m west of the centre to 4 m east
    line = np.linspace(x0, x1, 701)
    ix = np.floor(line / HALL_CELL_M).astype(int)
    iy = int(np.floor(y0 / HALL_CELL_M))
    blocked = occ[iy, ix]
    assert not blocked[0] and not blocked[-1]
    assert 0.25 <= blocked.mean() * 7.0 <= 0.35  # the 30 cm wall, crossed once
    inner = occ[2:-2, 2:-2]
    assert inner.sum() == 80 * 6  # nothing else: 4 m x 30 cm of 5 cm cells
