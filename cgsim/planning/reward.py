"""The one-step reward and the return J of every sampled trajectory, in one array expression.

r_k = w_p * progress - w_c * rel * clearance_penalty - w_d * deviation - w_s * smoothness, where
the clearance penalty's safe distance is capped near the goal at the goal's own clearance
(``bspline.GoalClearance``), except:
- a step closer than the drone radius to an obstacle gets rel * collision + (1 - rel) * minimal,
  where rel is the reliability of the nearest obstacle cell: a certain obstacle collides, an
  unreliable (predicted) one only earns the minimal reward and stays passable;
- after a collision with a certain obstacle (rel >= 0.5) every later step gets ``collision``;
- steps where the mean follows the straight link RRT* could not reach get the minimal reward.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cgsim.planning.bspline import GoalClearance
from cgsim.planning.config import RewardConfig
from cgsim.planning.field_cache import FieldCache
from cgsim.planning.maps import PlanningMap
from cgsim.types import GridFrame


@dataclass
class EvaluationMap:
    """The fields the reward reads, built once per replan from the planning map."""

    frame: GridFrame
    distance_m: np.ndarray  # (H, W) float32: centre distance to the nearest obstacle cell, m
    obstacle_reliability: np.ndarray  # (H, W) float32: reliability of that nearest obstacle

    @classmethod
    def from_planning_map(
        cls, pm: PlanningMap, threshold: float = 0.5, cache: FieldCache | None = None
    ) -> EvaluationMap:
        """The fields of ``pm``'s obstacles (occupancy >= ``threshold``); with ``cache`` the
        distance transform is reused while the obstacles are unchanged."""
        frame, dist_m, rel = (cache or FieldCache()).obstacle_fields(pm, threshold)
        return cls(frame, dist_m, rel)


def trajectory_returns(
    positions: np.ndarray,
    actions: np.ndarray,
    mean_positions: np.ndarray,
    start_xy: np.ndarray,
    start_vel_xy: np.ndarray,
    goal_xy: np.ndarray,
    linked: np.ndarray,
    evaluation: EvaluationMap,
    cfg: RewardConfig,
    drone_radius_m: float,
    speed_max_m_s: float,
    dt_s: float,
) -> np.ndarray:
    """Returns J (L,) of trajectories ``positions`` (L, H, 2) driven by ``actions`` (L, H, 2).

    ``mean_positions`` (H, 2) is the mean rollout, ``linked`` (H,) marks its unreached steps.
    Points off the map collide with certainty.
    """
    frame = evaluation.frame
    h, w = frame.shape
    ox, oy = frame.origin_xy
    res = frame.resolution_m
    x, y = positions[..., 0], positions[..., 1]
    inside = (x >= ox) & (x < ox + w * res) & (y >= oy) & (y < oy + h * res)
    ix = np.clip(((x - ox) / res).astype(np.intp), 0, w - 1)
    iy = np.clip(((y - oy) / res).astype(np.intp), 0, h - 1)
    flat = iy * w + ix
    d = np.where(inside, evaluation.distance_m.ravel()[flat], 0.0)
    rel = np.where(inside, evaluation.obstacle_reliability.ravel()[flat], 1.0)

    gx, gy = float(goal_xy[0]), float(goal_xy[1])
    dist_goal = np.hypot(x - gx, y - gy)  # (L, H)
    dist_prev = np.empty_like(dist_goal)
    dist_prev[:, 0] = np.hypot(start_xy[0] - gx, start_xy[1] - gy)
    dist_prev[:, 1:] = dist_goal[:, :-1]
    progress = (dist_prev - dist_goal) / (speed_max_m_s * dt_s)
    span = cfg.safe_distance_m - drone_radius_m
    # near the goal ask no more clearance than the goal has (bspline.GoalClearance)
    goal = GoalClearance.at(goal_xy, evaluation.distance_m, frame)
    safe = goal.cap(cfg.safe_distance_m, x, y)
    clear_pen = np.clip((safe - d) / span, 0.0, 1.0) ** 2
    dev = positions - mean_positions[None]
    deviation = (dev[..., 0] ** 2 + dev[..., 1] ** 2) / cfg.deviation_scale_m**2
    du = np.empty_like(actions)
    du[:, 0] = actions[:, 0] - start_vel_xy
    du[:, 1:] = actions[:, 1:] - actions[:, :-1]
    smooth = (du[..., 0] ** 2 + du[..., 1] ** 2) / speed_max_m_s**2

    r = (
        cfg.progress * progress
        - cfg.clearance * rel * clear_pen
        - cfg.deviation * deviation
        - cfg.smoothness * smooth
    )
    r = np.where(linked[None, :], cfg.minimal, r)
    colliding = d < drone_radius_m
    r = np.where(colliding, rel * cfg.collision + (1.0 - rel) * cfg.minimal, r)
    dead = np.logical_or.accumulate(colliding & (rel >= 0.5), axis=1)
    r = np.where(dead, cfg.collision, r)
    return r.sum(axis=1)
