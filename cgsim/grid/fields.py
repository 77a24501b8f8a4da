"""Euclidean distance fields of an obstacle grid, in metres, and their windowed refresh.

All fields are (H, W) arrays on the map frame ([iy, ix], row 0 = south). Distances are measured
between cell centres (scipy's exact Euclidean distance transform) and converted to metres; the
edge fields treat the map's border as a wall, as the simulator does.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def obstacle_distance_m(occupied: np.ndarray, resolution_m: float) -> np.ndarray:
    """(H, W) distance in metres from each cell centre to the nearest occupied cell centre.

    Occupied cells get 0; a map with no obstacle gets a large constant (1e6 m).
    """
    occupied = np.asarray(occupied, dtype=bool)
    if not occupied.any():
        return np.full(occupied.shape, 1e6, dtype=np.float32)
    return (ndimage.distance_transform_edt(~occupied) * resolution_m).astype(np.float32)


def walled_edge_distance_m(
    occupied: np.ndarray, resolution_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Distance from each cell centre to the nearest obstacle cell's edge, the map edge a wall.

    The simulator puts boundary walls just outside the map, so the grid is padded with one ring
    of obstacle cells. Returns (distance (H, W) float32 m, >= 0; nearest (H, W) flat index into
    the padded (H + 2, W + 2) grid of the obstacle cell that distance is to).
    """
    cells, nearest = walled_edge_transform(occupied)
    return edge_distance_m(cells, resolution_m), nearest


def walled_edge_transform(occupied: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The transform behind :func:`walled_edge_distance_m`: (distance (H + 2, W + 2) float64 in
    cells between cell centres on the padded grid, nearest (H, W) as there)."""
    padded = np.pad(np.asarray(occupied, dtype=bool), 1, constant_values=True)
    dist, (iy, ix) = ndimage.distance_transform_edt(~padded, return_indices=True)
    nearest = (iy * padded.shape[1] + ix)[1:-1, 1:-1]
    return dist, nearest


def edge_distance_m(padded_cells: np.ndarray, resolution_m: float) -> np.ndarray:
    """(H, W) float32 metres to the nearest obstacle cell's edge (half a cell closer than its
    centre) from the padded transform of :func:`walled_edge_transform`."""
    return _edge_metres(padded_cells[1:-1, 1:-1], resolution_m)


def edge_distance_m_updated(
    previous_m: np.ndarray,
    padded_cells: np.ndarray,
    resolution_m: float,
    padded_window: tuple[slice, slice],
) -> np.ndarray:
    """:func:`edge_distance_m` of ``padded_cells`` where only ``padded_window`` (rows, cols of
    the padded grid) changed since ``previous_m`` was made: a copy of it, the window redone."""
    rows, cols = (
        slice(max(0, s.start - 1), max(0, min(n, s.stop - 1)))
        for s, n in zip(padded_window, previous_m.shape, strict=True)
    )
    out = previous_m.copy()
    out[rows, cols] = _edge_metres(
        padded_cells[rows.start + 1 : rows.stop + 1, cols.start + 1 : cols.stop + 1], resolution_m
    )
    return out


def _edge_metres(cells: np.ndarray, resolution_m: float) -> np.ndarray:
    return np.maximum(cells * resolution_m - 0.5 * resolution_m, 0.0).astype(np.float32)
