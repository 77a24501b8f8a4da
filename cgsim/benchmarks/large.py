"""`cgsim bench large`: whole ``cn`` flights on large planning grids, on one core.

A large grid flies slower than a small one wherever a replan still passes over
all of it (the float32 planning layers, the context's layers, the caches' comparisons) or an
update's window grows with the free space (the RRT* clearance). The cases:

- two open halls of 5 cm cells, 1000 x 1000 (50 m) and 2000 x 2000 (100 m): border walls and
  one 4 m wall between start and goal, about 9 s of flight;
- the largest house plan of the real-map suite, ``heldout_house_854a08a4376d`` (1089 x 1331
  cells, 75 s of flight; skipped, with the reason, without the shared maps), flown by ``cn``
  whole and by ``cg`` for its first ``CG_FLIGHT_S`` seconds (predictions, the belief over the
  whole map, and a second search with the predicted walls free at every replan).

Each case is flown ``repeats`` times (seeded: the same flight each time); the figure is flight
time over the median CPU time (``time.process_time``). No target: the README tracks these, and
resampling a map (``map.resample_m``) is the remedy for a grid finer than the planner needs.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from typing import Any

import numpy as np

from cgsim.errors import CgsimError
from cgsim.planning.config import load_planner_config
from cgsim.planning.itbr import ItbrGuidance
from cgsim.run.episode import EpisodeConfig, run_episode
from cgsim.world.grid import OccupancyMap
from cgsim.world.spec import World

PLANNER = "cn"
CG_FLIGHT_S = 20.0
HALL_CELL_M = 0.05
HALL_SIZES = (1000, 2000)
HOUSE = "heldout_house_854a08a4376d"
"""The real-map suite's largest grid (``real_maps`` study)."""


def hall_world(n_cells: int) -> World:
    """An open n x n hall of 5 cm cells with 2-cell border walls and one wall (4 m long, 30 cm
    thick, 1 m east of the centre) across the straight line from start (3 m west of the centre)
    to goal (4 m east)."""
    occ = np.zeros((n_cells, n_cells), dtype=bool)
    occ[:2, :] = occ[-2:, :] = occ[:, :2] = occ[:, -2:] = True
    c = n_cells // 2
    half_wall, thick = round(2.0 / HALL_CELL_M), round(0.3 / HALL_CELL_M)
    east = round(1.0 / HALL_CELL_M)
    occ[c - half_wall : c + half_wall, c + east : c + east + thick] = True
    name = f"hall_{n_cells}"
    centre_m = c * HALL_CELL_M
    return World(
        name=name,
        map=OccupancyMap(occ, HALL_CELL_M, (0.0, 0.0), name),
        start_xy=(centre_m - 3.0, centre_m),
        goal_xy=(centre_m + 4.0, centre_m),
        family="hall",
    )


def _house_world() -> World:
    from cgsim.experiments.config import load_sweep_config
    from cgsim.world.build import build_world

    specs = {spec.name: spec for spec in load_sweep_config("real_maps").worlds}
    return build_world(specs[HOUSE])


def _fly(world: World, repeats: int, planner: str = PLANNER) -> dict[str, Any]:
    cfg = load_planner_config(planner)
    cpu, result = [], None
    for _ in range(repeats):
        guidance = ItbrGuidance(cfg)
        cpu0 = time.process_time()
        result = run_episode(world, guidance, EpisodeConfig(seed=0), planner_name=planner)
        cpu.append(time.process_time() - cpu0)
    assert result is not None  # repeats >= 1
    cpu_s = statistics.median(cpu)
    h, w = world.map.shape
    return {
        "world": world.name,
        "planner": planner,
        "cells": [h, w],
        "resolution_m": world.map.resolution_m,
        "outcome": result.outcome.value,
        "flight_time_s": round(result.flight_time_s, 3),
        "replans": result.n_replans,
        "cpu_s": round(cpu_s, 3),
        "real_time_factor": round(result.flight_time_s / max(cpu_s, 1e-9), 2),
    }


def run(repeats: int = 3) -> dict:
    cases = [_fly(hall_world(n), repeats) for n in HALL_SIZES]
    out: dict[str, Any] = {"seed": 0, "repeats": repeats}
    try:
        house = _house_world()
    except CgsimError as exc:  # the shared maps folder is absent
        out["house_skipped"] = str(exc)
    else:
        cases.append(_fly(house, repeats))
        first = dataclasses.replace(house, time_limit_s=CG_FLIGHT_S)
        cases.append(_fly(first, repeats, planner="cg"))
    out["flights"] = cases
    return out
