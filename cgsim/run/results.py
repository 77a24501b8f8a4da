"""What one flight leaves: its outcome, its per-scan series and its result with the summary.

Plain data, apart from the loop that fills it (``cgsim.run.episode``), so readers of results
(sweeps, checks, the API) need nothing of the simulator.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from cgsim.mapping.context import ContextMap


class Outcome(StrEnum):
    GOAL = "goal"
    """Reached within the goal tolerance (at once when the start already is)."""
    COLLISION = "collision"
    TIMEOUT = "timeout"
    UNREACHABLE = "unreachable"
    """The true map has no path from start to goal for the drone's radius: not flown."""


@dataclass
class EpisodeSeries:
    """Per-scan time series for later analysis and plots."""

    t_s: list[float] = field(default_factory=list)
    dist_to_goal_m: list[float] = field(default_factory=list)
    explored_area_m2: list[float] = field(default_factory=list)
    n_eff: list[float] = field(default_factory=list)
    m_acc_unobserved: list[float] = field(default_factory=list)
    m_acc_map: list[float] = field(default_factory=list)
    replan_t_s: list[float] = field(default_factory=list)
    """Times of the replans that weighed samples (a series of its own: the replan rate)."""
    ess: list[float] = field(default_factory=list)
    """Effective sample size 1 / sum w^2 of each of those replans' importance weights."""

    def add(
        self,
        t_s: float,
        *,
        dist_to_goal_m: float,
        explored_area_m2: float,
        n_eff: float,
        m_acc_unobserved: float,
        m_acc_map: float,
    ) -> None:
        """Append one scan's values."""
        self.t_s.append(t_s)
        self.dist_to_goal_m.append(dist_to_goal_m)
        self.explored_area_m2.append(explored_area_m2)
        self.n_eff.append(n_eff)
        self.m_acc_unobserved.append(m_acc_unobserved)
        self.m_acc_map.append(m_acc_map)

    def add_replan(self, t_s: float, ess: float) -> None:
        """Append one replan's effective sample size."""
        self.replan_t_s.append(t_s)
        self.ess.append(ess)


@dataclass
class EpisodeResult:
    world: str
    planner: str
    seed: int
    outcome: Outcome
    path_length_m: float
    flight_time_s: float
    explored_area_m2: float
    min_clearance_m: float
    final_dist_to_goal_m: float
    shortest_path_m: float
    spl: float
    n_replans: int
    wall_time_s: float
    series: EpisodeSeries
    flown_path_w: np.ndarray  # (N, 3) at the state-log rate
    n_guidance_warnings: int = 0
    """Warnings the guidance raised (e.g. progress-watchdog firings; the log has each text)."""
    context: ContextMap | None = None
    """The context map at the end of the flight (everything observed)."""

    @property
    def success(self) -> bool:
        return self.outcome is Outcome.GOAL

    def summary(self) -> dict[str, Any]:
        """The one-line JSON summary (no per-step series); every value is finite or None.

        ``shortest_path_m`` is None when the goal is unreachable, and ``shortest_path_reason``
        then says why ("unreachable"; None otherwise). ``min_clearance_m`` is the least distance
        from the flown path to an obstacle or the map edge (the simulator walls the map in),
        counting the start. A start within the goal tolerance of the goal succeeds at once with
        path 0, shortest path 0 and SPL 1.0 (nothing to fly, nothing wasted). The m_acc values
        are None when no scan was taken (an episode that ended before flying).
        """
        reachable = math.isfinite(self.shortest_path_m)
        return {
            "world": self.world,
            "planner": self.planner,
            "seed": self.seed,
            "success": self.success,
            "outcome": self.outcome.value,
            "path_length_m": round(self.path_length_m, 4),
            "flight_time_s": round(self.flight_time_s, 4),
            "explored_area_m2": round(self.explored_area_m2, 3),
            "min_clearance_m": _finite(self.min_clearance_m, 4),
            "final_dist_to_goal_m": round(self.final_dist_to_goal_m, 4),
            "shortest_path_m": round(self.shortest_path_m, 4) if reachable else None,
            "shortest_path_reason": None if reachable else Outcome.UNREACHABLE.value,
            "spl": round(self.spl, 4),
            "n_replans": self.n_replans,
            "n_guidance_warnings": self.n_guidance_warnings,
            "ess_median": (
                round(float(np.median(self.series.ess)), 3) if self.series.ess else None
            ),
            "wall_time_s": round(self.wall_time_s, 3),
            "real_time_factor": round(self.flight_time_s / max(self.wall_time_s, 1e-9), 2),
            "m_acc_unobserved": _last(self.series.m_acc_unobserved),
            "m_acc_map": _last(self.series.m_acc_map),
        }

    def series_dict(self) -> dict[str, list[float]]:
        return asdict(self.series)


def _last(values: list[float]) -> float | None:
    return _finite(values[-1], 4) if values else None


def _finite(value: float, digits: int) -> float | None:
    """``value`` rounded, or None when it is NaN or infinite (the summary is strict JSON)."""
    return round(value, digits) if math.isfinite(value) else None
