"""Sensing speed: one 360-beam 4 m MuJoCo scan, its context-map integration, and the grid ray cast.

World: the ``berlin_crop`` preset (a 256 x 256-cell crop of a real city map, hundreds of boxes),
or, where the shared maps are absent, a generated 256 x 256-cell street map. Each figure is the
per-scan median over ``repeats`` passes over ``N_POSES`` fixed free poses (seeded), one core;
``*_cpu_ms`` is process CPU time, which a busy machine inflates less than wall time.
"""

from __future__ import annotations

import statistics
import time

import mujoco
import numpy as np
from scipy.ndimage import distance_transform_edt

from cgsim.errors import CgsimError
from cgsim.mapping.context import ContextMap
from cgsim.mapping.raycast import raycast_grid
from cgsim.sim import constants as C
from cgsim.sim.range_sensor import PLANAR_360, RangeSensor, Scan
from cgsim.sim.scene import build_model
from cgsim.world.extrude import OBSTACLE_GEOM_GROUP
from cgsim.world.spec import World

N_POSES = 20
TARGET_SCAN_MS = 1.0
TARGET_INTEGRATE_MS = 1.0
CLEARANCE_M = 0.3


def bench_world() -> World:
    """``berlin_crop`` if its map file is there, else a generated street map of 256 x 256 cells."""
    try:
        from cgsim.world.presets import load_world

        return load_world("berlin_crop")
    except (CgsimError, ImportError, FileNotFoundError):
        from cgsim.world.generators import generate

        m = generate("street_blocks", 0, size_m=51.2)
        free = np.argwhere(distance_transform_edt(~m.occupied) * m.resolution_m > 1.0)
        a, b = m.cell_to_world(free[[0, -1]][:, ::-1])
        return World("street_blocks(seed 0, 256 cells)", m, tuple(a), tuple(b), family="street")


def _poses(world: World, rng: np.random.Generator) -> np.ndarray:
    """(N_POSES, 3) positions at flight altitude with CLEARANCE_M to the nearest obstacle."""
    m = world.map
    clear = distance_transform_edt(~m.occupied) * m.resolution_m > CLEARANCE_M
    cells = np.argwhere(clear)[:, ::-1]
    xy = m.cell_to_world(cells[rng.choice(len(cells), N_POSES, replace=False)])
    return np.column_stack([xy, np.full(N_POSES, world.altitude_m)])


def _per_call_ms(fn, items: list, repeats: int) -> tuple[float, float]:
    """Median over repeats of the mean wall and CPU time of ``fn(item)`` over items, ms."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for item in items:
            fn(item)
        wall.append((time.perf_counter() - t0) / len(items) * 1e3)
        cpu.append((time.process_time() - c0) / len(items) * 1e3)
    return statistics.median(wall), statistics.median(cpu)


def run(repeats: int = 5) -> dict:
    world = bench_world()
    model = build_model(world)
    data = mujoco.MjData(model)
    sensor = RangeSensor(model, PLANAR_360)
    rng = np.random.default_rng(0)
    poses = _poses(world, rng)
    qadr = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, C.DRONE_FREEJOINT)]
    yaws = rng.uniform(-np.pi, np.pi, N_POSES)

    def place(i: int) -> None:
        data.qpos[qadr : qadr + 3] = poses[i]
        data.qpos[qadr + 3 : qadr + 7] = [np.cos(yaws[i] / 2), 0.0, 0.0, np.sin(yaws[i] / 2)]
        mujoco.mj_kinematics(model, data)

    # MuJoCo scan: placing the body is not timed (a flight has the pose already)
    wall, cpu = [], []
    scans: list[Scan] = []
    for _ in range(repeats):
        t_wall = t_cpu = 0.0
        scans = []
        for i in range(N_POSES):
            place(i)
            t0, c0 = time.perf_counter(), time.process_time()
            scans.append(sensor.scan(data, rng))
            t_wall += time.perf_counter() - t0
            t_cpu += time.process_time() - c0
        wall.append(t_wall / N_POSES * 1e3)
        cpu.append(t_cpu / N_POSES * 1e3)
    scan_ms, scan_cpu_ms = statistics.median(wall), statistics.median(cpu)

    beams = [s.to_beams2d() for s in scans]
    project_ms, _ = _per_call_ms(lambda s: s.to_beams2d(), scans, repeats)
    integrate_ms, integrate_cpu_ms = _per_call_ms(
        ContextMap.like(world.map).integrate, beams, repeats
    )
    # the same scans on 0.2 m cells over the same area (the resolution the target is set for)
    m = world.map
    coarse = ContextMap((m.shape[0] // 2, m.shape[1] // 2), 2 * m.resolution_m, m.origin_xy)
    integrate_02_ms, _ = _per_call_ms(coarse.integrate, beams, repeats)
    angles = [np.arctan2(s.dirs_w[:, 1], s.dirs_w[:, 0]) for s in scans]
    ray_items = list(zip(poses[:, :2], angles, strict=True))
    raycast_ms, raycast_cpu_ms = _per_call_ms(
        lambda it: raycast_grid(world.map, it[0], it[1], PLANAR_360.max_range_m), ray_items, repeats
    )
    n_obstacles = int(np.count_nonzero(model.geom_group == OBSTACLE_GEOM_GROUP))
    return {
        "world": world.name,
        "map_cells": list(world.map.shape),
        "resolution_m": world.map.resolution_m,
        "obstacle_geoms": n_obstacles,
        "n_beams": sensor.n_beams,
        "max_range_m": PLANAR_360.max_range_m,
        "poses": N_POSES,
        "repeats": repeats,
        "hit_fraction": float(np.mean([s.hit.mean() for s in scans])),
        "scan_ms": round(scan_ms, 4),
        "scan_cpu_ms": round(scan_cpu_ms, 4),
        "scan_target_ms": TARGET_SCAN_MS,
        "scan_ratio_to_target": round(scan_ms / TARGET_SCAN_MS, 3),
        "project_to_2d_ms": round(project_ms, 4),
        "context_integrate_ms": round(integrate_ms, 4),
        "context_integrate_cpu_ms": round(integrate_cpu_ms, 4),
        "context_integrate_0p2m_cells_ms": round(integrate_02_ms, 4),
        "context_integrate_target_ms": TARGET_INTEGRATE_MS,
        "context_integrate_0p2m_ratio_to_target": round(integrate_02_ms / TARGET_INTEGRATE_MS, 3),
        "raycast_grid_ms": round(raycast_ms, 4),
        "raycast_grid_cpu_ms": round(raycast_cpu_ms, 4),
        "raycast_grid_to_mujoco_ratio": round(raycast_ms / scan_ms, 3),
    }
