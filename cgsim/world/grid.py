"""The occupancy-map type and its frame conversions.

Frames: world x east, y north, z up, metres. The grid is indexed ``occupied[iy, ix]`` where
row ``iy = 0`` is the southern-most row and column ``ix = 0`` the western-most: cell (0, 0) is
the south-west (lower-left) corner. Cell (ix, iy) covers
``[origin_x + ix*res, origin_x + (ix+1)*res) x [origin_y + iy*res, origin_y + (iy+1)*res)``.

File formats store images top row first; the loaders flip rows so this convention holds inside.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cgsim.errors import MapFormatError
from cgsim.types import GridFrame


@dataclass(frozen=True, eq=False)  # numpy fields: compare with np.array_equal, not ==
class OccupancyMap:
    """A 2D occupancy map of a world."""

    occupied: np.ndarray  # (H, W) bool, [iy, ix], row 0 = south
    """True where the cell is blocked."""
    resolution_m: float  # m / cell
    """Edge length of one square cell in metres."""
    origin_xy: tuple[float, float] = (0.0, 0.0)  # (x, y) world, m
    """World position of the south-west corner of cell (0, 0)."""
    name: str = field(default="", compare=False)
    """Where the map came from (file name or generator), for messages and logs."""
    frame: GridFrame = field(init=False, repr=False, compare=False)
    """Where the grid lies in the world (the one implementation of the frame conversions)."""

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupied)
        if occ.ndim != 2 or occ.shape[0] == 0 or occ.shape[1] == 0:
            raise MapFormatError(
                f"map {self.name!r}: occupancy must be a non-empty 2D array, got shape {occ.shape}"
            )
        if not np.isfinite(self.resolution_m) or self.resolution_m <= 0:
            raise MapFormatError(
                f"map {self.name!r}: resolution must be > 0 m/cell, got {self.resolution_m}"
            )
        object.__setattr__(self, "occupied", np.ascontiguousarray(occ, dtype=bool))
        object.__setattr__(self, "origin_xy", (float(self.origin_xy[0]), float(self.origin_xy[1])))
        object.__setattr__(self, "frame", GridFrame(occ.shape, self.resolution_m, self.origin_xy))

    # --- sizes -------------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) = (rows north-south, columns west-east)."""
        return self.occupied.shape

    @property
    def width_m(self) -> float:
        return self.frame.width_m

    @property
    def height_m(self) -> float:
        return self.frame.height_m

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) in world metres."""
        return self.frame.bounds_m

    # --- frame conversions (see GridFrame) ---------------------------------------------------
    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """World (..., 2) metres -> integer cells (..., 2) as (ix, iy); may lie off the map."""
        return self.frame.world_to_cell(xy)

    def cell_to_world(self, cells: np.ndarray) -> np.ndarray:
        """Cells (..., 2) as (ix, iy) -> world (..., 2) metres of the cell centres."""
        return self.frame.cell_to_world(cells)

    def contains_cell(self, cells: np.ndarray) -> np.ndarray:
        """Mask (...) of cells (..., 2) that lie on the map."""
        return self.frame.contains_cell(cells)

    def contains_world(self, xy: np.ndarray) -> np.ndarray:
        return self.frame.contains_world(xy)

    def is_occupied_world(self, xy: np.ndarray, off_map: bool = True) -> np.ndarray:
        """Occupancy at world points (..., 2); points off the map count as ``off_map``."""
        ix, iy, inside = self.frame.cells(xy)
        return np.where(inside, self.occupied[iy, ix], off_map)

    @property
    def occupied_fraction(self) -> float:
        return float(self.occupied.mean())

    def with_occupied(self, occupied: np.ndarray, name: str | None = None) -> OccupancyMap:
        """A map on the same frame with other occupancy (same shape)."""
        if occupied.shape != self.shape:
            raise ValueError(f"shape {occupied.shape} != map shape {self.shape}")
        return OccupancyMap(
            occupied, self.resolution_m, self.origin_xy, self.name if name is None else name
        )
