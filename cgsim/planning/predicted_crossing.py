"""Which predicted obstacles the context-generative planner keeps as walls, and which it may cross.

RRT* plans round every obstacle of the planning map; the paper's rule frees predicted cells only
when no path exists at all. So one small predicted blob in a street cuts the street, and the drone
flies round the block (on ``street_blocks`` with part of the map revealed, cg flew 58-121 m where
cn flew 30 m) for a prediction it could check by flying on a few metres. This module generalises
the rule by cost: a grid search in which every metre flown through a predicted obstacle (or within
the planner's inflation of one) costs ``crossing_cost`` extra metres finds whether going through is
cheaper than going round; the predicted obstacles that cheapest path crosses are freed until the
next prediction. A large ``crossing_cost`` keeps every predicted wall a thin detour could avoid; a
thick predicted block, or a wall whose way round is short, stays. Observed obstacles are never
crossed. The cost is paid once per prediction (about once a second), not per replan.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from cgsim.planning.grid_search import cell_path


def crossed_predictions(
    observed_obstacles: np.ndarray,
    predicted_obstacles: np.ndarray,
    resolution_m: float,
    inflation_m: float,
    start_yx: tuple[int, int],
    goal_yx: tuple[int, int],
    crossing_cost: float,
) -> np.ndarray:
    """(H, W) bool: the predicted obstacle cells to plan as free, i.e. the 8-connected predicted
    components that the cheapest start-goal path crosses (none when no path avoids the observed
    obstacles; the planner's own no-path fallback covers that case).

    Path cost: metres, times ``1 + crossing_cost`` for cells within ``inflation_m`` of a predicted
    obstacle; cells within ``inflation_m`` of an observed obstacle are impassable (start and goal
    cells excepted, as the planner carves its start)."""
    blocked = _within(observed_obstacles, resolution_m, inflation_m)
    near_predicted = _within(predicted_obstacles, resolution_m, inflation_m)
    passable = ~blocked
    passable[start_yx] = passable[goal_yx] = True
    cost = np.where(near_predicted, 1.0 + crossing_cost, 1.0)
    path = cell_path(passable, start_yx, goal_yx, cell_cost=cost)
    freed = np.zeros_like(predicted_obstacles, dtype=bool)
    if path is None:
        return freed
    crossing = path[near_predicted[path[:, 0], path[:, 1]]]
    if len(crossing) == 0:
        return freed
    labels, _ = ndimage.label(predicted_obstacles, structure=np.ones((3, 3), bool))
    # the predicted obstacle nearest each crossing cell names the component being crossed
    _, (iy, ix) = ndimage.distance_transform_edt(~predicted_obstacles, return_indices=True)
    nearest = iy[crossing[:, 0], crossing[:, 1]], ix[crossing[:, 0], crossing[:, 1]]
    crossed = np.unique(labels[nearest])
    return np.isin(labels, crossed[crossed > 0])


def _within(mask: np.ndarray, resolution_m: float, radius_m: float) -> np.ndarray:
    if not mask.any():
        return np.zeros_like(mask, dtype=bool)
    return ndimage.distance_transform_edt(~mask) * resolution_m <= radius_m
