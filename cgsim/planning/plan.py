"""What the ITBR guidance leaves for logs and plots: one replan's record, one flight's totals."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cgsim.planning.config import SafetyAction
from cgsim.planning.rrt import PathMethod
from cgsim.planning.watchdog import Recovery


@dataclass
class ItbrPlan:
    """One replan, for logs and plots (all positions world frame, metres, at flight altitude)."""

    t_s: float
    mean_path_w: np.ndarray  # (M, 3) smoothed mean path to the goal, ~0.2 m spacing
    rrt_path_w: np.ndarray  # (P, 3) RRT* vertices (with the fallback link, if any)
    mean_traj_w: np.ndarray  # (H, 3) the mean path timed over the horizon
    samples_w: np.ndarray  # (L, H, 3) sampled trajectories
    returns: np.ndarray  # (L,) J
    weights: np.ndarray  # (L,) normalised importance weights
    executed_w: np.ndarray  # (H, 3) the executed (weighted-mean) trajectory
    rrt_found: bool
    rrt_method: PathMethod
    """How the mean path was found."""
    recovery: Recovery | str = ""
    """The watchdog recovery in force, '' normally."""
    safety: SafetyAction = SafetyAction.EXECUTED
    """``EXECUTED`` ('') if the executed plan passed the fcl check, else what replaced it."""
    mean_collides: bool = False
    ess: float = 0.0
    """Effective sample size 1 / sum w^2."""
    beta: float = 0.0
    """The inverse temperature the weights used (``sampler.beta``, or the ESS-matched one)."""
    timings: dict[str, float] = field(default_factory=dict)
    """Seconds per stage: map, rrt, bspline, sample (sample + score + weight), fcl, total."""


@dataclass
class ItbrStats:
    """One flight's totals over the guidance's replans (times: wall clock, seconds)."""

    n_replans: int = 0
    total_time_s: float = 0.0
    max_update_s: float = 0.0
    stage_time_s: dict[str, float] = field(default_factory=dict)
    n_rrt_fallbacks: int = 0
    """Replans whose mean path was the fallback link or found with predicted obstacles free."""
    n_safety_fallbacks: int = 0
    """Replans whose executed plan the safety check replaced (``ItbrPlan.safety``)."""
    n_watchdog: int = 0
    """Firings of the progress watchdog."""
