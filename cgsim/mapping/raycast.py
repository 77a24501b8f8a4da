"""Ray casts on a 2D occupancy grid.

The MuJoCo range sensor is the ground truth for flights; this grid version gives the same
beams without a simulator, for building training masks and for the context-ignorant policy.
Ranges are exact for the grid (distance to the first occupied cell's boundary along the beam,
by exact cell traversal), so on a world extruded cell-for-cell they match the MuJoCo sensor's
horizontal ranges up to float error and beams that pass exactly through cell corners.
"""

from __future__ import annotations

import numpy as np

from cgsim.mapping.traverse import beam_cells
from cgsim.world.grid import OccupancyMap


def raycast_grid(
    world_map: OccupancyMap,
    origin_xy: np.ndarray,
    angles_rad: np.ndarray,
    max_range_m: float,
    off_map_hit: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Cast planar beams from ``origin_xy`` (2,) at world-frame ``angles_rad`` (N,).

    Returns ``(ranges_m (N,), hit (N,) bool)``: the distance to the first occupied cell and
    whether the beam hit one before ``max_range_m`` (``max_range_m`` where it did not). With
    ``off_map_hit`` the map edge counts as an obstacle; otherwise beams pass off the map freely.
    An origin inside an occupied cell gives range 0 and a hit.
    """
    origin_xy = np.asarray(origin_xy, dtype=float).reshape(2)
    angles_rad = np.asarray(angles_rad, dtype=float).reshape(-1)
    res = world_map.resolution_m
    n = len(angles_rad)
    dirs = np.stack([np.cos(angles_rad), np.sin(angles_rad)], axis=1)  # (N, 2)
    o_c = np.broadcast_to((origin_xy - np.asarray(world_map.origin_xy)) / res, (n, 2))
    cells = beam_cells(o_c, dirs, np.full(n, max_range_m / res))
    # one ring of off-map cells around the map: a beam leaving the map enters the ring first
    # (traversals are 4-connected), so clipping every farther cell onto the ring is exact
    occ = np.pad(world_map.occupied, 1, constant_values=off_map_hit)
    hp, wp = occ.shape
    ix = np.clip(cells.ix + 1, 0, wp - 1)
    iy = np.clip(cells.iy + 1, 0, hp - 1)
    blocked = occ.reshape(-1)[iy * wp + ix] & cells.valid
    t_hit_m = np.where(blocked, cells.t_enter, np.inf).min(axis=1) * res  # cells are unordered
    any_hit = np.isfinite(t_hit_m)
    ranges = np.where(any_hit, np.minimum(t_hit_m, max_range_m), max_range_m)
    return ranges, any_hit
