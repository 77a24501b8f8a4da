"""The courtyard finder: a U-shaped pocket is found with start before the mouth, goal behind it;
an L-shaped corner is not a courtyard."""

from __future__ import annotations

import numpy as np

from cgsim.experiments.courtyards import CourtyardSearch, find_courtyards
from cgsim.world.grid import OccupancyMap

RES = 0.2


def u_map(with_back_arm: bool = True) -> OccupancyMap:
    """30 x 30 m, a U (5 m wide, 6 m deep, walls 1 m) whose mouth faces west."""
    occ = np.zeros((150, 150), dtype=bool)
    occ[50:55, 60:95] = True  # south arm, x 12-19 m
    occ[80:85, 60:95] = True  # north arm
    if with_back_arm:
        occ[50:85, 90:95] = True  # back wall at x = 18-19 m
    return OccupancyMap(occ, RES)


def test_finds_the_u_with_start_at_the_mouth_and_goal_behind():
    search = CourtyardSearch(reach_m=8.0, min_blocked=10, max_crop_m=30.0)
    found = find_courtyards(u_map(), search, limit=3)
    assert len(found) >= 1
    court = found[0]
    ix0, iy0, _, _ = court.crop
    pocket = np.add(court.pocket_xy, (ix0 * RES, iy0 * RES))
    start = np.add(court.start_xy, (ix0 * RES, iy0 * RES))
    goal = np.add(court.goal_xy, (ix0 * RES, iy0 * RES))
    assert 12.0 < pocket[0] < 18.0 and 11.0 < pocket[1] < 16.0  # inside the U
    assert start[0] < 12.0 and goal[0] > 19.0  # west of the mouth / east of the back wall


def test_an_open_channel_is_not_a_courtyard():
    search = CourtyardSearch(reach_m=8.0, min_blocked=10, max_crop_m=30.0)
    assert find_courtyards(u_map(with_back_arm=False), search, limit=3) == []
