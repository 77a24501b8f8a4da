"""Shared helpers for the generators: error messages and cell-space rasterising.

Generators work in cells (``occ[iy, ix]``, row 0 = south). Every obstacle is placed only where a
``gap`` of free cells surrounds it, which is how the minimum corridor width is guaranteed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import ndimage

from cgsim.errors import ConfigError

MIN_GAP_M = 1.2
"""Narrowest corridor any generator leaves: a 0.1 m drone plus 0.2 m margin each side, doubled."""


def require(ok: bool, kind: str, name: str, value: Any, what: str) -> None:
    """Raise a ConfigError naming the generator, the parameter and its value unless ``ok``."""
    if not ok:
        raise ConfigError(f"generator {kind!r}: field {name!r} = {value!r}: {what}")


def to_cells(length_m: float, resolution_m: float) -> int:
    """A length in metres as a whole number of cells (nearest)."""
    return int(round(length_m / resolution_m))


def gap_cells(gap_m: float, resolution_m: float) -> int:
    """A clearance in metres as cells, rounded up so the clearance is never less than asked."""
    return max(1, math.ceil(gap_m / resolution_m - 1e-9))


def rect_is_clear(occ: np.ndarray, ix0: int, iy0: int, ix1: int, iy1: int, gap: int) -> bool:
    """Whether half-open cell rectangle [ix0, ix1) x [iy0, iy1) lies on the map and no occupied
    cell is within ``gap`` cells of it (Chebyshev), so the free gap to any obstacle is >= gap."""
    h, w = occ.shape
    if ix0 < 0 or iy0 < 0 or ix1 > w or iy1 > h or ix1 <= ix0 or iy1 <= iy0:
        return False
    return not occ[max(0, iy0 - gap) : iy1 + gap, max(0, ix0 - gap) : ix1 + gap].any()


def disk_mask(radius_cells: float) -> np.ndarray:
    """(2r+1, 2r+1) bool disk of cells whose centres lie within ``radius_cells`` of the centre."""
    r = int(math.ceil(radius_cells))
    d = np.arange(-r, r + 1)
    return (d[None, :] ** 2 + d[:, None] ** 2) <= radius_cells**2 + 1e-9


def near_cells(mask: np.ndarray, radius_cells: float) -> np.ndarray:
    """(H, W) bool: the cells whose centre lies within ``radius_cells`` of a True cell's centre,
    the dilation of ``mask`` by ``disk_mask(radius_cells)`` (the same comparison of squared
    distances), from a distance transform of the mask's bounding box grown by the radius: a
    dilation by a disc costs mask x disc, hours for the discs of very fine cells."""
    out = np.zeros(mask.shape, dtype=bool)
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return out
    r = int(math.ceil(radius_cells))
    h, w = mask.shape
    y0, y1 = max(0, int(rows[0]) - r), min(h, int(rows[-1]) + r + 1)
    x0, x1 = max(0, int(cols[0]) - r), min(w, int(cols[-1]) + r + 1)
    dist = ndimage.distance_transform_edt(~mask[y0:y1, x0:x1])
    out[y0:y1, x0:x1] = dist * dist <= radius_cells**2 + 1e-9
    return out


def grid_shape(size_x_m: float, size_y_m: float, resolution_m: float) -> tuple[int, int]:
    """(H, W) cells of a map ``size_x_m`` east-west by ``size_y_m`` north-south."""
    return to_cells(size_y_m, resolution_m), to_cells(size_x_m, resolution_m)
