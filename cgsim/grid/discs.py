"""Discs of cells on a grid: the window that holds one, and its cells inside a window.

Centres are (ix, iy) cells, radii in cells; windows are (rows, cols) slices of an (H, W) grid, so
a caller works on the disc's window instead of a whole-grid mask.
"""

from __future__ import annotations

import numpy as np


def disk_in_window(
    center_cell: tuple[int, int], radius_cells: float, window: tuple[slice, slice]
) -> np.ndarray:
    """The cells of the disc round ``center_cell`` (ix, iy) of ``radius_cells`` inside
    ``window`` (rows, cols): a bool array of the window's shape."""
    ix, iy = center_cell
    gy, gx = np.mgrid[window]
    return (gx - ix) ** 2 + (gy - iy) ** 2 <= radius_cells**2


def disk_window(
    shape: tuple[int, int], center_cell: tuple[int, int], radius_cells: float
) -> tuple[slice, slice]:
    """(rows, cols) of a grid of ``shape`` that hold every cell of the disc round
    ``center_cell`` (ix, iy) of ``radius_cells``."""
    h, w = shape
    ix, iy = center_cell
    r = int(np.ceil(radius_cells))
    return slice(max(0, iy - r), min(h, iy + r + 1)), slice(max(0, ix - r), min(w, ix + r + 1))
