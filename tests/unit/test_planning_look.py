"""Go and look (``rrt.look_ratio``): fly through a predicted wall when seeing it costs less than
the detour round it, and drop a reused detour once its predicted walls are gone."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cgsim.errors import ConfigError
from cgsim.planning.config import ItbrConfig, load_planner_config
from cgsim.planning.field_cache import FieldCache, with_start_carved
from cgsim.planning.itbr import ItbrGuidance
from cgsim.planning.maps import PlanningMap
from cgsim.planning.rrt import (
    GridPlanner,
    cells_within,
    first_blocked,
    path_length_m,
)
from cgsim.types import DroneState, GridFrame
from cgsim.world.grid import OccupancyMap
from cgsim.world.spec import World

RES = 0.1
SHAPE = (100, 100)  # 10 m x 10 m
START, GOAL = (2.0, 2.0), (8.0, 2.0)


def _state(xy) -> DroneState:
    return DroneState(
        np.array([xy[0], xy[1], 1.0]), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3)
    )


class _Maps:
    """Hands out the given planning maps one per replan (the last one from then on)."""

    name = "scripted"

    def __init__(self, *maps: PlanningMap):
        self.maps = list(maps)

    def reset(self, world: World) -> None:
        self.calls = 0

    def planning_map(self, observation, world: World) -> PlanningMap:
        pm = self.maps[min(self.calls, len(self.maps) - 1)]
        self.calls += 1
        return pm


def _map(
    predicted_wall: bool, certain_block: bool = False, wall_reliability: float = 0.3
) -> PlanningMap:
    """A wall at x 4.8-5.2 m from the south edge to y = 9.4 m between start and goal, predicted
    (reliability 0.3); optionally a certain block on the straight line (x 4.8-5.2, y 1.5-2.5)."""
    occ = np.zeros(SHAPE, np.float32)
    rel = np.ones(SHAPE, np.float32)
    if predicted_wall:
        occ[:94, 48:52] = 1.0
        rel[:94, 48:52] = wall_reliability
    if certain_block:
        occ[15:25, 48:52] = 1.0
        rel[15:25, 48:52] = 1.0
    return PlanningMap(occ, rel, RES, (0.0, 0.0), "test")


def _guidance(look_ratio: float, *maps: PlanningMap, look_odds: str = "even") -> ItbrGuidance:
    cfg = load_planner_config("cn")
    rrt = dataclasses.replace(cfg.rrt, look_ratio=look_ratio, look_odds=look_odds)
    cfg = dataclasses.replace(cfg, rrt=rrt)
    world = World("open", OccupancyMap(np.zeros(SHAPE, bool), RES), START, GOAL)
    guidance = ItbrGuidance(cfg, provider=_Maps(*maps))
    guidance.reset(world, np.random.default_rng(0))
    return guidance


def _length(guidance: ItbrGuidance) -> float:
    assert guidance.last_plan is not None
    return path_length_m(guidance.last_plan.rrt_path_w[:, :2])


def test_a_long_detour_round_a_near_predicted_wall_is_not_worth_it():
    """The detour over the wall's end (~16 m) saves ~10 m over the straight 6 m; the wall is
    ~2.8 m away, a round trip of ~5.5 m: with look_ratio 1 the drone goes to look."""
    guidance = _guidance(1.0, _map(predicted_wall=True))
    guidance.update(0.0, _state(START), None)
    plan = guidance.last_plan
    assert plan.rrt_method == "look" and plan.rrt_found
    assert _length(guidance) == pytest.approx(6.0, abs=0.05)
    assert plan.executed_w[-1, 0] > 2.5  # heading for the wall, not away over its end


def test_predictions_hold_when_looking_costs_more_or_is_off():
    for ratio in (0.0, 3.0):  # off; or a prediction 3x as likely right as wrong: 16.5 m > 10 m
        guidance = _guidance(ratio, _map(predicted_wall=True))
        guidance.update(0.0, _state(START), None)
        assert guidance.last_plan.rrt_method in ("rrt*", "grid"), ratio
        assert _length(guidance) > 14.0, ratio


def test_look_odds_from_reliability_scale_the_ratio_by_the_walls_own_odds():
    """``rrt.look_odds = "reliability"``: the wall in the way is given P(right) = 2 x its
    reliability. Saving ~10 m for a ~5.5 m round trip: a wall all samples back (0.45: odds 9)
    holds, one at 0.3 (odds 1.5: 8.4 m) or 0.1 (odds 0.25) is gone to look at; with even odds
    the reliability does not matter."""
    for odds, reliability, looks in (
        ("reliability", 0.45, False),
        ("reliability", 0.3, True),
        ("reliability", 0.1, True),
        ("even", 0.45, True),
    ):
        wall = _map(predicted_wall=True, wall_reliability=reliability)
        guidance = _guidance(1.0, wall, look_odds=odds)
        guidance.update(0.0, _state(START), None)
        assert (guidance.last_plan.rrt_method == "look") == looks, (odds, reliability)
        assert (_length(guidance) < 8.0) == looks, (odds, reliability)


def test_cells_within_a_radius_of_points():
    frame = GridFrame((20, 30), 0.2, (0.0, 0.0))
    centre = frame.cell_to_world(np.array([10, 5]))
    mask = cells_within(frame, centre, 0.45)
    rows, cols = np.nonzero(mask)
    assert mask.sum() == 21  # 2.25 cells: the 5 x 5 block round it less its 4 corners
    assert rows.min() == 3 and rows.max() == 7 and cols.min() == 8 and cols.max() == 12
    two = cells_within(frame, np.stack([centre, centre + [0.4, 0.0]]), 0.45)
    assert two.sum() == 31 and (two & mask).sum() == 21  # the union of both discs
    assert not cells_within(frame, np.array([-5.0, -5.0]), 0.45).any()  # off the map


def test_first_blocked_gives_the_blocked_stretch():
    occ = np.zeros((20, 40), bool)
    occ[:, 20:22] = True  # a wall at x 2.0-2.2 m, inflated by 0.25 m
    frame = GridFrame(occ.shape, RES, (0.0, 0.0))
    grid = GridPlanner(occ, frame, 0.25, np.array([0.5, 1.0]), np.array([3.5, 1.0]))
    path = np.array([[0.5, 1.0], [3.5, 1.0]])
    arc, points = first_blocked(path, grid, stretch_m=2.0)
    assert arc == pytest.approx(1.25, abs=0.06)
    assert points[0, 0] == pytest.approx(1.75, abs=0.06)
    assert 2.3 <= points[-1, 0] <= 2.45  # stops where the path is valid again
    arc_short, short = first_blocked(path, grid, stretch_m=0.3)
    assert arc_short == arc and short[-1, 0] == pytest.approx(2.05, abs=0.06)
    assert len(first_blocked(path, grid)[1]) == 1


def test_a_reused_detour_is_dropped_once_its_predicted_wall_is_gone():
    """First the predicted wall forces the detour over its end; then the wall is gone, leaving
    a certain block on the straight line. The detour stays valid, so without looking it is
    reused; with looking the shorter way round the block is flown."""
    before, after = _map(True, certain_block=True), _map(False, certain_block=True)
    for ratio, method in ((0.0, "reused"), (10.0, "shorter")):
        guidance = _guidance(ratio, before, after)
        guidance.update(0.0, _state(START), None)
        assert _length(guidance) > 14.0, ratio  # 10 m saved < 10 x 2 x 2.8 m: the wall holds
        guidance.update(0.1, _state(START), None)
        assert guidance.last_plan.rrt_method == method, ratio
        assert (_length(guidance) < 8.0) == (method == "shorter"), ratio


def test_every_search_grid_has_the_map_edge_for_a_wall_as_the_belief_grid():
    """A grid built from obstacles alone (the look and fallback searches with predicted walls
    free, the watchdog's relaxed search) equals the belief grid, whose map edge is a wall (the
    simulator's boundary walls). Without it a path hugging the edge was valid there and blocked
    on the belief grid, and the look rule took the edge for a predicted wall worth flying to see
    (courtyard 5: 0.2-1 m longer than cn)."""
    occ = np.zeros(SHAPE, bool)
    occ[:96, 48:52] = True  # a wall from the south edge, a 0.4 m gap along the north edge
    frame = GridFrame(SHAPE, RES, (0.0, 0.0))
    cfg = ItbrConfig()
    inflation = cfg.safety.drone_radius_m + cfg.rrt.inflation_margin_m  # 0.25 m: gap < 2x
    start, goal = np.array(START), np.array(GOAL)
    free = GridPlanner(occ, frame, inflation, start, goal)
    fields = FieldCache()
    pm = PlanningMap(occ.astype(np.float32), np.ones(SHAPE, np.float32), RES, (0.0, 0.0), "t")
    _, edge_m, _ = fields.obstacle_fields(pm, cfg.rrt.occupied_threshold)
    belief = with_start_carved(
        fields.inflated(occ, edge_m, frame, inflation, goal), frame, inflation, start
    )
    assert np.array_equal(free.valid, belief.valid)
    assert not free.valid[96:, 48:52].any()  # the gap along the edge is closed
    # the look rule's measure: a path along the edge is blocked from its first point
    assert first_blocked(np.array([[4.0, 9.9], [6.0, 9.9]]), free)[0] == pytest.approx(0.0)


def test_distance_to_blocked_and_path_length():
    occ = np.zeros((20, 40), bool)
    occ[:, 20:22] = True  # x 2.0-2.2 m
    frame = GridFrame(occ.shape, RES, (0.0, 0.0))
    grid = GridPlanner(occ, frame, 0.25, np.array([0.5, 1.0]), np.array([3.5, 1.0]))
    path = np.array([[0.5, 1.0], [1.0, 1.0], [3.5, 1.0]])
    assert path_length_m(path) == pytest.approx(3.0)
    # the inflated wall starts 0.25 m before its west edge: at x = 1.75 m, 1.25 m along
    assert first_blocked(path, grid)[0] == pytest.approx(1.25, abs=0.06)
    assert first_blocked(np.array([[0.5, 1.0], [1.0, 1.5]]), grid) is None


def test_look_ratio_must_not_be_negative():
    with pytest.raises(ConfigError, match="look_ratio"):
        dataclasses.replace(ItbrConfig().rrt, look_ratio=-1.0)
