"""Distance fields of the planning map, recomputed only when its obstacles change.

A replan needs two Euclidean distance transforms of the planning map: the obstacle distance (with
the nearest obstacle cell, for the reward's reliability) and the clearance of the inflated free
space that RRT*'s checks step by. Between scans the thresholded obstacles rarely change, so both
are cached per flight, keyed by the obstacle grid itself (an exact comparison). Reliability changes
every scan; it is gathered from the cached nearest-obstacle indices each time.

When obstacles were only added and every obstacle is certain (reliability 1, as on the
context-neutral map), the nearest obstacle is not needed and both transforms are updated in a
window round the new cells (:mod:`cgsim.grid.incremental_edt`, equal to the whole transform bit
for bit). The cg planner's second grid, the belief map with its predicted obstacles free, has only
certain obstacles and is kept the same way by a cache of its own
(:meth:`FieldCache.certain_inflated`, bit for bit what ``GridPlanner`` builds).

The obstacle distance may be capped (``FieldCache(obstacle_cap_m=...)``): every reader of it
(reward, B-spline clearance, inflation, the safety check's proof of clearance) only tells
distances apart below its own largest threshold, so a field capped above all of them gives the
planner the same numbers, and a capped field changes only near new obstacles, which keeps its
window small on open maps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from cgsim.grid.discs import disk_in_window, disk_window
from cgsim.grid.fields import edge_distance_m, edge_distance_m_updated, walled_edge_transform
from cgsim.grid.incremental_edt import distance_with_added, distance_with_added_in_window
from cgsim.planning.maps import PlanningMap
from cgsim.types import GridFrame

_CAP_SPARE_CELLS = 3
CLEARANCE_CAP_CELLS = 256.0
"""The inflated grid's clearance is held as min(clearance, this): RRT*'s sphere tracing steps at
most this far at a time, and the windowed update of the field stays within this of new invalid
cells. Only a grid whose free space is more than twice this wide sees a different step; every
preset and every study world but the largest house plan is narrower."""
WINDOWED_UPDATES = True
"""Update the transforms in a window when obstacles were only added (False: always whole; the
results are the same, only slower: for timing the two against each other)."""


@dataclass
class InflatedGrid:
    """The cells a drone centre may occupy (obstacles inflated) and their clearance."""

    occupied: np.ndarray  # (H, W) bool raw obstacles
    valid: np.ndarray  # (H, W) bool: farther than the inflation from every obstacle, or carved
    clear_cells: memoryview
    """Flat (row-major) distance in cells from each cell centre to the nearest invalid one (at
    most ``CLEARANCE_CAP_CELLS``): a view of a float64 array, which indexes to Python floats as
    fast as a list does, without a list's per-cell objects."""


def inflated_grid(
    occupied: np.ndarray,
    edge_distance_m: np.ndarray,
    frame: GridFrame,
    inflation_m: float,
    carve_xy: tuple[np.ndarray, ...] = (),
) -> InflatedGrid:
    """Valid cells and clearance of ``occupied`` inflated by ``inflation_m``.

    Around each point of ``carve_xy`` a disc (inflation + 1.5 cells) is made valid (never through
    raw obstacles), so a drone or a goal inside inflated space still has a way out / in.
    """
    return _inflated_from_valid(
        occupied, valid_cells(occupied, edge_distance_m, frame, inflation_m, carve_xy)
    )


def _inflated_from_valid(occupied: np.ndarray, valid: np.ndarray) -> InflatedGrid:
    if (~valid).any():
        clear = ndimage.distance_transform_edt(valid)
        np.minimum(clear, CLEARANCE_CAP_CELLS, out=clear)
    else:
        clear = np.full(valid.shape, CLEARANCE_CAP_CELLS)
    return InflatedGrid(occupied, valid, _cells_view(clear))


def valid_cells(
    occupied: np.ndarray,
    edge_distance_m: np.ndarray,
    frame: GridFrame,
    inflation_m: float,
    carve_xy: tuple[np.ndarray, ...] = (),
) -> np.ndarray:
    """The cells a drone centre may occupy (see :func:`inflated_grid`)."""
    valid = (edge_distance_m >= inflation_m) & ~occupied
    for xy in carve_xy:
        disc = _disc_window(frame, occupied, inflation_m, xy)
        if disc is not None:
            rows, cols, cells = disc
            valid[rows, cols] |= cells
    return valid


def _updated_inflated(
    previous: InflatedGrid, occupied: np.ndarray, valid: np.ndarray
) -> InflatedGrid | None:
    """The inflated grid of ``valid`` from ``previous`` when cells only left the valid set
    (None: not, or a whole transform is as cheap)."""
    if (valid & ~previous.valid).any() or previous.valid.all():
        return None
    prev_clear = np.frombuffer(previous.clear_cells, dtype=np.float64).reshape(valid.shape)
    # in place: ``previous`` is the cache's entry being replaced, and the path searches that
    # read it lived for one replan (a carved start works on a copy)
    clear = distance_with_added(prev_clear, previous.valid & ~valid, in_place=True)
    return None if clear is None else InflatedGrid(occupied, valid, _cells_view(clear))


def _disc_window(
    frame: GridFrame, occupied: np.ndarray, inflation_m: float, xy: np.ndarray
) -> tuple[slice, slice, np.ndarray] | None:
    """The carved disc round ``xy`` (inflation + 1.5 cells, never through raw obstacles) in
    its bounding window: (rows, cols, its cells there); None when ``xy`` is off the grid. The
    carving works on this window, not on whole-grid masks."""
    ix, iy, inside = frame.cells(np.asarray(xy, float))
    if not inside:
        return None
    radius_cells = inflation_m / frame.resolution_m + 1.5
    centre = (int(ix), int(iy))
    rows, cols = disk_window(frame.shape, centre, radius_cells)
    disc = disk_in_window(centre, radius_cells, (rows, cols))
    return rows, cols, disc & ~occupied[rows, cols]


def with_start_carved(
    base: InflatedGrid, frame: GridFrame, inflation_m: float, start_xy: np.ndarray
) -> InflatedGrid:
    """``base`` with the start disc carved as well, without a new distance transform.

    Cells the disc adds get clearance 1 cell, and the other cells keep their (smaller than true)
    clearance: validity stays exact and every step of the sphere tracing stays conservative.
    """
    disc = _disc_window(frame, base.occupied, inflation_m, start_xy)
    if disc is None:
        return base
    rows, cols, cells = disc
    added = cells & ~base.valid[rows, cols]
    if not added.any():
        return base
    clear = np.array(base.clear_cells, dtype=np.float64).reshape(frame.shape)
    clear[rows, cols][added] = 1.0
    valid = base.valid.copy()
    valid[rows, cols] |= added
    return InflatedGrid(base.occupied, valid, _cells_view(clear))


def _cells_view(clear: np.ndarray) -> memoryview:
    """``clear`` as the flat float64 view ``InflatedGrid.clear_cells`` holds (no copy if it is
    one already)."""
    return np.ascontiguousarray(clear, dtype=np.float64).ravel().data


@dataclass
class _ObstacleFields:
    occupied: np.ndarray  # (H, W) bool: the key
    distance_m: np.ndarray  # (H, W) float32 edge distance
    padded_cells: np.ndarray  # (H + 2, W + 2) float64: the transform it came from, in cells
    nearest: np.ndarray | None
    """(H, W) flat index into the edge-padded grid of the nearest obstacle; None when the
    fields were updated without it (every obstacle certain)."""
    cap_cells: float | None = None
    """The cap the distances were held under (an update must keep the same one)."""


class FieldCache:
    """Per-flight cache of the planning map's distance fields (one entry: the latest map)."""

    def __init__(self, obstacle_cap_m: float | None = None) -> None:
        """``obstacle_cap_m``: the obstacle distance is exact up to this and never more (None:
        exact everywhere); it must lie above every distance its readers compare it with."""
        self.obstacle_cap_m = obstacle_cap_m
        self._obstacles: _ObstacleFields | None = None
        self._inflated: tuple[tuple, InflatedGrid] | None = None
        self._ones: np.ndarray | None = None
        self.hits = 0
        self.misses = 0

    def clear(self) -> None:
        self._obstacles = None
        self._inflated = None

    def _certain_reliability(self, shape: tuple[int, int]) -> np.ndarray:
        """(H, W) ones, read-only: the reliability of every cell's nearest obstacle when all
        are certain, made once per flight instead of once per replan."""
        if self._ones is None or self._ones.shape != shape:
            self._ones = np.ones(shape, np.float32)
            self._ones.flags.writeable = False
        return self._ones

    def obstacle_fields(
        self, pm: PlanningMap, threshold: float
    ) -> tuple[GridFrame, np.ndarray, np.ndarray]:
        """(frame, edge distance (H, W) m, reliability of the nearest obstacle (H, W))."""
        frame = pm.frame
        occ = pm.occupied(threshold)
        # the padding ring (the map edge) is a certain obstacle: with every obstacle certain,
        # the nearest one's reliability is 1 wherever it is
        all_certain = bool((pm.reliability[occ] == 1.0).all())
        entry = self._obstacle_entry(occ, pm.resolution_m, need_nearest=not all_certain)
        if all_certain:
            return frame, entry.distance_m, self._certain_reliability(occ.shape)
        assert entry.nearest is not None  # computed whole when an obstacle is uncertain
        padded_rel = np.pad(pm.reliability, 1, constant_values=1.0)
        rel = padded_rel.ravel()[entry.nearest].astype(np.float32, copy=False)
        return frame, entry.distance_m, rel

    def inflated(
        self,
        occupied: np.ndarray,
        edge_distance_m: np.ndarray,
        frame: GridFrame,
        inflation_m: float,
        goal_xy: np.ndarray,
    ) -> InflatedGrid:
        """The inflated grid of the obstacles last given to :meth:`obstacle_fields`, goal carved."""
        key = (
            frame.shape,
            frame.resolution_m,
            tuple(frame.origin_xy),
            float(inflation_m),
            tuple(np.asarray(goal_xy, float).tolist()),
        )
        cached = self._inflated
        if cached is not None and cached[0] == key and np.array_equal(cached[1].occupied, occupied):
            return cached[1]
        valid = valid_cells(occupied, edge_distance_m, frame, inflation_m, (goal_xy,))
        return self._inflated_of_valid(key, occupied, valid)

    def certain_inflated(
        self,
        certain: np.ndarray,
        frame: GridFrame,
        inflation_m: float,
        carve_xy: tuple[np.ndarray, ...],
    ) -> InflatedGrid:
        """What ``GridPlanner(certain, frame, inflation_m, *carve_xy)`` builds for itself (the
        map edge a wall, the points ``carve_xy`` carved), bit for bit, from fields this cache
        keeps up to date: for a grid whose obstacles are all certain, searched at every replan
        (the belief map with its predicted walls free). Use a cache of its own for it.

        The edge distance is held capped (above every inflation: the same valid cells) and
        updated in a window as walls are added; the clearance is updated in a window when cells
        only left the valid set (the carved discs usually lie in free space), else made whole.
        """
        entry = self._obstacle_entry(certain, frame.resolution_m, need_nearest=False)
        distance_m = entry.distance_m
        valid = valid_cells(certain, distance_m, frame, inflation_m, carve_xy)
        key = (frame.shape, frame.resolution_m, tuple(frame.origin_xy), float(inflation_m))
        return self._inflated_of_valid(key, certain, valid)

    def _obstacle_entry(
        self, occ: np.ndarray, resolution_m: float, need_nearest: bool
    ) -> _ObstacleFields:
        """The cached fields of ``occ`` (with the nearest-obstacle indices when
        ``need_nearest``): kept when ``occ`` is the same, updated in a window from the last ones
        when walls were only added and the indices are not needed, else made whole."""
        entry = self._obstacles
        if entry is not None and entry.occupied.shape != occ.shape:
            entry = None  # another map: nothing to reuse
        if (
            entry is not None
            and np.array_equal(entry.occupied, occ)
            and (not need_nearest or entry.nearest is not None)
        ):
            self.hits += 1
            return entry
        self.misses += 1
        previous = entry if not need_nearest and WINDOWED_UPDATES else None
        entry = _obstacle_fields(occ, resolution_m, previous, self._cap_cells(resolution_m))
        self._obstacles = entry
        return entry

    def _inflated_of_valid(
        self, key: tuple, occupied: np.ndarray, valid: np.ndarray
    ) -> InflatedGrid:
        """The inflated grid of ``valid`` (cached under ``key``): the cached clearance when the
        cells are the same, updated in a window when cells only left the valid set, else whole."""
        cached = self._inflated
        grid = None
        if cached is not None and cached[0] == key:
            if np.array_equal(cached[1].valid, valid):  # the same cells: the same clearance
                grid = InflatedGrid(occupied, valid, cached[1].clear_cells)
            elif WINDOWED_UPDATES:
                grid = _updated_inflated(cached[1], occupied, valid)
        if grid is None:
            grid = _inflated_from_valid(occupied, valid)
        self._inflated = (key, grid)
        return grid

    def _cap_cells(self, resolution_m: float) -> float | None:
        """The obstacle field's cap in the padded transform's cells (centre distances); the
        spare cells cover the half-cell edge offset and the B-spline's bilinear reads one cell
        further."""
        if self.obstacle_cap_m is None:
            return None
        return math.ceil(self.obstacle_cap_m / resolution_m) + _CAP_SPARE_CELLS


def _obstacle_fields(
    occ: np.ndarray,
    resolution_m: float,
    previous: _ObstacleFields | None = None,
    cap_cells: float | None = None,
) -> _ObstacleFields:
    """The fields of ``occ``: updated from ``previous`` (without ``nearest``) where obstacles
    were only added to it, else whole (the map edge a wall; ``nearest`` indexes the grid padded
    with it); distances capped at ``cap_cells`` (the update keeps a capped field capped)."""
    if (
        previous is not None
        and previous.cap_cells == cap_cells
        and not (previous.occupied & ~occ).any()
    ):
        added = np.pad(occ & ~previous.occupied, 1, constant_values=False)
        # the previous entry is being replaced and nothing else holds its transform
        updated = distance_with_added_in_window(previous.padded_cells, added, in_place=True)
        if updated is not None:
            cells, window = updated
            distance_m = edge_distance_m_updated(previous.distance_m, cells, resolution_m, window)
            return _ObstacleFields(occ.copy(), distance_m, cells, None, cap_cells)
    cells, nearest = walled_edge_transform(occ)
    if cap_cells is not None:
        np.minimum(cells, cap_cells, out=cells)
    distance_m = edge_distance_m(cells, resolution_m)
    return _ObstacleFields(occ.copy(), distance_m, cells, nearest, cap_cells)
