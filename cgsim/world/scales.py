"""Metres per cell of each real map family, stated once (training data, presets and studies).

Benchmark maps carry no metric scale. Moving AI files get one per file, chosen so that streets,
rooms and corridors come out a few metres wide (what the 4 m range sensor and the generated worlds
see; see docs/predictor.md). HouseExpo renders are each drawn at their own scale, so each is scaled
so that its median free-space width is :data:`HOUSEEXPO_FREE_WIDTH_M`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import ndimage

MOVINGAI_CELL_M: dict[str, float] = {
    "Berlin_0_1024": 0.10,  # streets ~35 cells -> 3.5 m; 4x the cells/m of 256-cell street maps
    "64room_007": 0.05,  # rooms ~64 cells -> 3.2 m
    "room-32-32-4": 0.8,  # rooms 4 cells -> 3.2 m
    "room-64-64-8": 0.4,  # rooms 8 cells -> 3.2 m
    "room-64-64-16": 0.2,  # rooms 16 cells -> 3.2 m
    "maze-32-32-4": 0.8,  # corridors 4 cells -> 3.2 m
    "maze-128-128-10": 0.3,  # corridors 10 cells -> 3.0 m
    "warehouse-20-40-10-2-2": 0.6,  # aisles 2 cells -> 1.2 m, shelves 0.6 m
    "random-64-64-20": 0.4,  # clutter blocks 0.4 m, like a forest of posts
    "den520d": 0.4,  # game maps: passages 6-9 cells -> 2.4-3.8 m
    "lak303d": 0.4,
    "ost003d": 0.4,
    "ht_chantry": 0.4,
}
"""Metres per cell of each Moving AI benchmark file (by file stem)."""

HOUSEEXPO_FREE_WIDTH_M = 3.0
"""Every HouseExpo plan is scaled so that its median free-space width is this."""


def movingai_cell_m(path: str | Path) -> float | None:
    """The family scale of a Moving AI file, or None for a file not in the table."""
    return MOVINGAI_CELL_M.get(Path(path).stem)


def median_free_width_cells(occupied: np.ndarray) -> float:
    """Median width of free space: twice the distance to a wall at local ridges of the EDT."""
    free = ~occupied
    dist = ndimage.distance_transform_edt(free)
    ridge = free & (dist > 0) & (dist == ndimage.maximum_filter(dist, size=3))
    return float(2.0 * np.median(dist[ridge])) if ridge.any() else 1.0


def houseexpo_cell_m(occupied: np.ndarray) -> float:
    """The metric scale of a HouseExpo plan (its occupancy as read, at the render's pixels)."""
    return HOUSEEXPO_FREE_WIDTH_M / median_free_width_cells(occupied)


__all__ = [
    "HOUSEEXPO_FREE_WIDTH_M",
    "MOVINGAI_CELL_M",
    "houseexpo_cell_m",
    "median_free_width_cells",
    "movingai_cell_m",
]
