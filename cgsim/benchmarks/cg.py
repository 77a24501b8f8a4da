"""Context-generative planner speed: is a whole ``cg`` flight (fused belief, and with route
consensus) at least 3x faster than real time on one CPU thread, and one prediction window (K = 4)
at most 200 ms?

Parts (medians over ``repeats``):
- ``cg_flight``: a full closed-loop flight (MuJoCo physics at 500 Hz, scans, ITBR at 10 Hz with
  the diffusion predictor re-predicting on its cadence) of the ``cg`` preset on ``dead_end``,
  seed 0: flight time, wall and CPU time, real-time factor by wall time and by CPU time (the
  one to read on a shared machine; target >= 3), number of predictions and mean time per
  prediction, planner time;
- ``cg_consensus_flight``: the same with the ``cg_consensus`` preset (route consensus over the
  samples, 8 sampler steps), with its number of decisions and mean time per decision;
- ``cn_flight``: the same flight with the context-neutral preset, for the cost of prediction;
- ``prediction``: one 64x64 window with K = 4 on the context seen from a few scans, with the
  ``cg`` preset's provider options (window, K, sampler steps; target <= 200 ms).

Torch and BLAS run on one thread (as in a sweep worker, and fair on 2 shared cores).
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

WORLD = "dead_end"
SEED = 0
THREADS = 1
TARGET_REAL_TIME_FACTOR = 3.0
TARGET_PREDICTION_S = 0.2


def _flight(planner: str) -> dict[str, Any]:
    from cgsim.planning import ItbrGuidance, load_planner_config
    from cgsim.planning.cg_provider import ContextGenerativeProvider
    from cgsim.run.episode import EpisodeConfig, run_episode
    from cgsim.world.presets import load_world

    world = load_world(WORLD)
    guidance = ItbrGuidance(load_planner_config(planner))
    cpu0 = time.process_time()
    result = run_episode(world, guidance, EpisodeConfig(seed=SEED), planner_name=planner)
    cpu_s = time.process_time() - cpu0
    from cgsim.planning.consensus import ConsensusBelief

    provider = guidance.provider
    cg = provider if isinstance(provider, ContextGenerativeProvider) else None
    consensus = cg.belief if cg and isinstance(cg.belief, ConsensusBelief) else None
    decisions = consensus.n_decisions if consensus else 0
    return {
        "outcome": result.outcome.value,
        "flight_time_s": result.flight_time_s,
        "wall_s": result.wall_time_s,
        "cpu_s": cpu_s,
        "real_time_factor": result.flight_time_s / max(result.wall_time_s, 1e-9),
        "real_time_factor_cpu": result.flight_time_s / max(cpu_s, 1e-9),
        "planner_s": guidance.stats.total_time_s,
        "n_predictions": cg.n_predictions if cg else 0,
        "prediction_s_mean": cg.mean_prediction_time_s() if cg else 0.0,
        "path_length_m": result.path_length_m,
        "n_decisions": decisions,
        "decision_s_mean": consensus.decision_time_s / decisions
        if consensus and decisions
        else 0.0,
    }


def _median_of(runs: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {"outcomes": [r["outcome"] for r in runs]}
    for key in runs[0]:
        if key != "outcome":
            out[key] = round(statistics.median(r[key] for r in runs), 4)
    return out


def _prediction(repeats: int) -> dict[str, Any]:
    from cgsim.mapping.context import ContextMap
    from cgsim.mapping.raycast import raycast_grid
    from cgsim.planning import load_planner_config
    from cgsim.planning.cg_provider import make_cg_provider, prediction_windows
    from cgsim.world.presets import load_world

    world = load_world(WORLD)
    ctx = ContextMap.like(world.map)
    angles = np.linspace(0.0, 2 * np.pi, 360, endpoint=False)
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    for x in np.arange(3.0, 9.1, 1.0):
        o = np.array([x, world.start_xy[1]])
        r, hit = raycast_grid(world.map, o, angles, 4.0)
        ctx.integrate_beams(o, o + r[:, None] * dirs, hit)
    # the preset's window, K and sampler steps, and the predictor its flights use
    provider = make_cg_provider(**load_planner_config("cg").provider_options)
    cfg, predictor = provider.config, provider.predictor
    (region,) = prediction_windows(ctx, o, np.asarray(world.goal_xy), cfg)
    rng = np.random.default_rng(0)
    predictor.predict(ctx, region, cfg.k, rng)  # warm-up (first call allocates)
    times = []
    for _ in range(max(3, repeats)):
        t0 = time.perf_counter()
        predictor.predict(ctx, region, cfg.k, rng)
        times.append(time.perf_counter() - t0)
    return {
        "window_m": cfg.window_m,
        "k": cfg.k,
        "predictor_options": cfg.predictor_options,
        "median_s": round(statistics.median(times), 4),
        "max_s": round(max(times), 4),
    }


def run(repeats: int = 3) -> dict[str, Any]:
    """JSON-ready speed figures of ``cg`` flights (see the module docstring)."""
    import torch

    torch.set_num_threads(THREADS)
    cg = _median_of([_flight("cg") for _ in range(repeats)])
    consensus = _median_of([_flight("cg_consensus") for _ in range(repeats)])
    cn = _median_of([_flight("cn") for _ in range(repeats)])
    return {
        "world": WORLD,
        "seed": SEED,
        "repeats": repeats,
        "threads": THREADS,
        "cg_flight": cg,
        "cg_consensus_flight": consensus,
        "cn_flight": cn,
        "prediction": _prediction(repeats),
        "target_real_time_factor": TARGET_REAL_TIME_FACTOR,
        "ratio_real_time_factor_to_target": round(
            cg["real_time_factor_cpu"] / TARGET_REAL_TIME_FACTOR, 3
        ),
        "consensus_ratio_real_time_factor_to_target": round(
            consensus["real_time_factor_cpu"] / TARGET_REAL_TIME_FACTOR, 3
        ),
        "target_prediction_s": TARGET_PREDICTION_S,
        "cg_wall_over_cn_wall": round(cg["wall_s"] / max(cn["wall_s"], 1e-9), 3),
    }
