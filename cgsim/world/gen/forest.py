"""A forest: seeded round (and a few square) pillars with at least 1.2 m between any two.

Pillars keep clear of the map border and of a band along the west and east edges, where the
presets put start and goal. Because every pillar is convex and separated from every other and
from the border by the minimum gap, the free space is connected.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cgsim.tables import Checked, setting
from cgsim.world.gen.common import (
    MIN_GAP_M,
    disk_mask,
    gap_cells,
    grid_shape,
    near_cells,
    require,
    to_cells,
)

KIND = "forest"


@dataclass(frozen=True)
class ForestParams(Checked):
    """Parameters of the forest generator (metres unless named otherwise)."""

    where = f"generator {KIND!r}"

    resolution_m: float = setting(0.2, gt=0)
    size_m: float = setting(24.0, gt=0)
    size_y_m: float | None = setting(None, gt=0)
    density_per_100m2: float = setting(14.0, ge=0)
    """Pillars tried per 100 m^2 of map (fewer remain where the gap rule rejects them)."""
    radius_min_m: float = setting(0.2, gt=0)
    radius_max_m: float = 0.8
    square_fraction: float = setting(0.2, ge=0, le=1)
    """Share of pillars that are square blocks instead of discs."""
    gap_m: float = setting(1.5, ge=MIN_GAP_M)
    """Minimum free gap between pillars (>= 1.2 m)."""
    edge_clear_m: float = setting(2.0, ge=0)
    """Width of the pillar-free bands along the west and east edges."""

    def __post_init__(self) -> None:
        super().__post_init__()
        require(
            self.radius_max_m >= self.radius_min_m,
            KIND,
            "radius_max_m",
            self.radius_max_m,
            "must be >= radius_min_m",
        )


def generate_forest(seed: int, p: ForestParams) -> np.ndarray:
    """Occupancy (H, W) bool of a forest map; see :class:`ForestParams`."""
    rng = np.random.default_rng(seed)
    res = p.resolution_m
    size_y = p.size_y_m if p.size_y_m is not None else p.size_m
    h, w = grid_shape(p.size_m, size_y, res)
    occ = np.zeros((h, w), dtype=bool)
    forbidden = np.zeros((h, w), dtype=bool)
    gap = gap_cells(p.gap_m, res)
    edge = max(gap, to_cells(p.edge_clear_m, res))
    n_try = int(round(p.density_per_100m2 * p.size_m * size_y / 100.0))
    for _ in range(n_try):
        r_cells = rng.uniform(p.radius_min_m, p.radius_max_m) / res
        if rng.random() < p.square_fraction:
            half = max(1, int(round(r_cells)))
            shape = np.ones((2 * half, 2 * half), dtype=bool)
        else:
            shape = disk_mask(max(r_cells, 0.5))
        sh, sw = shape.shape
        if w - 2 * edge - sw <= 0 or h - 2 * gap - sh <= 0:
            break
        ix0 = int(rng.integers(edge, w - edge - sw + 1))
        iy0 = int(rng.integers(gap, h - gap - sh + 1))
        # a cell of the new pillar may not lie within the gap (Euclidean) of an earlier one
        if not forbidden[iy0 : iy0 + sh, ix0 : ix0 + sw][shape].any():
            occ[iy0 : iy0 + sh, ix0 : ix0 + sw] |= shape
            _forbid(forbidden, shape, ix0, iy0, gap)
    return occ


def _forbid(forbidden: np.ndarray, shape: np.ndarray, ix0: int, iy0: int, gap: int) -> None:
    """Mark the cells within ``gap`` cells (Euclidean) of a placed footprint as forbidden."""
    sh, sw = shape.shape
    pad = np.zeros((sh + 2 * gap, sw + 2 * gap), dtype=bool)
    pad[gap : gap + sh, gap : gap + sw] = shape
    zone = near_cells(pad, gap + 0.5)
    h, w = forbidden.shape
    y0, x0 = iy0 - gap, ix0 - gap
    cy0, cx0 = max(0, -y0), max(0, -x0)
    cy1 = zone.shape[0] - max(0, y0 + zone.shape[0] - h)
    cx1 = zone.shape[1] - max(0, x0 + zone.shape[1] - w)
    forbidden[y0 + cy0 : y0 + cy1, x0 + cx0 : x0 + cx1] |= zone[cy0:cy1, cx0:cx1]
