"""Results rows as ``cgsim.experiments.worker.run_episode_row`` writes them, for the tests of the
readers (reports, tables, row checks) that need no flights."""

from __future__ import annotations

from typing import Any


def flown_row(
    planner: str,
    seed: int,
    path_m: float | None = None,
    time_s: float | None = None,
    spl: float = 0.9,
    world: str = "small_dead_end",
) -> dict[str, Any]:
    """A successful episode of ``planner`` (path 10 + seed m and 11 + seed s unless given)."""
    return {
        "version": 1,
        "key": f"{world}|{planner}|seed={seed}|ic=0|0123abcd",
        "config": {
            "study": "demo",
            "world": world,
            "world_spec": {"name": world, "family": "dead_end", "time_limit_s": 30.0},
            "planner": planner,
            "seed": seed,
            "initial_context_fraction": 0.0,
            "sensor": "planar_360",
            "family": "dead_end",
        },
        "status": "ok",
        "outcome": "goal",
        "summary": {
            "world": world,
            "planner": planner,
            "seed": seed,
            "success": True,
            "outcome": "goal",
            "path_length_m": 10.0 + seed if path_m is None else path_m,
            "flight_time_s": 11.0 + seed if time_s is None else time_s,
            "explored_area_m2": 100.0,
            "min_clearance_m": 0.4,
            "final_dist_to_goal_m": 0.2,
            "shortest_path_m": 9.0,
            "shortest_path_reason": None,
            "spl": spl,
            "n_replans": 100,
            "n_guidance_warnings": 0,
            "ess_median": 18.0,
            "m_acc_unobserved": 0.98,
            "m_acc_map": 0.99,
            "wall_time_s": 1.0,
            "real_time_factor": 10.0,
        },
        "series": {"t_s": [0.0, 1.0], "dist_to_goal_m": [9.0, 8.0], "n_eff": [0.0, 0.5]},
        "flown_path_xy": [[2.0, 6.0], [10.0, 6.0]],
        "log": None,
        "error": None,
        "host": "test",
        "pid": 1,
        "wall_time_s": 1.0,
        "finished_at": "2025-01-01T00:00:00",
    }
