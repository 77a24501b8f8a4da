"""`cgsim bench suite`: whole ``cn`` flights over the real-map navigation suite, on one core.

Every case of the ``real_maps`` study (city tiles, room tiles, house plans; seed 0) is flown
once in this process, one after another: MuJoCo at 500 Hz, ray-cast sensing, context mapping,
ITBR at 10 Hz. The figure is the real-time factor, flight time over CPU time
(``time.process_time``, which a shared machine's other processes do not inflate), reported as
its distribution over the cases (overall and per family); target: median >= 10x. ``repeats``
does not apply: the spread over the suite's cases is the measurement.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from cgsim.errors import CgsimError
from cgsim.experiments.config import load_sweep_config
from cgsim.planning.config import load_planner_config
from cgsim.planning.itbr import ItbrGuidance
from cgsim.run.episode import EpisodeConfig, run_episode
from cgsim.world.build import build_world

STUDY = "real_maps"
PLANNER = "cn"
TARGET_REAL_TIME_FACTOR = 10.0
QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)


def _distribution(values: list[float]) -> dict[str, Any]:
    a = np.asarray(values, dtype=float)
    out: dict[str, Any] = {"n": len(values)}
    if not len(a):
        return out
    out.update({f"p{round(q * 100)}": round(float(np.quantile(a, q)), 2) for q in QUANTILES})
    out.update(min=round(float(a.min()), 2), max=round(float(a.max()), 2))
    return out


def fly_case(spec) -> dict[str, Any]:
    """One seeded ``cn`` flight of a suite case: its outcome, flight time, CPU time and factor."""
    world = build_world(spec)
    guidance = ItbrGuidance(load_planner_config(PLANNER))
    cpu0 = time.process_time()
    result = run_episode(world, guidance, EpisodeConfig(seed=0), planner_name=PLANNER)
    cpu_s = time.process_time() - cpu0
    return {
        "world": spec.name,
        "family": spec.family,
        "outcome": result.outcome.value,
        "flight_time_s": round(result.flight_time_s, 3),
        "cpu_s": round(cpu_s, 3),
        "real_time_factor": round(result.flight_time_s / max(cpu_s, 1e-9), 2),
    }


def run(repeats: int = 1) -> dict:
    """Fly every case once (``repeats`` is not used: see the module docstring)."""
    try:
        study = load_sweep_config(STUDY)
        specs = list(study.worlds)
        cases = [fly_case(spec) for spec in specs]
    except CgsimError as exc:  # the shared maps folder is absent
        return {"skipped": str(exc)}
    factors = [c["real_time_factor"] for c in cases]
    families = sorted({c["family"] for c in cases})
    median = statistics.median(factors)
    return {
        "study": STUDY,
        "planner": PLANNER,
        "seed": 0,
        "cases": len(cases),
        "successes": sum(c["outcome"] == "goal" for c in cases),
        "measure": "flight time / CPU time (one core)",
        "real_time_factor": _distribution(factors),
        "real_time_factor_median": median,
        "target_real_time_factor": TARGET_REAL_TIME_FACTOR,
        "median_ratio_to_target": round(median / TARGET_REAL_TIME_FACTOR, 3),
        "per_family": {
            f: _distribution([c["real_time_factor"] for c in cases if c["family"] == f])
            for f in families
        },
        "flights": cases,
    }
