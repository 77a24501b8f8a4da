"""The look rule's measured odds (``cgsim.planning.look_odds``): which cells stand in the way,
how they are judged once observed, and the odds they give. Pure numpy, well under a second."""

from __future__ import annotations

import numpy as np
import pytest

from cgsim.planning.look_odds import LookOdds
from cgsim.types import GridFrame

RES = 0.2
FRAME = GridFrame((20, 30), RES, (0.0, 0.0))


def _predicted_wall(col: int) -> np.ndarray:
    wall = np.zeros(FRAME.shape, bool)
    wall[:, col] = True
    return wall


def test_only_predicted_cells_near_the_blocked_point_stand_in_the_way():
    odds = LookOdds(FRAME, prior_m2=0.4, tolerance_m=0.4)
    predicted = _predicted_wall(10) | _predicted_wall(20)
    point = FRAME.cell_to_world(np.array([10, 5]))  # on the first wall, row 5
    odds.stood_in_way(point, 0.45, predicted)
    rows, cols = np.nonzero(odds.pending)
    assert set(cols.tolist()) == {10} and sorted(rows.tolist()) == [3, 4, 5, 6, 7]
    odds.stood_in_way(np.array([-5.0, -5.0]), 0.45, predicted)  # off the map: nothing
    assert odds.pending.sum() == 5


def test_walls_are_judged_once_observed_with_the_tolerance_and_weighed_by_area():
    odds = LookOdds(FRAME, prior_m2=0.4, tolerance_m=0.4)  # 2 cells, prior 10 cells
    assert odds.odds() == 1.0
    odds.pending[:10, 10] = True
    real = _predicted_wall(12)  # the real wall is 2 cells east of the predicted one
    known = np.zeros(FRAME.shape, bool)
    known[:4] = True  # rows 0-3 observed: 4 cells judged, all right
    odds.judge(known, real & known)
    assert odds.right_m2 == pytest.approx(4 * RES**2) and odds.wrong_m2 == 0.0
    assert odds.pending.sum() == 6
    odds.judge(known, real & known)  # the same cells again: not judged twice
    assert odds.right_m2 == pytest.approx(4 * RES**2)
    known[:] = True
    odds.judge(known, _predicted_wall(13))  # 3 cells off: the other 6 wrong
    assert odds.wrong_m2 == pytest.approx(6 * RES**2)
    assert odds.odds() == pytest.approx((4 + 10) / (6 + 10))
    assert not odds.pending.any()
