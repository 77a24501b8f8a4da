"""Flight metrics: SPL, navigation efficiency N_eff and the shortest reference path (pure)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cgsim.planning.sampler import effective_sample_size
from cgsim.run.metrics import map_accuracy, navigation_efficiency, shortest_path_length_m, spl
from cgsim.world.grid import OccupancyMap


def test_spl_is_success_weighted_by_shortest_over_flown_length() -> None:
    assert spl(True, 10.0, 10.0) == 1.0
    assert spl(True, 10.0, 20.0) == pytest.approx(0.5)
    assert spl(True, 10.0, 12.5) == pytest.approx(0.8)
    assert spl(True, 10.0, 9.9) == 1.0  # flown a hair shorter (grid reference): capped at 1
    assert spl(False, 10.0, 10.0) == 0.0  # a failure scores 0 whatever it flew
    assert spl(True, math.inf, 10.0) == 0.0  # unreachable goal: no reference, no credit
    assert spl(True, 0.0, 0.0) == 1.0  # start on the goal: nothing to fly, nothing wasted
    assert spl(True, 0.0, 1.0) == 0.0  # ... but a detour from it scores 0


def test_navigation_efficiency_is_progress_per_explored_area() -> None:
    # N_eff(t) = (d(0) - d(t)) / A(t): 6 m closer after seeing 120 m^2
    assert navigation_efficiency(18.0, 12.0, 120.0) == pytest.approx(0.05)
    assert navigation_efficiency(18.0, 20.0, 100.0) == pytest.approx(-0.02)  # moved away
    assert navigation_efficiency(18.0, 18.0, 0.0) == 0.0  # nothing seen yet: defined as 0
    # same progress, more area seen: less efficient
    assert navigation_efficiency(18.0, 6.0, 300.0) < navigation_efficiency(18.0, 6.0, 200.0)


def test_effective_sample_size_of_the_importance_weights() -> None:
    assert effective_sample_size(np.full(100, 0.01)) == pytest.approx(100.0)
    assert effective_sample_size(np.eye(1, 100, 7)[0]) == pytest.approx(1.0)
    w = np.array([0.5, 0.5, 0.0, 0.0])
    assert effective_sample_size(w) == pytest.approx(2.0)


def _map(occupied: np.ndarray, res: float = 0.1) -> OccupancyMap:
    return OccupancyMap(occupied, res, (0.0, 0.0))


def test_shortest_path_on_an_empty_map_is_the_straight_line() -> None:
    m = _map(np.zeros((100, 100), bool))
    length = shortest_path_length_m(m, np.array([1.05, 1.05]), np.array([8.05, 5.05]))
    # taut path between the two cell centres; an 8-connected path would be ~5 % longer
    assert length == pytest.approx(math.hypot(7.0, 4.0), abs=0.01)


def test_shortest_path_goes_round_a_wall_with_clearance() -> None:
    occ = np.zeros((100, 100), bool)
    occ[:80, 49:51] = True  # a wall at x = 4.9 .. 5.1 m from y = 0 to 8 m
    m = _map(occ)
    start, goal = np.array([1.05, 5.05]), np.array([9.05, 5.05])
    length = shortest_path_length_m(m, start, goal, clearance_m=0.2)
    # continuous optimum: over the wall's top (cell centres at y = 7.95, x = 4.95 and 5.05)
    # 0.2 m clear, i.e. via (4.95, 8.15) and (5.05, 8.15): 2 hypot(3.9, 3.1) + 0.1 = 10.06 m
    best = 2 * math.hypot(3.9, 3.1) + 0.1
    # cell centres must lie strictly beyond the clearance, so the grid path is a bit longer
    assert best - 0.02 <= length <= 1.05 * best  # measured 10.36 m (+3 %)
    blocked = occ.copy()
    blocked[:, 49:51] = True
    assert math.isinf(shortest_path_length_m(_map(blocked), start, goal))


def test_map_accuracy_is_the_share_of_right_cells_unobserved_and_overall() -> None:
    truth = np.array([[1, 0, 0], [1, 1, 0]], bool)
    predicted = np.array([[1, 1, 0], [0, 1, 0]], bool)
    observed = np.array([[1, 1, 0], [0, 0, 0]], bool)
    # unobserved: (0,2) right, (1,0) wrong, (1,1) right, (1,2) right -> 3/4; overall 4/6
    assert map_accuracy(truth, predicted, observed) == (0.75, 4 / 6)
    assert map_accuracy(truth, predicted, np.ones_like(observed)) == (1.0, 4 / 6)
    rng = np.random.default_rng(0)
    for _ in range(50):  # the masked means it replaced, to the last bit
        shape = tuple(int(v) for v in rng.integers(1, 60, 2))
        t, p, o = (rng.random(shape) < rng.random() for _ in range(3))
        correct = t == p
        want = float(correct[~o].mean()) if (~o).any() else 1.0, float(correct.mean())
        assert map_accuracy(t, p, o) == want
