"""What the ITBR guidance leaves for logs and plots: one replan's record, one flight's totals."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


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
    rrt_method: str
    """'direct', 'reused', 'rrt*', 'grid' (RRT* missed, the grid search found it; with
    ``rrt.grid_check`` also: RRT*'s path was longer),
    'predicted_free' (no path on the belief map; found with predicted obstacles free),
    'look' (through predicted obstacles: cheaper to go and see them than to detour round them,
    ``rrt.look_ratio``), 'shorter' (found with predicted obstacles free, crosses none, and is
    shorter than the reused belief path),
    'fallback' (goal not connected: the straight link) or 'rest'."""
    recovery: str = ""
    """The watchdog recovery in force ('fresh', 'relax', 'back_out'), '' normally."""
    safety: str = ""
    """'' if the executed plan passed the fcl check, else what replaced it: 'mean' or 'hold'
    (a braking stop); 'escape' or 'escape_mean' when the drone, stalled, was already nearer a
    certain obstacle than its radius and that plan never comes nearer (holding would not end)."""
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
