"""How often the predicted walls that stood in the way of a shorter path turned out real.

The look rule (``rrt.look_ratio``) weighs going to see a predicted wall against detouring round
it, at odds P(right) / P(wrong) for that wall. With ``rrt.look_odds`` those odds are measured on
the map being flown: each time a path planned with predicted walls free is blocked on the belief
map, the predicted cells round its first blocked point are the walls that stood in its way; once
the drone observes such a cell it is judged, right when an observed obstacle lies within
``tolerance_m`` of it (a wall drawn a cell or two off still closes the same gap), wrong
otherwise.

Only those walls count, not every predicted cell the drone comes to see: walls continued along a
building face the drone is sensing are nearly always right, and counting them made the odds
~8 in a courtyard whose one deciding wall was wrong (docs/cg.md). Cells are weighed by area, so
the prior (``prior_m2`` right and as much wrong: even odds until walls are judged) means the same
at any map resolution.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from cgsim.types import GridFrame


class LookOdds:
    """Per-flight tally of the walls that stood in the way, judged as the drone observes them."""

    def __init__(self, frame: GridFrame, prior_m2: float, tolerance_m: float):
        self.frame = frame
        self.cell_m2 = float(frame.resolution_m) ** 2
        self.prior_m2 = float(prior_m2)
        self.tolerance_cells = int(np.ceil(tolerance_m / frame.resolution_m - 1e-9))
        self.pending = np.zeros(frame.shape, bool)
        """Predicted cells that stood in the way and are not observed yet."""
        self.right_m2 = 0.0
        self.wrong_m2 = 0.0

    def stood_in_way(self, point_xy: np.ndarray, radius_m: float, predicted: np.ndarray) -> None:
        """Mark the ``predicted`` (H, W bool: unobserved obstacle) cells whose centres lie within
        ``radius_m`` of ``point_xy`` (where a path was blocked) to be judged once observed."""
        res = self.frame.resolution_m
        ix, iy = self.frame.world_to_cell(np.asarray(point_xy, float))
        n = int(np.ceil(radius_m / res)) + 1
        h, w = self.frame.shape
        r0, r1, c0, c1 = max(iy - n, 0), min(iy + n + 1, h), max(ix - n, 0), min(ix + n + 1, w)
        if r0 >= r1 or c0 >= c1:
            return
        rows, cols = np.mgrid[r0:r1, c0:c1]
        centres = self.frame.cell_to_world(np.stack([cols, rows], axis=-1))
        near = np.hypot(*(centres - np.asarray(point_xy, float)).transpose(2, 0, 1)) <= radius_m
        self.pending[r0:r1, c0:c1] |= near & predicted[r0:r1, c0:c1]

    def judge(self, known: np.ndarray, occupied: np.ndarray) -> None:
        """Judge the pending cells now ``known`` (H, W bool) against the observed obstacles
        ``occupied`` (H, W bool); each cell is judged once."""
        judged = self.pending & known
        rows, cols = np.nonzero(judged)
        if rows.size == 0:
            return
        self.pending &= ~judged
        t = self.tolerance_cells
        # dilate only the box round the judged cells: a replan judges a handful at most
        r0, r1 = max(int(rows.min()) - t, 0), int(rows.max()) + t + 1
        c0, c1 = max(int(cols.min()) - t, 0), int(cols.max()) + t + 1
        near = occupied[r0:r1, c0:c1]
        if t > 0:
            near = ndimage.binary_dilation(near, np.ones((2 * t + 1, 2 * t + 1), bool))
        right = int(near[rows - r0, cols - c0].sum())
        self.right_m2 += right * self.cell_m2
        self.wrong_m2 += (rows.size - right) * self.cell_m2

    def odds(self) -> float:
        """P(right) / P(wrong) of the walls judged so far (1 before any)."""
        return (self.right_m2 + self.prior_m2) / (self.wrong_m2 + self.prior_m2)
