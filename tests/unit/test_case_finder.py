"""Fair start/goal pairs: clearance, detour, determinism (cgsim.experiments.case_finder)."""

from __future__ import annotations

import numpy as np

from cgsim.experiments.case_finder import (
    EIGHT_CONNECTED_EXCESS,
    case_path_m,
    clearance_field_m,
    find_cases,
)


def _wall_map() -> np.ndarray:
    occ = np.zeros((100, 100), bool)  # 10 m square at 0.1 m/cell
    occ[0:70, 48:52] = True  # a wall from the south edge: east-west trips go round it
    return occ


def test_cases_keep_clearance_and_detour():
    occ = _wall_map()
    cases = find_cases(occ, 0.1, 8, np.random.default_rng(0))
    assert len(cases) == 8
    clear = clearance_field_m(occ, 0.1)
    for c in cases:
        for x, y in (c.start_xy, c.goal_xy):
            assert clear[int(np.floor(y / 0.1)), int(np.floor(x / 0.1))] >= 0.3
        assert c.straight_m >= 3.0
        assert c.path_m / EIGHT_CONNECTED_EXCESS >= 1.25 * c.straight_m
        assert abs(case_path_m(occ, 0.1, c.start_xy, c.goal_xy) - c.path_m) < 0.02


def test_same_seed_same_cases():
    occ = _wall_map()
    a = find_cases(occ, 0.1, 3, np.random.default_rng(5))
    b = find_cases(occ, 0.1, 3, np.random.default_rng(5))
    assert a == b


def test_open_map_has_no_detour_case():
    assert find_cases(np.zeros((60, 60), bool), 0.1, 3, np.random.default_rng(0)) == []


def test_full_map_has_no_case():
    assert find_cases(np.ones((30, 30), bool), 0.1, 1, np.random.default_rng(0)) == []


def test_case_path_blocked_end_is_inf():
    occ = _wall_map()
    assert case_path_m(occ, 0.1, (5.0, 3.0), (2.0, 3.0)) == float("inf")  # start in the wall
    assert case_path_m(occ, 0.1, (0.05, 5.0), (2.0, 3.0)) == float("inf")  # start at the edge
