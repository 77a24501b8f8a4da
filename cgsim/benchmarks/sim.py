"""Simulator speed: steps/s of physics alone and physics + SE(3) controller at 500 Hz.

Scenes: the empty scene (models/crazyflie/scene.xml) and the default world (preset ``dead_end``).
Each figure is the median over ``repeats`` runs of ``STEPS`` steps of hover at the start (one
core, no threads).
"""

from __future__ import annotations

import statistics
import time

import mujoco
import numpy as np

from cgsim.control.reference import figure_eight
from cgsim.control.se3 import Se3Controller
from cgsim.sim.drone import DroneSim
from cgsim.sim.scene import build_model
from cgsim.types import Setpoint
from cgsim.world.presets import load_world

STEPS = 20_000  # 40 s of flight at 500 Hz
TARGET_STEPS_PER_S = 25_000
"""Physics + controller target (50x real time at 500 Hz)."""
NOISE_N = 0.002


def _rate(fn, n: int, repeats: int) -> float:
    """Median steps/s of ``fn(n)`` over repeats, by this process's CPU time (the loop is
    single-threaded, so this is the one-core rate even when other jobs share the cores)."""
    rates = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn(n)
        rates.append(n / (time.process_time() - t0))
    return statistics.median(rates)


def _measure_scene(model: mujoco.MjModel, start_w: np.ndarray, repeats: int) -> dict:
    sim = DroneSim(model, seed=0, motor_noise_std_n=NOISE_N)
    ctl = Se3Controller(sim.params)
    hover = Setpoint(np.asarray(start_w, float).copy())
    fig8 = figure_eight(np.asarray(start_w, float), half_width_m=1.0, peak_speed_m_s=1.0)
    state = sim.state_view()
    cmd = np.full(4, sim.params.hover_thrust_n)
    out = np.zeros(4)
    data = sim.data

    def raw(n: int) -> None:
        sim.reset(start_w)
        for _ in range(n):
            mujoco.mj_step(model, data)

    def physics(n: int) -> None:
        sim.reset(start_w)
        for _ in range(n):
            sim.step(cmd)

    def with_controller(n: int) -> None:
        sim.reset(start_w)
        for _ in range(n):
            ctl.motor_thrusts(state, hover, out)
            sim.step(out)

    def with_reference_and_contacts(n: int) -> None:
        sim.reset(start_w)
        for _ in range(n):
            ctl.motor_thrusts(state, fig8.sample(data.time), out)
            sim.step(out)
            sim.in_collision()

    dt = float(model.opt.timestep)
    rates = {
        "mj_step_only": _rate(raw, STEPS, repeats),
        "physics": _rate(physics, STEPS, repeats),
        "physics_controller": _rate(with_controller, STEPS, repeats),
        "physics_controller_reference_contacts": _rate(with_reference_and_contacts, STEPS, repeats),
    }
    out_d: dict = {"ngeom": int(model.ngeom)}
    for k, v in rates.items():
        out_d[f"{k}_steps_per_s"] = round(v)
        out_d[f"{k}_realtime_factor"] = round(v * dt, 1)
    out_d["controller_over_target"] = round(rates["physics_controller"] / TARGET_STEPS_PER_S, 2)
    out_d["controller_overhead_us_per_step"] = round(
        1e6 * (1 / rates["physics_controller"] - 1 / rates["physics"]), 2
    )
    return out_d


def run(repeats: int = 5) -> dict:
    """JSON-ready medians over ``repeats`` runs (see module docstring)."""
    world = load_world("dead_end")
    empty = build_model()
    world_model = build_model(world)
    return {
        "timer": "process CPU time",
        "steps_per_run": STEPS,
        "repeats": repeats,
        "physics_rate_hz": round(1.0 / float(empty.opt.timestep)),
        "target_physics_controller_steps_per_s": TARGET_STEPS_PER_S,
        "mujoco_version": mujoco.__version__,
        "empty_scene": _measure_scene(empty, np.array([0.0, 0.0, 1.0]), repeats),
        "world": {"name": world.name, **_measure_scene(world_model, world.start_w, repeats)},
    }
