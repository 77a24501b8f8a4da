"""The fcl safety check's answers: fly the plan, fly the mean, hold, and the way out of a hold that
would never end (the drone already nearer a certain wall than its radius)."""

from __future__ import annotations

import numpy as np

from cgsim.planning.collision import BoxWorld
from cgsim.planning.config import load_planner_config
from cgsim.planning.itbr import ItbrGuidance
from cgsim.planning.maps import PlanningMap
from cgsim.planning.reward import EvaluationMap
from cgsim.types import DroneState, GridFrame
from cgsim.world.grid import OccupancyMap
from cgsim.world.spec import World

RES = 0.1
SHAPE = (100, 100)  # 10 m x 10 m
Z = 1.0


def _wall_map() -> PlanningMap:
    """An observed (certain) wall at x 5.0-5.2 m across the whole map."""
    occ = np.zeros(SHAPE, np.float32)
    occ[:, 50:52] = 1.0
    return PlanningMap(occ, np.ones(SHAPE, np.float32), RES, (0.0, 0.0), "test")


class _Fixed:
    name = "fixed"

    def __init__(self, pm: PlanningMap):
        self.pm = pm

    def reset(self, world: World) -> None:
        pass

    def planning_map(self, observation, world: World) -> PlanningMap:
        return self.pm


def _guidance(start_xy, goal_xy) -> ItbrGuidance:
    world = World("wall", OccupancyMap(np.zeros(SHAPE, bool), RES), start_xy, goal_xy)
    guidance = ItbrGuidance(load_planner_config("cn"), provider=_Fixed(_wall_map()))
    guidance.reset(world, np.random.default_rng(0))
    return guidance


def _line(*xy) -> np.ndarray:
    """(N, 3) points at flight height along straight segments through ``xy``, 2 cm apart."""
    pts = [np.array(p, float) for p in xy]
    out = [
        a + (b - a) * t
        for a, b in zip(pts[:-1], pts[1:], strict=True)
        for t in np.linspace(0, 1, max(2, int(np.linalg.norm(b - a) / 0.02)), endpoint=False)
    ]
    out.append(pts[-1])
    return np.array([[x, y, Z] for x, y in out])


def _check(guidance: ItbrGuidance, start_xy, exec_xy, mean_xy) -> str:
    pm = _wall_map()
    evaluation = EvaluationMap.from_planning_map(pm, 0.5)
    start_w = np.array([*start_xy, Z])
    exec_w, mean_w = _line(*exec_xy), _line(*mean_xy)
    stalled = guidance._watchdog.stalled
    safety, _ = guidance._safety.check(pm, evaluation, start_w, exec_w, mean_w, stalled)
    return safety


def test_box_clearance_is_the_distance_to_the_nearest_face():
    occ = np.zeros(SHAPE, bool)
    occ[:, 50:52] = True
    boxes = BoxWorld(GridFrame(SHAPE, RES, (0.0, 0.0)), obstacle_height_m=2.0, window_m=5.0)
    assert boxes.clearance_m(np.array([4.0, 5.0, Z])) == float("inf")  # no boxes yet
    boxes.update(occ, np.array([4.5, 5.0]))
    assert abs(boxes.clearance_m(np.array([4.85, 5.0, Z])) - 0.15) < 1e-6
    assert abs(boxes.clearance_m(np.array([5.3, 5.0, Z])) - 0.10) < 1e-6
    assert boxes.clearance_m(np.array([5.1, 5.0, Z])) == 0.0  # inside the wall


def test_a_plan_clear_of_the_wall_is_flown_and_one_into_it_falls_back_to_the_mean():
    guidance = _guidance((4.0, 5.0), (1.0, 5.0))
    assert _check(guidance, (4.0, 5.0), [(4.0, 5.0), (4.0, 7.0)], [(4.0, 5.0), (3.0, 5.0)]) == ""
    into = [(4.0, 5.0), (5.1, 5.0)]
    assert _check(guidance, (4.0, 5.0), into, [(4.0, 5.0), (3.0, 5.0)]) == "mean"


def test_a_drone_clear_of_the_wall_holds_when_both_plans_hit_it():
    """0.5 m from the wall (more than its 0.1 m radius): holding is safe, so it holds."""
    guidance = _guidance((4.5, 5.0), (1.0, 5.0))
    into = [(4.5, 5.0), (5.1, 5.0)]
    assert _check(guidance, (4.5, 5.0), into, into) == "hold"


def _stall(guidance: ItbrGuidance, xy) -> None:
    """Let the watchdog see the drone stay at ``xy`` past its stall time."""
    stall_s = guidance.config.watchdog.stall_s
    for t_s in (0.0, stall_s + 0.1):
        guidance._watchdog.update(t_s, np.asarray(xy, float), at_goal=False)
    assert guidance._watchdog.stalled


def test_a_drone_already_too_near_the_wall_may_leave_but_not_come_nearer():
    """0.05 m from the wall's face every sweep from where the drone is touches the wall, so a
    hold would last for good. It holds until the watchdog sees the stall; then a plan that keeps
    its clearance is flown, and one nearer still is not."""
    start = (4.95, 5.0)
    guidance = _guidance(start, (1.0, 5.0))
    away = [start, (3.0, 5.0)]
    assert _check(guidance, start, away, away) == "hold"  # not stalled yet: a scan may free it
    _stall(guidance, start)
    along = [start, (4.94, 7.0)]  # along the face, drifting a centimetre further off
    closer = [start, (4.98, 6.0)]
    assert _check(guidance, start, away, closer) == "escape"
    assert _check(guidance, start, closer, along) == "escape_mean"
    assert _check(guidance, start, closer, closer) == "hold"


def test_a_drone_held_beside_the_wall_leaves_once_the_watchdog_sees_the_stall():
    """Whole replans at 10 Hz, the drone kept 0.05 m from the wall, goal 3 m west. Before the way
    out it answered 'hold' at every replan and the drone braked to a stop there for good."""
    start = (4.95, 5.0)
    guidance = _guidance(start, (2.0, 5.0))
    state = DroneState(np.array([*start, Z]), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3))
    answers = []
    for step in range(50):
        t_s = 0.1 * step
        guidance.update(t_s, state, None)
        assert guidance.last_plan is not None
        answers.append(guidance.last_plan.safety)
    stall_s = guidance.config.watchdog.stall_s
    assert set(answers[: int(stall_s / 0.1)]) == {"hold"}
    assert answers[-1] in ("escape", "escape_mean"), answers
    assert guidance.setpoint(4.9 + 1.5).pos_w[0] < start[0] - 0.1  # heading west, off the wall
