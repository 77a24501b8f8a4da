"""Which predicted obstacles the cg planner may cross: the cheapest path with a cost per metre
through predicted obstacles decides, observed obstacles are never crossed.

Hand-built 0.2 m grids (rows = y): a start and goal on one row and a predicted wall between them,
with a gap whose detour costs a known number of metres. Pure numpy / scipy, well under a second.
"""

from __future__ import annotations

import numpy as np

from cgsim.planning.grid_search import cell_path
from cgsim.planning.predicted_crossing import crossed_predictions

RES = 0.2
SHAPE = (40, 60)
START, GOAL = (5, 2), (5, 57)


def _wall(rows: slice, cols: slice) -> np.ndarray:
    m = np.zeros(SHAPE, bool)
    m[rows, cols] = True
    return m


def _crossed(observed, predicted, cost):
    return crossed_predictions(observed, predicted, RES, 0.25, START, GOAL, cost)


def test_a_thin_predicted_wall_is_crossed_when_going_round_costs_more():
    # one cell thick across rows 0-29: the way round goes up 25 rows and back (~10 m more)
    predicted = _wall(slice(0, 30), slice(30, 31))
    freed = _crossed(np.zeros(SHAPE, bool), predicted, cost=5.0)
    np.testing.assert_array_equal(freed, predicted)  # the whole component
    # crossing ~0.6 m (the wall and the inflation either side) x 50 = 30 m > the detour: kept
    assert not _crossed(np.zeros(SHAPE, bool), predicted, cost=50.0).any()


def test_only_the_crossed_component_is_freed():
    predicted = _wall(slice(0, 30), slice(30, 31)) | _wall(slice(20, 25), slice(5, 15))
    freed = _crossed(np.zeros(SHAPE, bool), predicted, cost=5.0)
    assert freed[:, 30].sum() == 30 and not freed[:, 5:15].any()


def test_a_predicted_wall_with_a_short_way_round_is_kept():
    # the gap starts 3 rows above the start: going round costs ~1 m, crossing 0.6 m x 5 = 3 m
    predicted = _wall(slice(0, 8), slice(30, 31))
    assert not _crossed(np.zeros(SHAPE, bool), predicted, cost=5.0).any()


def test_observed_walls_are_never_crossed():
    observed = _wall(slice(0, 40), slice(30, 31))  # cuts the map: no path at all
    assert not _crossed(observed, np.zeros(SHAPE, bool), cost=1.0).any()
    # an observed wall with a gap behind a predicted wall: the predicted one is what gets crossed
    observed = _wall(slice(0, 30), slice(20, 21))
    predicted = _wall(slice(30, 40), slice(20, 21))
    np.testing.assert_array_equal(_crossed(observed, predicted, cost=1.0), predicted)


def test_cell_cost_makes_the_grid_search_avoid_expensive_cells():
    free = np.ones((5, 9), bool)
    cost = np.ones((5, 9))
    cost[1:4, 4] = 100.0  # a costly band across the middle rows; row 0 and row 4 stay cheap
    straight = cell_path(free, (2, 0), (2, 8))
    around = cell_path(free, (2, 0), (2, 8), cell_cost=cost)
    assert straight is not None and around is not None
    assert (straight[:, 1] == 4).sum() == 1 and straight[straight[:, 1] == 4][0, 0] == 2
    crossing_row = around[around[:, 1] == 4][0, 0]
    assert crossing_row in (0, 4)
