"""The Gymnasium env ``cgsim/Navigate-v0``: the checker, seeds, flights that end each way, the
spaces, the local grid, argument errors; slow: two envs in an AsyncVectorEnv, the MCAP log."""

from __future__ import annotations

import math
import runpy
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import cgsim
import cgsim.envs
from cgsim.envs.config import NavigateConfig
from cgsim.envs.navigate import NavigateEnv
from cgsim.envs.render import gl_context_error
from cgsim.envs.spaces import observe, reference_motion
from cgsim.envs.window import LocalWindow
from cgsim.errors import CgsimError
from cgsim.mapping.context import ContextMap
from cgsim.types import DroneState
from cgsim.world.grid import OccupancyMap
from cgsim.world.spec import World

RES_M = 0.2
EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"


def corridor(wall: bool = False, time_limit_s: float = 30.0) -> World:
    """A 10 m x 4 m hall, start (1, 2), goal (9, 2); ``wall``: a wall across it at x = 5 m."""
    occ = np.zeros((20, 50), bool)
    if wall:
        occ[:, 25] = True
    return World(
        "corridor", OccupancyMap(occ, RES_M), (1.0, 2.0), (9.0, 2.0), time_limit_s=time_limit_s
    )


def toward_goal(obs: dict[str, np.ndarray], dims: int = 2, scale: float = 1.0) -> np.ndarray:
    g = obs["goal"][:dims]
    return scale * g / max(float(np.linalg.norm(g)), 1e-9)


def fly(env: NavigateEnv, policy, max_steps: int = 400, seed: int = 0):
    """(steps, total reward, last terminated, last truncated, last info) of one episode."""
    obs, info = env.reset(seed=seed)
    total = 0.0
    for n in range(1, max_steps + 1):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        if terminated or truncated:
            return n, total, terminated, truncated, info
    raise AssertionError(f"no end after {max_steps} steps: {info}")


def gl_available() -> bool:
    return gl_context_error() is None  # probed once per process (a second try can abort)


# --- the checker, registration, seeds ------------------------------------------------------------
def test_env_passes_gymnasiums_checker():
    if gl_available():  # made through the registry: the checker also renders rgb_array
        env = gym.make(cgsim.envs.ENV_ID)
        assert env.spec is not None and env.spec.id == "cgsim/Navigate-v0"
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)
        assert not caught, [str(w.message) for w in caught]
        env.close()
        return
    with warnings.catch_warnings(record=True) as caught:  # no GL: no render modes to try
        warnings.simplefilter("always")
        check_env(NavigateEnv())
    assert all("alternative render modes" in str(w.message) for w in caught), caught


def test_the_same_seed_flies_the_same_episode_and_another_seed_another_world():
    def episode(seed: int):
        env = NavigateEnv("dead_end_family")
        obs, info = env.reset(seed=seed)
        frames = [obs]
        for a in ([1.0, 0.0], [0.5, 0.5], [-0.3, 1.0]):
            frames.append(env.step(np.array(a, np.float32))[0])
        return info["world"], frames

    world_a, frames_a = episode(3)
    world_b, frames_b = episode(3)
    world_c, _ = episode(4)
    assert world_a == world_b and world_a.startswith("dead_end_family_")
    for fa, fb in zip(frames_a, frames_b, strict=True):
        for key in fa:
            np.testing.assert_array_equal(fa[key], fb[key])
    assert world_c != world_a  # 4000 train seeds: another reset seed draws another world
    seeds = NavigateEnv("dead_end_family").pool.entries[0].seeds
    assert seeds is not None and int(world_a.rpartition("_")[2]) in seeds  # the train split


def test_reset_options_pick_the_world():
    env = NavigateEnv(["dead_end", "forest"])
    assert env.reset(seed=0, options={"world": "forest"})[1]["world"] == "forest"
    assert env.reset(seed=0, options={"world": 0})[1]["world"] == "dead_end"
    family = NavigateEnv("dead_end_family:test")
    assert family.reset(options={"world": "dead_end_family_6003"})[1]["world"] == (
        "dead_end_family_6003"
    )
    with pytest.raises(CgsimError, match=r"options\['world'\] = 'moon'"):
        env.reset(options={"world": "moon"})
    with pytest.raises(CgsimError, match=r"unknown option\(s\) \['start'\]"):
        env.reset(options={"start": (1, 1)})


# --- flights that end each way -------------------------------------------------------------------
def test_a_scripted_agent_flies_to_the_goal_with_velocity_and_with_position_actions():
    env = NavigateEnv(corridor())
    n, total, terminated, truncated, info = fly(env, toward_goal)
    assert terminated and not truncated and info["is_success"] and info["outcome"] == "goal"
    # 7.8 m to the goal's tolerance at <= 1 m/s: 7.80 s measured (78 steps)
    assert 7.5 <= info["t_s"] <= 9.0 and n == math.ceil(info["t_s"] / 0.1 - 1e-6)
    # the progress terms sum to the distance closed, 7.8 m, plus the goal bonus
    assert total == pytest.approx(7.8 + 10.0, abs=0.05)  # 17.802 measured
    assert info["path_length_m"] == pytest.approx(7.8, abs=0.2)

    env = NavigateEnv(corridor(), action="position", action_dims=3)
    n, _, terminated, _, info = fly(env, lambda obs: np.clip(obs["goal"], -1.0, 1.0))
    assert terminated and info["is_success"] and 7.5 <= info["t_s"] <= 9.0  # 7.80 s measured


def test_flying_into_a_wall_terminates_with_the_collision_penalty():
    env = NavigateEnv(corridor(wall=True))
    n, total, terminated, truncated, info = fly(env, toward_goal)
    assert terminated and not truncated and info["outcome"] == "collision"
    assert not info["is_success"]
    # the hull (0.05 m) meets the wall's face at x = 5 m, 4.05 m from the goal (measured)
    assert 4.0 <= info["dist_to_goal_m"] <= 4.2 and info["t_s"] < 4.5  # 3.95 s measured
    assert total == pytest.approx(8.0 - info["dist_to_goal_m"] - 10.0, abs=0.05)


def test_the_time_limit_truncates_the_episode():
    env = NavigateEnv(corridor(time_limit_s=1.0))
    n, total, terminated, truncated, info = fly(env, lambda obs: np.zeros(2, np.float32))
    assert truncated and not terminated and info["outcome"] == "timeout"
    assert n == 10 and info["t_s"] == pytest.approx(1.0)
    assert abs(total) < 0.05  # hovering closes no distance
    with pytest.raises(CgsimError, match="call reset"):
        env.step(np.zeros(2))


# --- spaces and the local grid -------------------------------------------------------------------
@pytest.mark.parametrize(
    ("settings", "predictor", "cells", "dims"),
    [({}, None, 64, 2), ({"grid_cells": 32, "action_dims": 3}, "nearest", 32, 3)],
)
def test_observations_have_the_spaces_shapes(settings, predictor, cells, dims):
    env = NavigateEnv(corridor(), predictor=predictor, **settings)
    assert env.action_space.shape == (dims,)
    obs, _ = env.reset(seed=0)
    expected = {"context", "position", "velocity", "yaw", "goal"}
    assert set(obs) == expected | ({"prediction"} if predictor else set())
    assert obs["context"].shape == (cells, cells) and obs["context"].dtype == np.int8
    assert obs["position"].shape == obs["velocity"].shape == obs["goal"].shape == (3,)
    assert obs in env.observation_space
    obs = env.step(env.action_space.sample())[0]
    assert obs in env.observation_space
    ctx, c = obs["context"], cells // 2
    assert ctx[c, c] == 0  # the drone's own cell was seen free
    # the start is 1 m (5 cells) from the west wall: beyond it the window is off the map
    assert (ctx[:, : c - 6] == 1).all() and (ctx[:, c - 4 : c + 4] != 1).any()
    np.testing.assert_allclose(obs["goal"], [8.0, 0.0, 0.0], atol=0.05)
    if predictor:
        p = obs["prediction"]
        assert p.shape == (cells, cells) and p.dtype == np.float32
        np.testing.assert_array_equal(p[ctx == 1], 1.0)
        np.testing.assert_array_equal(p[ctx == 0], 0.0)


def test_the_window_pools_finer_map_cells_and_walls_off_the_map():
    state = np.full((8, 8), -1, np.int8)  # a 0.8 m square map of 0.1 m cells
    state[2, 3] = 0
    state[4:6, 4:6] = 0
    state[5, 5] = 1
    window = LocalWindow(4, 0.2, state.shape, 0.1, (0.0, 0.0), "test")
    out = window.cut(state, 0.45, 0.45, 1.0)  # pooled cell (2, 2): the window is the map
    expected = np.full((4, 4), -1, np.int8)
    expected[1, 1] = 0  # map cell [2, 3]
    expected[2, 2] = 1  # map cells [4:6, 4:6], free and occupied: occupied
    np.testing.assert_array_equal(out, expected)
    corner = window.cut(state, 0.05, 0.05, 1.0)  # pooled cell (0, 0): two rows and columns off
    assert (corner[:2] == 1).all() and (corner[:, :2] == 1).all()
    assert corner[2, 2] == -1 and corner[3, 3] == 0
    with pytest.raises(CgsimError, match=r"grid_cell_m = 0.15"):
        LocalWindow(4, 0.15, state.shape, 0.1, (0.0, 0.0), "world 'x'")


def test_velocity_actions_are_held_to_the_speed_limit_and_positions_reached_at_it():
    cfg = NavigateConfig()
    vx, vy, vz, n_move, _ = reference_motion(cfg, [1.0, 1.0], [0, 0, 1], [0, 0, 1], (1, 1), 0.002)
    assert math.hypot(vx, vy) == pytest.approx(1.0) and vz == 0 and n_move == math.inf
    cfg = NavigateConfig(action="position", action_dims=3)
    vx, vy, vz, n_move, target = reference_motion(
        cfg, [0.5, 0.0, 5.0], [1.0, 2.0, 1.0], [1.0, 2.0, 1.0], (0.3, 1.7), 0.002
    )
    assert target == pytest.approx((1.5, 2.0, 1.7))  # z offset clipped to 1 m, then the band
    assert math.sqrt(vx**2 + vy**2 + vz**2) == pytest.approx(1.0)
    assert n_move == math.floor(math.hypot(0.5, 0.7) / 0.002)  # ~0.86 s at 1 m/s
    with pytest.raises(CgsimError, match="action must be 2 finite numbers"):
        reference_motion(NavigateConfig(), [np.nan, 0.0], [0, 0, 1], [0, 0, 1], (1, 1), 0.002)


def test_the_goal_in_the_body_frame_turns_with_the_yaw():
    world = corridor()
    context = ContextMap.like(world.map)
    window = LocalWindow(8, RES_M, world.map.shape, RES_M, (0.0, 0.0), "test")
    yaw = math.pi / 2  # facing north: the goal, east, is on the right (-y in the body frame)
    state = DroneState(
        np.array([1.0, 2.0, 1.0]),
        np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]),
        np.zeros(3),
        np.zeros(3),
    )
    rng = np.random.default_rng(0)
    body = observe(NavigateConfig(goal_frame="body"), window, context, state, [9, 2, 1], None, rng)
    world_obs = observe(NavigateConfig(), window, context, state, [9, 2, 1], None, rng)
    np.testing.assert_allclose(body["goal"], [0.0, -8.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(world_obs["goal"], [8.0, 0.0, 0.0], atol=1e-5)
    assert body["yaw"][0] == pytest.approx(yaw)


def test_rgb_array_renders_the_scene_or_says_why_not():
    env = NavigateEnv(corridor(), render_mode="rgb_array")
    env.reset(seed=0)
    if not gl_available():
        with pytest.raises(CgsimError, match="MUJOCO_GL=egl"):
            env.render()
        pytest.skip("no OpenGL context in this process: run with MUJOCO_GL=egl or osmesa")
    frame = env.render()
    assert frame is not None and frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # a picture, not a blank buffer
    env.close()
    assert NavigateEnv(corridor()).render() is None  # no render mode: nothing to draw


# --- mistakes ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"action": "fly"}, r"field 'action' = 'fly': must be one of \['velocity', 'position'\]"),
        ({"action_dims": 4}, r"field 'action_dims' = 4"),
        ({"grid_cells": 0}, r"field 'grid_cells' = 0: must be >= 4"),
        ({"speed": 2.0}, r"unknown field\(s\) \['speed'\]"),
        ({"reward": {"goal_bonus": -1}}, r"field 'reward.goal_bonus' = -1.0: must be >= 0"),
        ({"sensor": "radar"}, r"field 'sensor' = 'radar'"),
        ({"worlds": "no_such_world"}, r"no_such_world"),
        ({"worlds": "dead_end_family:holdout"}, r"family split must be one of"),
        ({"worlds": "dead_end_*x"}, r"matches no world preset"),
        ({"worlds": []}, r"at least one world"),
        ({"worlds": [3]}, r"worlds= entries must be"),
        ({"predictor": "oracle"}, r"predictor='oracle': unknown predictor"),
        ({"render_mode": "human"}, r"render_mode='human'"),
        ({"log_dir": "a", "record": "b.mcap"}, r"log_dir='a' and record='b.mcap' contradict"),
    ],
)
def test_bad_arguments_are_cgsim_errors_naming_the_value(kwargs, message):
    with pytest.raises(CgsimError, match=message):
        NavigateEnv(**kwargs)


def test_mistakes_found_at_reset_and_step_name_the_value():
    env = NavigateEnv("corridor_diagonal", grid_cell_m=0.15)  # its map has 0.1 m cells
    with pytest.raises(CgsimError, match=r"world 'corridor_diagonal'.*grid_cell_m = 0.15"):
        env.reset(seed=0)
    env = NavigateEnv(corridor())
    env.reset(seed=0)
    with pytest.raises(CgsimError, match=r"action must be 2 finite numbers"):
        env.step(np.zeros(3))


# --- slow: vector envs and logs ------------------------------------------------------------------
@pytest.mark.slow  # two worker processes
def test_two_envs_run_in_an_async_vector_env_and_reset_themselves():
    world = corridor(time_limit_s=0.5)
    envs = gym.vector.AsyncVectorEnv(
        [lambda: gym.make(cgsim.envs.ENV_ID, worlds=world) for _ in range(2)]
    )
    try:
        obs, _ = envs.reset(seed=[0, 1])
        assert obs["context"].shape == (2, 64, 64) and obs["goal"].shape == (2, 3)
        ends = 0
        for _ in range(12):  # 5 steps an episode, then the autoreset step
            obs, reward, terminated, truncated, info = envs.step(np.ones((2, 2), np.float32))
            assert reward.shape == (2,) and not terminated.any()
            ends += int(truncated.sum())
        assert ends == 4  # each env truncated twice
        assert obs in envs.observation_space
    finally:
        envs.close()


def test_cgsims_vector_env_flies_what_gymnasiums_sync_vector_env_flies():
    """env 0 in this process, env 1 in a worker: the same observations, rewards and ends,
    autoresets included, as gymnasium's SyncVectorEnv given the same seeds and actions."""
    world = corridor(time_limit_s=0.5)
    ours = gym.make_vec(
        cgsim.envs.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", worlds=world
    )
    reference = gym.vector.SyncVectorEnv(
        [lambda: gym.make(cgsim.envs.ENV_ID, worlds=world) for _ in range(2)]
    )
    try:
        assert ours.observation_space == reference.observation_space
        assert ours.action_space == reference.action_space
        got, want = ours.reset(seed=[3, 4])[0], reference.reset(seed=[3, 4])[0]
        actions = np.random.default_rng(0).uniform(-1, 1, (12, 2, 2)).astype(np.float32)
        ends = 0
        for step in actions:
            *got_rest, _ = ours.step(step)
            *want_rest, _ = reference.step(step)
            got, want = got_rest[0], want_rest[0]
            for key in want:
                np.testing.assert_array_equal(got[key], want[key], err_msg=key)
            for a, b in zip(got_rest[1:], want_rest[1:], strict=True):
                np.testing.assert_array_equal(a, b)
            ends += int(got_rest[3].sum())
        assert ends == 4  # each env truncated twice, and reset by the step after
        assert got in ours.observation_space
    finally:
        ours.close()
        reference.close()


@pytest.mark.slow  # two worker processes
def test_cgsims_vector_env_hands_out_fresh_batches_from_its_shared_buffers():
    """Three envs (two workers writing their observations to shared memory): each step's batch
    is the caller's own, never a view the next step overwrites."""
    envs = gym.make_vec(
        cgsim.envs.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", worlds=corridor()
    )
    try:
        first, _ = envs.reset(seed=[0, 1, 2])
        kept = {key: value.copy() for key, value in first.items()}
        second, *_ = envs.step(np.ones((3, 2), np.float32))
        assert second in envs.observation_space
        for key in kept:
            np.testing.assert_array_equal(first[key], kept[key], err_msg=key)
        assert not np.array_equal(first["position"], second["position"])  # they flew
        # both workers' drones flew the same action (their seeds' motor noise apart)
        np.testing.assert_allclose(second["position"][1], second["position"][2], atol=1e-3)
    finally:
        envs.close()


def test_cgsims_vector_env_says_which_envs_worker_failed():
    envs = gym.make_vec(
        cgsim.envs.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", worlds=corridor()
    )
    try:
        envs.reset(seed=0)
        with pytest.raises(CgsimError, match="env 1: .*finite"):
            envs.step(np.array([[0.0, 0.0], [np.nan, 0.0]], np.float32))
        with pytest.raises(CgsimError, match="finite"):  # env 0's own mistake, the pipes in step
            envs.step(np.array([[np.nan, 0.0], [0.0, 0.0]], np.float32))
        with pytest.raises(CgsimError, match=r"one action per env \(2\), got shape \(3, 2\)"):
            envs.step(np.zeros((3, 2)))
        with pytest.raises(CgsimError, match="env 1: .*2 finite numbers"):  # 3 numbers each
            envs.step(np.zeros((2, 3)))
        with pytest.raises(CgsimError, match="actions must be numbers"):
            envs.step([[0.0, 0.0], [0.0, "a"]])
        obs, *_ = envs.step(np.zeros((2, 2)))  # the envs still fly
        assert obs["position"].shape == (2, 3)
    finally:
        envs.close()


@pytest.mark.slow  # writes and reads back two flight logs
def test_episodes_write_flight_logs_that_read_back(tmp_path):
    from cgsim.viz.scene import frame_primitives

    path = tmp_path / "flight.mcap"
    env = NavigateEnv(corridor(), record=path)
    n, _, terminated, _, info = fly(env, toward_goal)
    env.reset(seed=1)  # the next episode goes beside it
    env.step(np.zeros(2, np.float32))
    env.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flight.mcap", "flight_1.mcap"]
    log = cgsim.read_log(path)
    assert log.meta["planner"] == "env" and log.meta["world"] == "corridor"
    assert log.meta["env"]["action"] == "velocity" and log.meta["seed"] == 0
    assert log.summary is not None and log.summary["outcome"] == "goal"
    assert log.summary["n_env_steps"] == n
    states = log.states.t_s
    assert len(states) == pytest.approx(info["t_s"] * 50, abs=2)  # 50 Hz
    assert np.linalg.norm(log.states.pos_w[-1] - [9.0, 2.0, 1.0]) <= 0.2  # the end, at the goal
    assert {"true_map", "context"} <= set(log.grids) and len(log.scans) > 0
    assert "dist_to_goal_m" in log.metrics
    assert frame_primitives(log, float(states[-1]))  # the replay viewer draws it
    unfinished = cgsim.read_log(tmp_path / "flight_1.mcap")
    assert unfinished.summary is not None and unfinished.summary["outcome"] == "unfinished"

    env = NavigateEnv(corridor(time_limit_s=0.3), log_dir=tmp_path / "logs")
    for seed in (0, 1):
        fly(env, toward_goal, seed=seed)
    env.close()
    assert len(env.logs.paths) == 2 and all(p.exists() for p in env.logs.paths)
    with pytest.raises(CgsimError, match="the file exists"):
        NavigateEnv(corridor(), record=path)


def test_the_random_agent_example_runs(capsys):
    example = runpy.run_path(str(EXAMPLES / "random_agent.py"))  # not as __main__: no arguments
    example["main"](episodes=1)
    out = capsys.readouterr().out
    assert out.startswith("episode 0: dead_end, collision after")  # it flies into the U


@pytest.mark.slow  # the benchmark's two worker processes, at a few steps a run
def test_the_env_benchmark_runs_and_reports_its_numbers(monkeypatch):
    from cgsim.benchmarks import env as bench

    monkeypatch.setattr(bench, "STEPS", 60)
    out = bench.run(repeats=1)
    one = out["one_env"]
    assert one["steps_per_s_cpu"] > 0 and one["physics_steps_per_env_step"] == 50
    assert one["scan_context_us_per_step"] > 0 and one["observation_us_per_step"] > 0
    assert out["vector"]["n_envs"] == 2 and out["vector_speedup_wall"] > 0
