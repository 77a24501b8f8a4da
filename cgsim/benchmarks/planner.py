"""`cgsim bench planner`: the ITBR core and one mean-path replan on a real city map.

- ``itbr_update``: sample L=100 action sequences (H=30) from Q_t, score and weight them
  (``ItbrGuidance.sample_and_weight``); target <= 2 ms median.
- ``replan``: RRT* (fresh tree, the preset's time budget) + B-spline optimisation + timing on the
  256 x 256-cell ``berlin_crop`` world (a generated 256 x 256 street map when its file is absent),
  over 5 seeded start/goal pairs that no straight line joins; target <= 60 ms median.
  ``grid_check_ms``: the grid search that checks each solve (``rrt.grid_check``), bounded by the
  solve's path length as in flight, beside ``grid_check_unbounded_ms``, the same search unbounded.
- ``full_update``: a whole ``ItbrGuidance.update`` (oracle map, fresh RRT*, sampling, fcl check).
- ``flight``: whole closed-loop ``cn`` flights (MuJoCo, sensing, mapping, ITBR at 10 Hz, control
  at 500 Hz) on ``dead_end`` and ``dead_end_deep``, seed 0: flight time, wall and CPU time, the
  real-time factor (flight time over CPU time, and over wall time) and the planner's time per
  stage; target >= 10x real time. CPU time (``time.process_time``) is the figure to compare on
  a shared machine, where wall time also counts other processes' turns.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from typing import Any

import numpy as np

from cgsim.errors import CgsimError
from cgsim.mapping.context import ContextMap
from cgsim.mapping.observation import Observation
from cgsim.planning.bspline import smooth_path, time_parametrise
from cgsim.planning.config import load_planner_config
from cgsim.planning.itbr import ItbrGuidance
from cgsim.planning.providers import OracleProvider
from cgsim.planning.reward import EvaluationMap
from cgsim.planning.rrt import GridPlanner, path_length_m
from cgsim.types import Beams2D, DroneState
from cgsim.world.spec import World

TARGET_ITBR_MS = 2.0
TARGET_REPLAN_MS = 60.0
TARGET_REAL_TIME_FACTOR = 10.0
FLIGHT_WORLDS = ("dead_end", "dead_end_deep")
FLIGHT_PLANNER = "cn"
ITBR_CALLS = 50
N_PAIRS = 5


def bench_world() -> World:
    """``berlin_crop`` if its map file is there, else a generated 256 x 256-cell street map."""
    try:
        from cgsim.world.presets import load_world

        return load_world("berlin_crop")
    except (CgsimError, ImportError, FileNotFoundError):
        from scipy.ndimage import distance_transform_edt

        from cgsim.world.generators import generate

        m = generate("street_blocks", 0, size_m=25.6, resolution_m=0.1)
        free = np.argwhere(distance_transform_edt(~m.occupied) * m.resolution_m > 1.0)
        a, b = m.cell_to_world(free[[0, -1]][:, ::-1])
        return World("street_blocks(seed 0, 256 cells)", m, tuple(a), tuple(b), family="street")


def _guidance(world: World) -> tuple[ItbrGuidance, Observation, DroneState]:
    cfg = load_planner_config("oracle")
    cfg = dataclasses.replace(cfg, rrt=dataclasses.replace(cfg.rrt, reuse_valid_path=False))
    guidance = ItbrGuidance(cfg, OracleProvider())
    guidance.reset(world, np.random.default_rng(0))
    obs = Observation(ContextMap.like(world.map), Beams2D.empty(np.asarray(world.start_xy)))
    state = DroneState(world.start_w, np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3))
    return guidance, obs, state


def _itbr_core_ms(world: World, repeats: int) -> float:
    guidance, obs, state = _guidance(world)
    guidance.update(0.0, state, obs)  # a real mean trajectory to sample around
    plan = guidance.last_plan
    assert plan is not None
    evaluation = EvaluationMap.from_planning_map(guidance.provider.planning_map(obs, world))
    start, goal = np.asarray(world.start_xy, float), np.asarray(world.goal_xy, float)
    mean_xy = plan.mean_traj_w[:, :2]
    linked = np.zeros(len(mean_xy), bool)
    per_call = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(ITBR_CALLS):
            guidance.sample_and_weight(start, np.zeros(2), goal, mean_xy, linked, evaluation)
        per_call.append((time.perf_counter() - t0) / ITBR_CALLS * 1e3)
    return statistics.median(per_call)


def _query_pairs(world: World, evaluation: EvaluationMap, inflation_m: float, n: int) -> list:
    """``n`` seeded (start, goal) pairs >= 10 m apart, joined through the inflated free space
    but not by a straight line (so every replan needs the tree)."""
    from scipy import ndimage

    m = world.map
    valid = evaluation.distance_m >= inflation_m
    labels, _ = ndimage.label(valid)
    roomy = np.argwhere(evaluation.distance_m >= 0.5)[:, ::-1]  # (ix, iy)
    rng = np.random.default_rng(0)
    probe = GridPlanner(
        m.occupied, evaluation.frame, inflation_m, np.zeros(2), np.zeros(2), evaluation.distance_m
    )
    pairs = []
    for _ in range(10000):
        a, b = roomy[rng.choice(len(roomy), 2, replace=False)]
        if labels[a[1], a[0]] != labels[b[1], b[0]]:
            continue
        s, g = m.cell_to_world(a), m.cell_to_world(b)
        if np.linalg.norm(g - s) < 10.0 or probe.segment_free(s[0], s[1], g[0], g[1]):
            continue
        pairs.append((s, g))
        if len(pairs) == n:
            break
    return pairs


def _replan(world: World, repeats: int) -> dict:
    cfg = load_planner_config("oracle")
    pm = OracleProvider()
    pm.reset(world)
    planning_map = pm.planning_map(None, world)  # type: ignore[arg-type]  # oracle ignores it
    evaluation = EvaluationMap.from_planning_map(planning_map)
    inflation = cfg.safety.drone_radius_m + cfg.rrt.inflation_margin_m
    pairs = _query_pairs(world, evaluation, inflation, N_PAIRS)
    times, rrt_times, found, ratios, methods = [], [], [], [], set()
    check_ms: dict[str, list[float]] = {"bounded": [], "unbounded": []}
    for rep in range(repeats):
        for k, (start, goal) in enumerate(pairs):
            t0 = time.perf_counter()
            grid = GridPlanner(
                planning_map.occupied(),
                evaluation.frame,
                inflation,
                start,
                goal,
                evaluation.distance_m,
            )
            mean = grid.plan(
                cfg.rrt.time_budget_s,
                cfg.rrt.range_m,
                cfg.rrt.goal_bias,
                iterations=cfg.rrt.iterations,
                seed=1 + rep * len(pairs) + k,
                k_nearest=cfg.rrt.k_nearest,
                grid_search=cfg.rrt.grid_search,
                grid_check=cfg.rrt.grid_check,
            )
            smooth = smooth_path(
                mean.path_xy, mean.reachable, evaluation.distance_m, evaluation.frame, cfg.bspline
            )
            time_parametrise(
                smooth.curve_xy,
                cfg.sampler.dt_s,
                cfg.sampler.horizon_steps,
                cfg.limits.speed_max_m_s,
                cfg.limits.accel_max_m_s2,
            )
            times.append((time.perf_counter() - t0) * 1e3)
            rrt_times.append(mean.time_s * 1e3)
            found.append(mean.found)
            methods.add(mean.method)
            length = np.sum(np.linalg.norm(np.diff(smooth.curve_xy, axis=0), axis=1))
            ratios.append(float(length / np.linalg.norm(goal - start)))
            # the grid check alone, bounded by the mean path's length as after a solve, and not
            for kind, bound in (("bounded", path_length_m(mean.path_xy)), ("unbounded", None)):
                t0 = time.perf_counter()
                grid.grid_path(bound)
                check_ms[kind].append((time.perf_counter() - t0) * 1e3)
    return {
        "replan_ms": round(statistics.median(times), 2),
        "replan_max_ms": round(max(times), 2),
        "rrt_ms": round(statistics.median(rrt_times), 2),
        "rrt_iterations": cfg.rrt.iterations,
        "rrt_time_cap_ms": cfg.rrt.time_budget_s * 1e3,
        "query_pairs": len(pairs),
        "rrt_found_fraction": round(float(np.mean(found)), 3),
        "methods": sorted(methods),
        "path_to_straight_line_ratio": round(statistics.median(ratios), 3),
        "grid_check_ms": round(statistics.median(check_ms["bounded"]), 2),
        "grid_check_unbounded_ms": round(statistics.median(check_ms["unbounded"]), 2),
    }


def _full_update_ms(world: World, repeats: int) -> float:
    guidance, obs, state = _guidance(world)
    times = []
    for i in range(repeats):
        t0 = time.perf_counter()
        guidance.update(0.1 * i, state, obs)
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def _flight(world_name: str, repeats: int) -> dict:
    """``repeats`` identical seeded ``cn`` flights on ``world_name``; medians of their timings."""
    from cgsim.run.episode import EpisodeConfig, run_episode
    from cgsim.world.presets import load_world

    world = load_world(world_name)
    cfg = load_planner_config(FLIGHT_PLANNER)
    rows: list[dict[str, Any]] = []
    for _ in range(repeats):
        guidance = ItbrGuidance(cfg)
        cpu0 = time.process_time()
        result = run_episode(world, guidance, EpisodeConfig(seed=0), planner_name=cfg.name)
        cpu_s = time.process_time() - cpu0
        st = guidance.stats
        rows.append(
            {
                "cpu_s": cpu_s,
                "wall_s": result.wall_time_s,
                "planner_s": st.total_time_s,
                "stages": dict(st.stage_time_s),
                "result": result,
            }
        )
    result = rows[0]["result"]  # seeded: every repeat flies the same flight
    med = {k: statistics.median(r[k] for r in rows) for k in ("cpu_s", "wall_s", "planner_s")}
    stages = {
        k: statistics.median(r["stages"].get(k, 0.0) for r in rows) for k in rows[0]["stages"]
    }
    n = max(1, result.n_replans)
    return {
        "outcome": result.outcome.value,
        "flight_time_s": round(result.flight_time_s, 2),
        "path_length_m": round(result.path_length_m, 2),
        "replans": result.n_replans,
        "cpu_time_s": round(med["cpu_s"], 3),
        "wall_time_s": round(med["wall_s"], 3),
        "real_time_factor_cpu": round(result.flight_time_s / max(med["cpu_s"], 1e-9), 2),
        "real_time_factor_wall": round(result.flight_time_s / max(med["wall_s"], 1e-9), 2),
        "real_time_factor_ratio_to_target": round(
            result.flight_time_s / max(med["cpu_s"], 1e-9) / TARGET_REAL_TIME_FACTOR, 3
        ),
        "planner_wall_s": round(med["planner_s"], 3),
        "planner_share_of_wall": round(med["planner_s"] / max(med["wall_s"], 1e-9), 3),
        "planner_ms_per_replan": round(med["planner_s"] / n * 1e3, 3),
        "stage_ms_per_replan": {k: round(v / n * 1e3, 3) for k, v in stages.items()},
        "stage_share_of_planner": {
            k: round(v / max(med["planner_s"], 1e-9), 3) for k, v in stages.items()
        },
    }


def flight(repeats: int = 3) -> dict:
    """The ``flight`` entry: one row per world of :data:`FLIGHT_WORLDS`."""
    return {
        "planner": FLIGHT_PLANNER,
        "seed": 0,
        "repeats": repeats,
        "target_real_time_factor": TARGET_REAL_TIME_FACTOR,
        **{name: _flight(name, repeats) for name in FLIGHT_WORLDS},
    }


def run(repeats: int = 5) -> dict:
    """Medians over ``repeats`` (JSON-ready)."""
    world = bench_world()
    itbr_ms = _itbr_core_ms(world, repeats)
    replan = _replan(world, repeats)
    full_ms = _full_update_ms(world, repeats)
    return {
        "world": world.name,
        "map_cells": list(world.map.shape),
        "resolution_m": world.map.resolution_m,
        "repeats": repeats,
        "itbr_update_ms": round(itbr_ms, 3),
        "itbr_update_target_ms": TARGET_ITBR_MS,
        "itbr_update_ratio_to_target": round(itbr_ms / TARGET_ITBR_MS, 3),
        "num_samples": 100,
        "horizon_steps": 30,
        **replan,
        "replan_target_ms": TARGET_REPLAN_MS,
        "replan_ratio_to_target": round(replan["replan_ms"] / TARGET_REPLAN_MS, 3),
        "full_update_ms": round(full_ms, 2),
        "flight": flight(repeats),
    }
