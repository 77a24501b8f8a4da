"""`cgsim bench env`: steps per second of the navigation env at a 10 Hz action rate.

1. One env (``cgsim/Navigate-v0`` on ``dead_end``, velocity actions drawn uniformly with a
   fixed seed, reset when an episode ends), ``STEPS`` steps a run: steps per second of process
   CPU time (the one-core rate, steady under other load) and of wall time. Target: >= 300 steps/s
   on one core. Beside it, where a step's CPU time goes: the scans (sensor + context update), the
   observations, and the rest (50 physics + controller steps and the env's loop); and, hovering
   at the start, that rest against the same physics + controller steps run alone: the loop's own
   cost.
2. Two envs in a ``gymnasium.vector.AsyncVectorEnv`` (worker processes, shared-memory
   observations), after a warm-up: env steps per second of wall time, against one env's wall
   rate measured just before; then the same with cgsim's own vector env
   (:class:`cgsim.envs.vector.NavigateVectorEnv`: env 0 in the main process, the other in a
   worker; the worker's CPU time is the part in the worker only). Target: >= 1.8x on two free
   cores. On a shared machine the wall ratio is bounded by the cores the other work leaves; the
   workers' own CPU time per env step (Linux: from /proc) says what the vector env costs apart
   from that. Last, the target's measurement: one env and cgsim's vector env run in turn,
   repeat by repeat, and the median of the per-repeat ratios (``vector_cgsim_interleaved``).
"""

from __future__ import annotations

import functools
import os
import statistics
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from cgsim.control.se3 import Se3Controller
from cgsim.envs import ENV_ID
from cgsim.envs.navigate import NavigateEnv
from cgsim.sim.drone import DroneSim
from cgsim.sim.scene import build_model
from cgsim.types import Setpoint
from cgsim.world.presets import load_world

WORLD = "dead_end"
STEPS = 2000
"""Env steps per run (200 s of flight at 10 Hz)."""
TARGET_STEPS_PER_S = 300
TARGET_VECTOR_SPEEDUP = 1.8


def _actions(n: int, dims: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (n, dims)).astype(np.float32)


class _TimedEnv(NavigateEnv):
    """The env with the CPU time of its scans (sensor + context update) and observations kept."""

    scan_s = observe_s = 0.0

    def _scan(self) -> None:
        c0 = time.process_time()
        super()._scan()
        self.scan_s += time.process_time() - c0

    def _observation(self) -> dict[str, np.ndarray]:
        c0 = time.process_time()
        obs = super()._observation()
        self.observe_s += time.process_time() - c0
        return obs


def _runs(env: _TimedEnv, actions: np.ndarray, repeats: int) -> dict:
    """Medians over repeats of one run of ``actions`` (resets when an episode ends): CPU s,
    wall s, scan CPU s, observation CPU s, and the episodes ended."""
    runs = []
    for r in range(repeats):
        env.reset(seed=r)
        env.scan_s = env.observe_s = 0.0
        episodes = 0
        c0, w0 = time.process_time(), time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
                episodes += 1
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        runs.append((cpu, wall, env.scan_s, env.observe_s, episodes))
    names = ("cpu", "wall", "scan", "observe", "episodes")
    return {name: statistics.median(r[i] for r in runs) for i, name in enumerate(names)}


def _one_env(repeats: int) -> tuple[dict, float]:
    env = _TimedEnv(WORLD)
    env.reset(seed=0)
    flown = _runs(env, _actions(STEPS, 2, 0), repeats)
    us = {k: 1e6 * v / STEPS for k, v in flown.items() if k != "episodes"}
    loop = _loop_cost(env, repeats)
    env.close()
    wall_rate = 1e6 / us["wall"]
    out = {
        "steps_per_s_cpu": round(1e6 / us["cpu"]),
        "steps_per_s_wall": round(wall_rate),
        "episodes_per_run": flown["episodes"],
        "step_us_cpu": round(us["cpu"], 1),
        "scan_context_us_per_step": round(us["scan"], 1),
        "observation_us_per_step": round(us["observe"], 1),
        "physics_control_loop_us_per_step": round(us["cpu"] - us["scan"] - us["observe"], 1),
        **loop,
        "over_target": round(1e6 / us["cpu"] / TARGET_STEPS_PER_S, 2),
    }
    return out, wall_rate


def _loop_cost(env: _TimedEnv, repeats: int) -> dict:
    """Hovering at the start: one env step's physics, control and loop (its CPU time less its
    scans and observation) against the same physics + control steps run alone, interleaved."""
    world = load_world(WORLD)
    model = build_model(world)
    sim = DroneSim(model, seed=0, motor_noise_std_n=1e-4)
    control = Se3Controller(sim.params).motor_thrusts
    state, hover, thrust = sim.state_view(), Setpoint(world.start_w.copy()), np.zeros(4)
    per_action = round(env.config.control_period_s / float(model.opt.timestep))
    n = STEPS // 4
    hover_actions = np.zeros((n, 2), np.float32)
    in_env, alone = [], []
    for _ in range(repeats):
        run = _runs(env, hover_actions, 1)
        in_env.append((run["cpu"] - run["scan"] - run["observe"]) / n)
        sim.reset(world.start_w)
        c0 = time.process_time()
        for _ in range(n * per_action):
            control(state, hover, thrust)
            sim.step(thrust)
            sim.in_collision()
        alone.append((time.process_time() - c0) / n)
    env_us, alone_us = 1e6 * statistics.median(in_env), 1e6 * statistics.median(alone)
    return {
        "physics_steps_per_env_step": per_action,
        "hover_physics_control_loop_us_per_step": round(env_us, 1),
        "hover_physics_control_alone_us_per_step": round(alone_us, 1),
        "env_loop_overhead_us_per_step": round(env_us - alone_us, 1),
    }


def _cpu_s(pid: int) -> float | None:
    """CPU seconds (user + system) of a live process, from /proc (None where there is none)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def _vector(repeats: int, n_envs: int = 2, own: bool = False) -> dict:
    envs: Any  # reset takes one seed per env (gymnasium's VectorEnv types a single seed)
    if own:  # cgsim's vector env: env 0 in this process, the other in a worker
        envs = gym.make_vec(
            ENV_ID, num_envs=n_envs, vectorization_mode="vector_entry_point", worlds=WORLD
        )
    else:
        envs = gym.vector.AsyncVectorEnv(
            [functools.partial(gym.make, ENV_ID, worlds=WORLD) for _ in range(n_envs)]
        )
    try:
        n = STEPS // n_envs
        actions = _actions(n, 2 * n_envs, 1).reshape(n, n_envs, 2)
        envs.reset(seed=list(range(n_envs)))
        for a in actions[:20]:  # warm-up: imports, first scenes, pipes
            envs.step(a)
        pids = [p.pid for p in getattr(envs, "processes", getattr(envs, "_processes", []))]
        wall: list[float] = []
        worker_cpu: list[float] = []
        main_cpu: list[float] = []
        for r in range(repeats):
            envs.reset(seed=[r * n_envs + i for i in range(n_envs)])
            before = [_cpu_s(p) for p in pids]
            w0, c0 = time.perf_counter(), time.process_time()
            for a in actions:
                envs.step(a)
            wall.append(n * n_envs / (time.perf_counter() - w0))
            main_cpu.append(1e6 * (time.process_time() - c0) / n)
            after = [_cpu_s(p) for p in pids]
            pairs = [(a, b) for a, b in zip(before, after, strict=True) if a is not None and b]
            if pids and len(pairs) == len(pids):
                spent = sum(b - a for a, b in pairs)
                worker_cpu.append(1e6 * spent / (n * n_envs))
    finally:
        envs.close()
    out: dict = {
        "n_envs": n_envs,
        "env_steps_per_s_wall": round(statistics.median(wall)),
        "main_cpu_us_per_vector_step": round(statistics.median(main_cpu), 1),
    }
    if worker_cpu:
        out["worker_cpu_us_per_env_step"] = round(statistics.median(worker_cpu), 1)
    return out


def _interleaved_speedup(repeats: int, n_envs: int = 2) -> dict:
    """cgsim's vector env against one env, run by run in turn (one env, then the vector env, in
    each repeat), so that a shared machine's drift hits both alike: the median of the per-repeat
    ratios of env steps per second of wall time."""
    one = _TimedEnv(WORLD)
    envs: Any = gym.make_vec(
        ENV_ID, num_envs=n_envs, vectorization_mode="vector_entry_point", worlds=WORLD
    )
    try:
        n = STEPS // n_envs
        single = _actions(STEPS, 2, 0)
        batched = _actions(n, 2 * n_envs, 1).reshape(n, n_envs, 2)
        envs.reset(seed=list(range(n_envs)))
        for a in batched[:20]:  # warm-up: imports, first scenes, pipes
            envs.step(a)
        ratios, one_rates, vector_rates = [], [], []
        for r in range(repeats):
            one_rate = STEPS / _runs(one, single, 1)["wall"]
            envs.reset(seed=[r * n_envs + i for i in range(n_envs)])
            w0 = time.perf_counter()
            for a in batched:
                envs.step(a)
            vector_rate = n * n_envs / (time.perf_counter() - w0)
            one_rates.append(one_rate)
            vector_rates.append(vector_rate)
            ratios.append(vector_rate / one_rate)
    finally:
        envs.close()
        one.close()
    return {
        "one_env_steps_per_s_wall": [round(v) for v in one_rates],
        "vector_env_steps_per_s_wall": [round(v) for v in vector_rates],
        "speedups": [round(v, 2) for v in ratios],
        "median_speedup": round(statistics.median(ratios), 2),
    }


def run(repeats: int = 5) -> dict:
    """JSON-ready medians over ``repeats`` runs (see module docstring)."""
    out: dict = {
        "world": WORLD,
        "action_rate_hz": 10,
        "steps_per_run": STEPS,
        "repeats": repeats,
        "cpu_count": os.cpu_count(),
        "load_avg_1m_before": round(os.getloadavg()[0], 2),
        "target_steps_per_s_per_core": TARGET_STEPS_PER_S,
        "target_vector_speedup": TARGET_VECTOR_SPEEDUP,
    }
    one, one_wall = _one_env(repeats)
    out["one_env"] = one
    out["vector"] = vec = _vector(repeats)
    out["vector_speedup_wall"] = round(vec["env_steps_per_s_wall"] / one_wall, 2)
    out["vector_cgsim"] = own = _vector(repeats, own=True)
    out["vector_cgsim_speedup_wall"] = round(own["env_steps_per_s_wall"] / one_wall, 2)
    out["vector_cgsim_interleaved"] = _interleaved_speedup(repeats)
    return out
