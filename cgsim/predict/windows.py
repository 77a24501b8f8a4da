"""Sliding windows: cover any region of a map with fixed-size tiles and blend them back.

Windows are placed inside the map where it is large enough (the network then sees real context
on all sides); a map smaller than a tile is padded with unknown cells. Overlaps are blended with
a tent weight that favours each window's centre, where the network saw context on every side.
"""

from __future__ import annotations

import numpy as np


def window_starts(lo: int, hi: int, size: int, tile: int, stride: int) -> list[int]:
    """Start indices along one axis of windows of ``tile`` covering [lo, hi) inside [0, size)."""
    if size <= tile:
        return [0]
    if hi - lo <= tile:  # one window, centred on the region, inside the map
        return [int(np.clip((lo + hi) // 2 - tile // 2, 0, size - tile))]
    starts = [min(lo, size - tile)]
    while starts[-1] + tile < hi:
        starts.append(min(starts[-1] + stride, size - tile))
    return starts


def tent_weight(tile: int) -> np.ndarray:
    """(T, T) blending weight, 1 at the centre falling to ~0.1 at the edges."""
    r = np.abs(np.arange(tile) - (tile - 1) / 2) / (tile / 2)
    w1 = np.clip(1.0 - r, 0.1, 1.0)
    return np.outer(w1, w1).astype(np.float32)


def cut(arr: np.ndarray, tile: int, starts: list[tuple[int, int]], fill: float) -> np.ndarray:
    """(N, T, T) windows of a 2D array, padded with ``fill`` where the map is smaller."""
    h, w = arr.shape
    ph, pw = max(0, tile - h), max(0, tile - w)
    if ph or pw:
        arr = np.pad(arr, ((0, ph), (0, pw)), constant_values=fill)
    return np.stack([arr[y : y + tile, x : x + tile] for y, x in starts])


def blend(
    tiles: np.ndarray, starts: list[tuple[int, int]], shape: tuple[int, int], tile: int
) -> np.ndarray:
    """Weighted average (..., H, W) of windows (N, ..., T, T) placed at ``starts``."""
    h, w = shape
    lead = tiles.shape[1:-2]
    acc = np.zeros((*lead, max(h, tile), max(w, tile)), np.float32)
    wsum = np.zeros((max(h, tile), max(w, tile)), np.float32)
    wt = tent_weight(tile)
    for tl, (y, x) in zip(tiles, starts, strict=True):
        acc[..., y : y + tile, x : x + tile] += tl * wt
        wsum[y : y + tile, x : x + tile] += wt
    return (acc / np.maximum(wsum, 1e-12))[..., :h, :w]


def windows_towards(
    shape: tuple[int, int],
    resolution_m: float,
    origin_xy: tuple[float, float] | np.ndarray,
    here_xy: np.ndarray,
    goal_xy: np.ndarray,
    window_m: float,
    behind_fraction: float,
    n_windows: int,
) -> list[tuple[slice, slice]]:
    """The (rows, cols) windows a flight at ``here_xy`` predicts: one of ``window_m`` with the
    drone ``behind_fraction`` from its back edge along the way to the goal, and (``n_windows =
    2``) the next one a sliding-window stride (3/4 of a window) further on. Windows are kept
    inside the map (a map axis shorter than a window is covered whole)."""
    side = max(1, round(window_m / resolution_m))
    to_goal = np.asarray(goal_xy, float) - here_xy
    dist = float(np.hypot(*to_goal))
    unit = to_goal / dist if dist > 1e-9 else np.zeros(2)
    offsets_cells = [side * (0.5 - behind_fraction)]
    if n_windows == 2:
        offsets_cells.append(offsets_cells[0] + 0.75 * side)
    here_cells = (here_xy - np.asarray(origin_xy, float)) / resolution_m  # (x, y) in cells
    regions: list[tuple[slice, slice]] = []
    for off in offsets_cells:
        cx, cy = here_cells + unit * min(off, dist / resolution_m)
        region = (_axis_window(cy, shape[0], side), _axis_window(cx, shape[1], side))
        if region not in regions:
            regions.append(region)
    return regions


def _axis_window(centre_cells: float, size: int, side: int) -> slice:
    if size <= side:
        return slice(0, size)
    start = int(np.clip(round(centre_cells - side / 2), 0, size - side))
    return slice(start, start + side)
