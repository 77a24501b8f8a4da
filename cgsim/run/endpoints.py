"""Start and goal checked before a flight: a bad point is the user's mistake, not a collision.

A point inside an obstacle, off the map, or closer than the drone's radius plus a margin to an
obstacle or to the map edge (the simulator walls the map in) cannot be flown from or reached; it
is rejected with the point, the distance found and the distance needed.
"""

from __future__ import annotations

import numpy as np

from cgsim.errors import WorldError
from cgsim.world.grid import OccupancyMap
from cgsim.world.spec import World

DRONE_RADIUS_M = 0.1
"""Radius of the sphere bounding the Crazyflie with propellers (models/crazyflie/README.md)."""
ENDPOINT_MARGIN_M = 0.05
"""Extra room a start or goal needs beyond the radius (hover error, range noise)."""


def distance_to_walls_m(world_map: OccupancyMap, xy: np.ndarray) -> float:
    """Distance in metres from a point to the nearest obstacle cell's surface or the map edge."""
    occ = world_map.occupied
    res = world_map.resolution_m
    p = np.asarray(xy, float) - np.asarray(world_map.origin_xy)
    x0, y0, x1, y1 = 0.0, 0.0, occ.shape[1] * res, occ.shape[0] * res
    edge = min(p[0] - x0, x1 - p[0], p[1] - y0, y1 - p[1])
    ix, iy = int(np.floor(p[0] / res)), int(np.floor(p[1] / res))
    reach = int(np.ceil(edge / res)) + 1  # no obstacle farther than the edge can matter
    ys = slice(max(0, iy - reach), min(occ.shape[0], iy + reach + 1))
    xs = slice(max(0, ix - reach), min(occ.shape[1], ix + reach + 1))
    window = occ[ys, xs]
    if not window.any():
        return float(edge)
    cy, cx = np.nonzero(window)
    cx, cy = cx + xs.start, cy + ys.start
    # distance to each occupied cell's square (0 inside it)
    dx = np.maximum(np.maximum(cx * res - p[0], p[0] - (cx + 1) * res), 0.0)
    dy = np.maximum(np.maximum(cy * res - p[1], p[1] - (cy + 1) * res), 0.0)
    return float(min(edge, np.hypot(dx, dy).min()))


def check_endpoints(
    world: World, radius_m: float = DRONE_RADIUS_M, margin_m: float = ENDPOINT_MARGIN_M
) -> None:
    """Raise WorldError naming the point and distance if start or goal has too little room."""
    need = radius_m + margin_m
    where = world.source or world.name
    for label, xy in (("start", world.start_xy), ("goal", world.goal_xy)):
        d = distance_to_walls_m(world.map, np.asarray(xy))
        if d < need:
            raise WorldError(
                f"{where}: {label} ({xy[0]:.2f}, {xy[1]:.2f}) m is {d:.2f} m from the nearest wall "
                f"or the map edge; the drone needs >= {need:.2f} m (radius {radius_m:.2f} m + "
                f"margin {margin_m:.2f} m)"
            )
