"""Kinematic closed loop (no MuJoCo): ITBR setpoints flown by a point mass on a dead-end map.

Scans come from the grid ray caster into a ContextMap, as the episode does with the MuJoCo
sensor. The point mass tracks the setpoint with a PD law at 50 Hz. ~3-7 s per flight, one per
preset (cached).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from cgsim.grid.fields import obstacle_distance_m
from cgsim.mapping import ContextMap, raycast_grid
from cgsim.mapping.observation import Observation
from cgsim.planning.config import load_planner_config
from cgsim.planning.itbr import ItbrGuidance
from cgsim.types import Beams2D, DroneState
from cgsim.world import generators
from cgsim.world.spec import World

DT_S = 0.02
BEAMS = np.linspace(-np.pi, np.pi, 180, endpoint=False)


def _dead_end_world(seed: int) -> World:
    occ_map = generators.generate("dead_end", seed)
    start, goal = generators.dead_end_endpoints()
    return World("dead_end", occ_map, start, goal, time_limit_s=45.0)


@cache
def _flight(preset: str) -> dict:
    """One flight per preset on dead_end seed 0, shared by the tests below."""
    return _fly(preset, _dead_end_world(0), seed=0)


def _fly(preset: str, world: World, seed: int) -> dict:
    guidance = ItbrGuidance(load_planner_config(preset))
    guidance.reset(world, np.random.default_rng(seed))
    m = world.map
    context = ContextMap.like(m)
    clearance = obstacle_distance_m(m.occupied, m.resolution_m) - 0.5 * m.resolution_m
    pos, vel = world.start_w.copy(), np.zeros(3)
    goal = np.asarray(world.goal_xy)
    plan_every = round(guidance.replan_period_s / DT_S)
    min_clear, max_speed, max_acc = np.inf, 0.0, 0.0
    t = 0.0
    for k in range(int(world.time_limit_s / DT_S)):
        t = k * DT_S
        if k % plan_every == 0:
            ranges, hit = raycast_grid(m, pos[:2], BEAMS, 4.0)
            ends = pos[:2] + np.stack([np.cos(BEAMS), np.sin(BEAMS)], axis=1) * ranges[:, None]
            context.integrate_beams(pos[:2], ends, hit)
            obs = Observation(context, Beams2D(pos[:2].copy(), ends, hit))
            state = DroneState(pos.copy(), np.array([1.0, 0, 0, 0]), vel.copy(), np.zeros(3))
            guidance.update(t, state, obs)
        sp = guidance.setpoint(t)
        assert sp.pos_w[2] == pytest.approx(world.altitude_m)
        max_speed = max(max_speed, float(np.linalg.norm(sp.vel_w)))
        max_acc = max(max_acc, float(np.linalg.norm(sp.acc_w)))
        acc = sp.acc_w + 25.0 * (sp.pos_w - pos) + 10.0 * (sp.vel_w - vel)
        vel = vel + acc * DT_S
        pos = pos + vel * DT_S
        ix, iy = m.world_to_cell(pos[:2])
        min_clear = min(min_clear, float(clearance[iy, ix]))
        if np.linalg.norm(pos[:2] - goal) < 0.2:
            break
    return {
        "reached": bool(np.linalg.norm(pos[:2] - goal) < 0.2),
        "t_s": t,
        "min_clear_m": min_clear,
        "max_speed": max_speed,
        "max_acc": max_acc,
        "guidance": guidance,
    }


@pytest.mark.parametrize(
    ("preset", "t_max_s"),
    [("oracle", 26.0), ("cn", 36.0)],  # measured 20.2 s (oracle) and 27.0 s (cn), seed 0
)
def test_reaches_the_goal_on_a_dead_end_map(preset, t_max_s):
    out = _flight(preset)
    assert out["reached"], f"{preset} stopped {out['t_s']:.1f} s in"
    assert out["t_s"] < t_max_s
    assert out["min_clear_m"] > 0.1  # never inside the drone radius; measured 0.35 / 0.30 m
    assert out["max_speed"] <= 1.0 + 0.05  # measured 0.99-1.00 m/s
    assert out["max_acc"] < 8.0  # smooth enough for the SE(3) controller; measured ~3.4 m/s^2
    plan = out["guidance"].last_plan
    assert plan.samples_w.shape == (100, 30, 3) and plan.weights.shape == (100,)
    assert plan.weights.sum() == pytest.approx(1.0)
    assert out["guidance"].stats.n_replans > 100


def test_oracle_is_faster_than_cn_through_the_dead_end():
    oracle, cn = _flight("oracle"), _flight("cn")
    # cn flies into the U before it sees the back wall; oracle goes round from the start.
    # measured 20.2 s vs 27.0 s
    assert oracle["reached"] and cn["reached"]
    assert cn["t_s"] > oracle["t_s"] + 2.0


def test_comes_to_rest_at_the_goal():
    world = _dead_end_world(1)
    guidance = ItbrGuidance(load_planner_config("oracle"))
    guidance.reset(world, np.random.default_rng(0))
    goal = world.goal_w
    near = goal + np.array([0.05, 0.0, 0.0])
    obs = Observation(ContextMap.like(world.map), Beams2D.empty(near[:2]))
    guidance.update(0.0, DroneState(near, np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3)), obs)
    sp = guidance.setpoint(0.5)
    np.testing.assert_allclose(sp.pos_w, goal)
    np.testing.assert_allclose(sp.vel_w, 0.0)
