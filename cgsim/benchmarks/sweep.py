"""Sweep throughput: episodes per minute with 1 and 2 local workers, and the speed-up.

The episodes are 12 real flights of the default world (`dead_end`, CN planner, seeds 0-11;
~28 s of flight each: episodes as a study flies them, so that the pool's per-episode
overhead weighs as much as it does in a real sweep). Two
numbers per worker count: steady state (from a warm pool: every worker started and imported
the flight stack) and end to end (pool start-up included, as a user's sweep sees it).
Target: steady-state speed-up >= 1.7x with 2 workers on 2 free cores.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

from cgsim.experiments.config import parse_sweep_config
from cgsim.experiments.episodes import plan_episodes
from cgsim.experiments.runner import run_local

WORLD = "dead_end"
N_EPISODES = 12
PLANNER = "cn"


def _specs(root: Path):
    config = parse_sweep_config(
        {
            "name": "bench",
            "planners": [PLANNER],
            "seeds": N_EPISODES,
            "worlds": [{"preset": WORLD}],
        },
        str(root / "bench.toml"),
    )
    return plan_episodes(config)


def _one(specs, workers: int) -> tuple[float, float, int, float]:
    """(steady-state episodes/min, end-to-end episodes/min, errors, median episode wall s)."""
    t0 = time.perf_counter()
    ready = []
    rows = list(run_local(specs, workers, on_ready=lambda: ready.append(time.perf_counter())))
    t1 = time.perf_counter()
    errors = sum(r["status"] == "error" for r in rows)
    episode_s = statistics.median(r["wall_time_s"] for r in rows)
    return 60 * len(rows) / (t1 - ready[0]), 60 * len(rows) / (t1 - t0), errors, episode_s


def run(repeats: int = 1) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        specs = _specs(Path(tmp))
        out: dict = {
            "episodes_per_run": len(specs),
            "planner": PLANNER,
            "repeats": repeats,
            "cpu_count": os.cpu_count(),
            "load_avg_1m_before": round(os.getloadavg()[0], 2),
        }
        for workers in (1, 2):
            runs = [_one(specs, workers) for _ in range(repeats)]
            out[f"episodes_per_min_{workers}w"] = round(statistics.median(r[0] for r in runs), 2)
            out[f"episodes_per_min_{workers}w_end_to_end"] = round(
                statistics.median(r[1] for r in runs), 2
            )
            out[f"errors_{workers}w"] = sum(r[2] for r in runs)
            # rising per-episode wall time with more workers means the cores are contended
            out[f"episode_wall_s_{workers}w"] = round(statistics.median(r[3] for r in runs), 3)
    out["speedup_2w_vs_1w"] = round(out["episodes_per_min_2w"] / out["episodes_per_min_1w"], 3)
    out["speedup_2w_vs_1w_end_to_end"] = round(
        out["episodes_per_min_2w_end_to_end"] / out["episodes_per_min_1w_end_to_end"], 3
    )
    out["target_speedup"] = 1.7
    return out
