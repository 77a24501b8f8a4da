"""Reward semantics (certain vs unreliable obstacles, the unreached link) and the fcl check."""

import numpy as np
import pytest

from cgsim.planning.collision import BoxWorld
from cgsim.planning.config import RewardConfig
from cgsim.planning.maps import PlanningMap
from cgsim.planning.reward import EvaluationMap, trajectory_returns
from cgsim.types import GridFrame

RES = 0.1
H = 20


def _map(reliability: float) -> PlanningMap:
    occ = np.zeros((40, 80), bool)
    occ[:, 40:43] = True  # a wall at x = 4.0 .. 4.3 m across the whole map
    rel = np.ones(occ.shape, np.float32)
    rel[occ] = reliability
    return PlanningMap(occ, rel, RES, (0.0, 0.0), "test")


def _straight(y: float, speed: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    acts = np.tile([speed, 0.0], (1, H, 1))
    pos = np.array([3.0, y]) + np.cumsum(acts, axis=1) * 0.1  # crosses x = 4.0 at step 10
    return pos, acts


def _returns(pm: PlanningMap, linked=None) -> float:
    pos, acts = _straight(2.0)
    cfg = RewardConfig()
    linked = np.zeros(H, bool) if linked is None else linked
    j = trajectory_returns(
        pos,
        acts,
        pos[0],
        np.array([3.0, 2.0]),
        np.array([1.0, 0.0]),
        np.array([7.0, 2.0]),
        linked,
        EvaluationMap.from_planning_map(pm),
        cfg,
        drone_radius_m=0.1,
        speed_max_m_s=1.0,
        dt_s=0.1,
    )
    return float(j[0])


def test_certain_obstacle_collides_unreliable_one_earns_the_minimal_reward():
    cfg = RewardConfig()
    certain = _returns(_map(1.0))
    unreliable = _returns(_map(0.0))
    # certain: dead from the first step within the radius (step ~9) to the end
    assert certain < 10 * cfg.collision  # measured -2.3e3
    # unreliable: only the steps inside the wall get the minimal reward, and flying on pays
    assert unreliable > 5 * cfg.minimal  # measured +100
    assert unreliable > certain + 1000


def test_linked_steps_get_the_minimal_reward():
    free = PlanningMap(np.zeros((40, 80), bool), np.ones((40, 80)), RES, (0.0, 0.0))
    linked = np.zeros(H, bool)
    linked[10:] = True
    got = _returns(free, linked)
    assert got == pytest.approx(
        _returns(free) - sum_progress_after(10) + 10 * RewardConfig().minimal
    )
    assert got < _returns(free)


def sum_progress_after(k: int) -> float:
    # flying straight at full speed towards the goal: progress 1 per step until the goal at 4 m
    cfg = RewardConfig()
    return cfg.progress * (H - k)


def test_fcl_boxes_catch_a_path_through_a_wall_and_pass_one_beside_it():
    occ = np.zeros((40, 80), bool)
    occ[10:30, 40:43] = True
    boxes = BoxWorld(GridFrame(occ.shape, RES, (0.0, 0.0)), obstacle_height_m=2.0, window_m=5.0)
    boxes.update(occ, np.array([3.5, 2.0]))
    assert boxes.n_boxes == 20  # one row run per row of the wall
    through = np.array([[3.0, 2.0, 1.0], [5.0, 2.0, 1.0]])
    beside = np.array([[3.0, 0.85, 1.0], [5.0, 0.85, 1.0]])  # 0.15 m south of the wall's face
    grazing = np.array([[3.0, 0.95, 1.0], [5.0, 0.95, 1.0]])  # 0.05 m: inside the 0.1 m radius
    above = np.array([[3.0, 2.0, 2.2], [5.0, 2.0, 2.2]])  # over the 2 m extrusion
    assert boxes.path_collides(through, 0.1)
    assert not boxes.path_collides(beside, 0.1)
    assert boxes.path_collides(grazing, 0.1)
    assert not boxes.path_collides(above, 0.1)
