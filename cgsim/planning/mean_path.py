"""The mean path of each replan: which grid is searched, which earlier path warm-starts it,
and which of the paths found the samples are drawn round.

The belief map's search comes first; with ``rrt.look_ratio`` a second search with the predicted
obstacles free may win when going to look at a predicted wall is cheaper than detouring round it
(``rrt.look_odds``); when the goal is not connected on the belief map, the search with predicted
obstacles free is the paper's fallback. Each search is warm-started from its own latest path.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cgsim.planning.config import ItbrConfig, LookOdds
from cgsim.planning.field_cache import FieldCache, with_start_carved
from cgsim.planning.maps import PlanningMap
from cgsim.planning.recovery import ActiveRecovery
from cgsim.planning.reward import EvaluationMap
from cgsim.planning.rrt import (
    GridPlanner,
    MeanPath,
    PathMethod,
    cells_within,
    first_blocked,
    path_length_m,
)
from cgsim.planning.watchdog import Recovery
from cgsim.types import GridFrame

MAX_WALL_P = 0.99
"""``look_odds = "reliability"``: P(right) of a predicted wall is capped below 1 (finite odds)."""
WALL_STRETCH_M = 1.0
"""``look_odds = "reliability"``: how far along the blocked path the wall in its way is read
(through a wall and the inflation on both sides)."""


class MeanPathPlanner:
    """One flight's mean-path searches, with the latest paths they warm-start from."""

    def __init__(self, config: ItbrConfig, fields: FieldCache):
        """``fields``: the planning map's field cache (the replan's evaluation map reads it too)."""
        self.config = config
        self._fields = fields
        self._free_fields = FieldCache(obstacle_cap_m=config.obstacle_distance_horizon_m)
        """The fields of the belief map with its predicted obstacles free (a second search)."""
        self._prev_mean: MeanPath | None = None
        self._prev_belief: MeanPath | None = None
        """With ``rrt.look_ratio``: the latest path on the belief map (flown or not)."""
        self._prev_free: MeanPath | None = None
        """The latest path planned with predicted obstacles free (going to look, or the
        fallback when the belief map has no path)."""

    def reset(self) -> None:
        """Start a new flight: no earlier path, no cached fields."""
        self._prev_mean = self._prev_belief = self._prev_free = None
        self._fields.clear()
        self._free_fields.clear()

    def forget(self) -> None:
        """Drop the path flown so far, so the next search starts afresh (a recovery)."""
        self._prev_mean = None

    def plan(
        self,
        pm: PlanningMap,
        evaluation: EvaluationMap,
        start_xy: np.ndarray,
        goal_xy: np.ndarray,
        rng: np.random.Generator,
        recovery: ActiveRecovery | None = None,
    ) -> MeanPath:
        """RRT* (or the direct line, the reused path, the grid search) on the belief map; when
        the goal is not connected there and the map holds predicted (uncertain) obstacles, the
        same search with them free (the paper's fallback: they earn the minimal reward in J).
        ``rng`` gives the search's seed (one draw per replan); ``recovery``: the watchdog's
        recovery in force, if any."""
        cfg = self.config
        relaxed = recovery is not None and recovery.kind == Recovery.RELAX
        margin = cfg.watchdog.relaxed_margin_m if relaxed else cfg.rrt.inflation_margin_m
        inflation = cfg.safety.drone_radius_m + margin
        occupied = pm.occupied(cfg.rrt.occupied_threshold)
        frame = evaluation.frame
        iterations = cfg.rrt.iterations
        if recovery is not None and recovery.kind == Recovery.FRESH:
            iterations = int(round(iterations * cfg.watchdog.fresh_iterations_factor))
        seed = int(rng.integers(1, 2**31 - 1))  # drawn every replan: reproducible
        if relaxed:
            grid = GridPlanner(occupied, frame, inflation, start_xy, goal_xy)
        else:
            base = self._fields.inflated(occupied, evaluation.distance_m, frame, inflation, goal_xy)
            grid = GridPlanner(
                occupied,
                frame,
                inflation,
                start_xy,
                goal_xy,
                inflated=with_start_carved(base, frame, inflation, start_xy),
            )
        reuse = cfg.rrt.reuse_valid_path and recovery is None
        looking = cfg.rrt.look_ratio > 0 and recovery is None
        # when looking, the flown path may cross predicted walls: warm-start each search from
        # its own latest path, not from the one flown
        previous = (self._prev_belief if looking else self._prev_mean) if reuse else None
        mean = self._solve(grid, previous, iterations, seed)
        self._prev_belief = mean
        certain = pm.certain(occupied)  # predicted (uncertain) obstacles free
        if looking and mean.found and mean.method != PathMethod.DIRECT:
            free_grid = (
                grid
                if np.array_equal(certain, occupied)
                else self._free_grid(certain, frame, inflation, start_xy, goal_xy)
            )
            look = self._solve(free_grid, self._prev_free if reuse else None, iterations, seed)
            self._prev_free = look
            predicted = occupied & ~certain
            mean = self._go_and_look(mean, look, grid, predicted, pm.reliability, inflation)
        if mean.method == PathMethod.FALLBACK:
            if (certain != occupied).any():
                free_grid = self._free_grid(certain, frame, inflation, start_xy, goal_xy)
                # warm-started like every other search: a path drawn afresh at each replan
                # wanders from one to the next, and the drone flies the wandering
                previous_free = self._prev_free if reuse else None
                alternative = self._solve(free_grid, previous_free, iterations, seed)
                self._prev_free = alternative
                if alternative.found:
                    mean = dataclasses.replace(alternative, method=PathMethod.PREDICTED_FREE)
        self._prev_mean = mean
        return mean

    def _free_grid(
        self,
        certain: np.ndarray,
        frame: GridFrame,
        inflation_m: float,
        start_xy: np.ndarray,
        goal_xy: np.ndarray,
    ) -> GridPlanner:
        """The search grid of the certain obstacles only (predicted ones free), its fields kept
        by their own cache: the same grid as ``GridPlanner(certain, ...)`` builds itself."""
        inflated = self._free_fields.certain_inflated(
            certain, frame, inflation_m, (np.asarray(start_xy, float), np.asarray(goal_xy, float))
        )
        return GridPlanner(certain, frame, inflation_m, start_xy, goal_xy, inflated=inflated)

    def _go_and_look(
        self,
        belief: MeanPath,
        look: MeanPath,
        belief_grid: GridPlanner,
        predicted: np.ndarray,
        reliability: np.ndarray,
        inflation_m: float,
    ) -> MeanPath:
        """``look`` (planned with predicted obstacles free) instead of ``belief`` when it is
        shorter and either crosses no predicted obstacle or saves more than ``look_ratio`` x the
        odds of the wall in its way x the round trip to the first predicted obstacle it meets
        (see ``RrtConfig.look_ratio``, ``look_odds``). ``predicted``: the predicted obstacle
        cells; ``reliability``: the planning map's; ``inflation_m``: the grids' inflation."""
        if not look.found:
            return belief
        saved = path_length_m(belief.path_xy) - path_length_m(look.path_xy)
        if saved <= 0:
            return belief
        blocked = first_blocked(look.path_xy, belief_grid, WALL_STRETCH_M)
        if blocked is None:
            return dataclasses.replace(look, method=PathMethod.SHORTER)
        to_blocked, stretch = blocked
        ratio = self.config.rrt.look_ratio
        if self.config.rrt.look_odds == LookOdds.RELIABILITY:
            # the predicted cells that block the path there: within the inflation of its blocked
            # stretch (the first blocked point alone touches only the wall's fringe, where fewer
            # samples agree)
            radius = inflation_m + belief_grid.frame.resolution_m
            wall = cells_within(belief_grid.frame, stretch, radius) & predicted
            if wall.any():
                p_right = min(2.0 * float(reliability[wall].mean()), MAX_WALL_P)
                ratio *= p_right / (1.0 - p_right)
        if saved > ratio * 2.0 * to_blocked:
            return dataclasses.replace(look, method=PathMethod.LOOK)
        return belief

    def _solve(
        self, grid: GridPlanner, previous: MeanPath | None, iterations: int, seed: int
    ) -> MeanPath:
        rrt = self.config.rrt
        return grid.plan(
            rrt.time_budget_s,
            rrt.range_m,
            rrt.goal_bias,
            previous,
            iterations=iterations,
            seed=seed,
            k_nearest=rrt.k_nearest,
            grid_search=rrt.grid_search,
            grid_check=rrt.grid_check,
        )
