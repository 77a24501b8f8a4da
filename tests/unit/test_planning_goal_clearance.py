"""Goals near walls and narrow passages: the clearance terms make them less attractive, never
unreachable; and the paper's fallback when predicted walls close every way."""

from __future__ import annotations

import dataclasses

import numpy as np

from cgsim.planning.bspline import GoalClearance, smooth_path, time_parametrise
from cgsim.planning.config import BsplineConfig, RewardConfig, load_planner_config
from cgsim.planning.itbr import ItbrGuidance
from cgsim.planning.maps import PlanningMap
from cgsim.planning.reward import EvaluationMap, trajectory_returns
from cgsim.types import DroneState
from cgsim.world.grid import OccupancyMap
from cgsim.world.spec import World

RES = 0.1


def _wall_west_of_goal() -> PlanningMap:
    occ = np.zeros((60, 100), bool)
    occ[:, 60:62] = True  # wall face at x = 6.2 m; the goal (6.5, 3) is 0.3 m east of it
    return PlanningMap(occ, np.ones(occ.shape, np.float32), RES, (0.0, 0.0), "test")


def _hover_returns(points: np.ndarray, goal: np.ndarray, pm: PlanningMap) -> np.ndarray:
    """J of trajectories resting at each point (zero actions): only the clearance term and the
    deviation from a mean at the goal differ."""
    n, h = len(points), 10
    pos = np.repeat(points[:, None, :], h, axis=1)
    return trajectory_returns(
        pos,
        np.zeros((n, h, 2)),
        np.repeat(goal[None], h, axis=0),
        points[0],
        np.zeros(2),
        goal,
        np.zeros(h, bool),
        EvaluationMap.from_planning_map(pm),
        RewardConfig(),
        drone_radius_m=0.1,
        speed_max_m_s=1.0,
        dt_s=0.1,
    )


def test_resting_at_a_goal_near_a_wall_costs_no_clearance_penalty():
    """The safe distance (0.45 m) is capped at the goal's own clearance: resting on the goal beats
    resting 0.2 m short of it, away from the wall (before the cap it did not: the drone hovered
    0.21-0.29 m from such goals, outside the 0.2 m tolerance)."""
    pm, goal = _wall_west_of_goal(), np.array([6.5, 3.0])
    j = _hover_returns(np.array([[6.5, 3.0], [6.7, 3.0]]), goal, pm)
    assert j[0] > j[1]
    assert j[0] == 0.0  # nothing to pay at the goal itself


def test_goal_clearance_cap_grows_with_the_distance_from_the_goal():
    pm, goal = _wall_west_of_goal(), np.array([6.5, 3.0])
    ev = EvaluationMap.from_planning_map(pm)
    cap = GoalClearance.at(goal, ev.distance_m, ev.frame)
    assert 0.3 - 1e-6 <= cap.clearance_m <= 0.35 + 1e-6  # the goal cell's centre (6.55 m)
    far = cap.cap(0.45, np.array([6.5, 9.0]), np.array([3.0, 3.0]))
    np.testing.assert_allclose(far, [cap.clearance_m, 0.45])


def test_short_final_approach_is_a_straight_span_without_a_hook():
    """A 0.28 m direct path to a goal near a wall: the spline stays on the segment, so the timed
    mean path moves off at once (a hook at the start pinned the drone 0.28 m from the goal for
    10 s before)."""
    pm = _wall_west_of_goal()
    ev = EvaluationMap.from_planning_map(pm)
    path = np.array([[6.7763, 3.0127], [6.5, 3.0]])
    smooth = smooth_path(path, 2, ev.distance_m, ev.frame, BsplineConfig())
    d = smooth.curve_xy - path[0]
    u = (path[1] - path[0]) / np.linalg.norm(path[1] - path[0])
    np.testing.assert_allclose(d[:, 0] * u[1] - d[:, 1] * u[0], 0.0, atol=1e-9)  # on the line
    assert np.all(np.diff(d @ u) > 0)  # and always forward
    pos, s = time_parametrise(smooth.curve_xy, 0.1, 30, 1.0, 1.0, 0.062)
    assert s[0] > 0.01  # 0.062 m/s accelerating at 1 m/s^2 for 0.1 s: 0.0112 m


def _state(xy) -> DroneState:
    return DroneState(
        np.array([xy[0], xy[1], 1.0]), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3)
    )


class _PredictedWallProvider:
    """A planning map whose only obstacle is a predicted wall (reliability 0.3) that closes the
    whole map between start and goal; optionally a certain block on the straight line too."""

    name = "predicted_wall"

    def __init__(self, certain_block: bool = False):
        self.certain_block = certain_block

    def reset(self, world: World) -> None:
        self._shape = world.map.shape

    def planning_map(self, observation, world: World) -> PlanningMap:
        occ = np.zeros(self._shape, np.float32)
        occ[:, 48:52] = 1.0
        rel = np.ones(self._shape, np.float32)
        rel[:, 48:52] = 0.3
        if self.certain_block:
            occ[15:35, 30:34] = 1.0  # x 3.0-3.4 m, y 1.5-3.5 m
            rel[15:35, 30:34] = 1.0
        return PlanningMap(occ, rel, RES, (0.0, 0.0), self.name)


def test_no_path_on_the_belief_plans_with_predicted_cells_free():
    """The paper's fallback: when predicted walls leave no way, plan as if they were free (the
    reward gives those steps the minimal reward), not a straight link from the tree's end."""
    world = World("open", OccupancyMap(np.zeros((60, 100), bool), RES), (2.0, 3.0), (8.0, 1.0))
    guidance = ItbrGuidance(load_planner_config("cn"), provider=_PredictedWallProvider())
    guidance.reset(world, np.random.default_rng(0))
    guidance.update(0.0, _state(world.start_xy), None)
    plan = guidance.last_plan
    assert plan.rrt_method == "predicted_free" and plan.rrt_found
    assert plan.mean_path_w[-1, :2].tolist() == [8.0, 1.0]
    # it crosses the predicted wall (x 4.8-5.2 m) and the executed plan heads towards it
    assert plan.executed_w[-1, 0] > 2.5


def test_the_fallback_search_is_warm_started_from_its_last_path():
    """Replan after replan with no way on the belief, the path with predicted cells free is
    reused while it stays valid, as every other search's is: drawn afresh each time (a new RRT*
    seed per replan) it wandered, and the drone flew the wandering. The grid check is off here
    so that a fresh solve is RRT*'s own, a new path each time; a reused one keeps its vertices
    (the drone moves a little between replans, and now and then a reused path no longer clears
    the block from where it stands, so a fresh one is drawn)."""
    world = World("open", OccupancyMap(np.zeros((60, 100), bool), RES), (2.0, 3.0), (8.0, 1.0))
    cfg = load_planner_config("cn")
    cfg = dataclasses.replace(cfg, rrt=dataclasses.replace(cfg.rrt, grid_check=False))
    guidance = ItbrGuidance(cfg, provider=_PredictedWallProvider(certain_block=True))
    guidance.reset(world, np.random.default_rng(0))
    inner = []  # each replan's path without its start and goal
    for t_s in np.arange(8) * 0.1:
        guidance.update(float(t_s), _state(world.start_xy), None)
        plan = guidance.last_plan
        assert plan.rrt_method == "predicted_free" and plan.rrt_found
        inner.append(plan.rrt_path_w[1:-1, :2])
    assert all(len(v) for v in inner)  # round the certain block, never a straight line

    def kept(now: np.ndarray, before: np.ndarray) -> bool:
        return all(np.abs(before - p).max(axis=1).min() < 1e-9 for p in now)

    n_kept = sum(kept(now, before) for before, now in zip(inner[:-1], inner[1:], strict=True))
    assert n_kept >= 5, n_kept  # of 7 replans
