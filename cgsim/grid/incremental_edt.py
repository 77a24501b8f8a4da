"""The Euclidean distance transform after features were added, recomputed only where it can change.

With features only added, the new distance is ``min(old, distance to the added cells)``, and a cell
can only move if it lies nearer an added cell than its old distance. So the distance to the added
cells is taken in a window round them, wide enough that every cell outside it is at least as near
an old feature as the window is wide; outside, nothing changes. A scan adds a few cells near the
drone, so the window is a small part of the grid. The result equals scipy's whole-map transform
bit for bit (both are the square root of the same integer sum).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

_FIRST_MARGIN_CELLS = 8
_MAX_WINDOW_FRACTION = 0.5
"""A window above this share of the grid is transformed whole instead (no cheaper)."""


def distance_with_added(
    prev_dist: np.ndarray, added: np.ndarray, in_place: bool = False
) -> np.ndarray | None:
    """``scipy.ndimage.distance_transform_edt(~features)`` for the features behind ``prev_dist``
    (its result, float64 cells) plus the cells ``added``; None where a whole transform is as
    cheap (the window would cover most of the grid). ``prev_dist`` is changed only with
    ``in_place`` (and then returned), which saves a copy of the grid.

    A field capped at some C (``min(d, C)`` everywhere) comes back capped the same way: no cell
    outside the window holds more than the window's margin, so the margin stays within C."""
    updated = distance_with_added_in_window(prev_dist, added, in_place)
    return None if updated is None else updated[0]


def distance_with_added_in_window(
    prev_dist: np.ndarray, added: np.ndarray, in_place: bool = False
) -> tuple[np.ndarray, tuple[slice, slice]] | None:
    """:func:`distance_with_added` and the window (rows, cols) outside which nothing changed,
    for callers that derive other fields from the distance (an empty window: nothing added)."""
    ys = np.flatnonzero(added.any(axis=1))  # two reductions: cheaper than np.nonzero
    if len(ys) == 0:
        return (prev_dist if in_place else prev_dist.copy()), (slice(0, 0), slice(0, 0))
    xs = np.flatnonzero(added.any(axis=0))
    h, w = prev_dist.shape
    box = (int(ys[0]), int(ys[-1]) + 1, int(xs[0]), int(xs[-1]) + 1)
    margin = _FIRST_MARGIN_CELLS
    rows, cols = _window(box, margin, h, w)
    outside = _max_outside(prev_dist, rows, cols)
    if outside > margin:
        # every cell outside a window this wide is nearer an old feature than any added one
        margin = math.ceil(outside)
        rows, cols = _window(box, margin, h, w)
    if (rows.stop - rows.start) * (cols.stop - cols.start) > _MAX_WINDOW_FRACTION * h * w:
        return None
    local = ndimage.distance_transform_edt(~added[rows, cols])
    out = prev_dist if in_place else prev_dist.copy()
    np.minimum(out[rows, cols], local, out=out[rows, cols])
    return out, (rows, cols)


def _window(box: tuple[int, int, int, int], margin: int, h: int, w: int) -> tuple[slice, slice]:
    y0, y1, x0, x1 = box
    return (
        slice(max(0, y0 - margin), min(h, y1 + margin)),
        slice(max(0, x0 - margin), min(w, x1 + margin)),
    )


def _max_outside(dist: np.ndarray, rows: slice, cols: slice) -> float:
    """The largest value of ``dist`` outside the window (0 when the window is the grid)."""
    parts = [dist[: rows.start], dist[rows.stop :], dist[rows, : cols.start]]
    parts.append(dist[rows, cols.stop :])
    return max((float(p.max()) for p in parts if p.size), default=0.0)
