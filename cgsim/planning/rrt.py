"""The mean path: RRT* (OMPL) on the inflated planning grid, with the paper's fallback.

Speed: OMPL calls back into Python for every state and motion check, so both checks are a few
plain-Python operations on a precomputed clearance grid (flat list): a motion is checked by
sphere tracing, stepping by the distance to the nearest invalid cell, so open space costs a
handful of lookups. A free straight line to the goal skips RRT* altogether, and a still-valid
previous path can be reused (warm start).

Grid search: if RRT* reaches no goal within its iteration budget, a shortest 8-connected path
over the same valid cells (``cgsim.grid.search``), shortcut along lines of sight, is the
mean path when one exists: narrow passages that a sampling budget misses are still found.

Over 400 lines because the OMPL set-up, the Python state checks it calls back into and the path
methods they share (``PathMethod``) are one unit: split apart, each check would cross a module.

Fallback: if the goal is not connected at all (goal behind obstacles or inside inflated space),
RRT*'s approximate solution ends at the tree node closest to the goal; that node is linked
straight to the goal and the link is marked, so the reward gives it the minimal reward instead of
treating it as blocked.
"""

from __future__ import annotations

import atexit
import math
import os
import time
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from cgsim.grid.fields import walled_edge_distance_m
from cgsim.grid.search import cell_path, straight_runs_removed
from cgsim.planning.field_cache import InflatedGrid, inflated_grid
from cgsim.types import GridFrame

ou.setLogLevel(ou.LOG_NONE)

# Bounding a grid check by the length of RRT*'s path (GridPlanner.grid_path)
OCTILE_STRETCH = 1.0 / math.cos(math.pi / 8)
BOUND_SPARE_CELLS = 4.0


def _silence_exit_leak_report() -> None:
    # nanobind prints "leaked instance" lines for OMPL's bindings during interpreter teardown,
    # after atexit handlers and after any traceback; they are noise (see docs/planning.md).
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
    except OSError:
        pass


atexit.register(_silence_exit_leak_report)


class PathMethod(StrEnum):
    """How a replan's mean path was found (``MeanPath.method``, logged by value)."""

    DIRECT = "direct"
    """The straight line to the goal is free."""
    REUSED = "reused"
    """The previous path is still free (warm start)."""
    RRT = "rrt*"
    GRID = "grid"
    """RRT* missed and the grid search found it (with ``rrt.grid_check`` also: RRT*'s path was
    longer)."""
    FALLBACK = "fallback"
    """The goal is not connected: the straight link from the tree's nearest node."""
    PREDICTED_FREE = "predicted_free"
    """No path on the belief map; found with predicted obstacles free."""
    LOOK = "look"
    """Through predicted obstacles: cheaper to go and see them than to detour round them
    (``rrt.look_ratio``)."""
    SHORTER = "shorter"
    """Found with predicted obstacles free, crosses none, and is shorter than the reused belief
    path."""
    REST = "rest"
    """No search: the drone holds at the goal."""


@dataclass
class MeanPath:
    """A 2D path from the start towards the goal."""

    path_xy: np.ndarray  # (M, 2) world, m; starts at the start, ends at the goal
    found: bool
    """True when the whole path is collision-free on the inflated planning grid."""
    reachable: int
    """Number of leading vertices reached by the tree; vertices after it form the straight link."""
    method: PathMethod
    time_s: float = 0.0


def path_length_m(path_xy: np.ndarray) -> float:
    """Length of a polyline (N, 2), metres."""
    return float(np.linalg.norm(np.diff(np.asarray(path_xy, float), axis=0), axis=1).sum())


def first_blocked(
    path_xy: np.ndarray, grid: GridPlanner, stretch_m: float = 0.0
) -> tuple[float, np.ndarray] | None:
    """Arc length along a polyline to its first point that ``grid`` calls blocked (sampled every
    half cell), and the (N, 2) points of the blocked stretch from there: the samples that stay
    blocked over the next ``stretch_m`` of arc (N = 1 with 0). None when the whole polyline is
    valid there."""
    step = 0.5 * grid.frame.resolution_m
    travelled = 0.0
    first: float | None = None
    points: list[np.ndarray] = []
    p = np.asarray(path_xy, dtype=float)
    for a, b in zip(p[:-1], p[1:], strict=True):
        seg = float(np.linalg.norm(b - a))
        n = max(1, int(np.ceil(seg / step)))
        for t in np.linspace(0.0, 1.0, n + 1):
            point = a + (b - a) * t
            arc = travelled + seg * float(t)
            valid = grid.is_valid(float(point[0]), float(point[1]))
            if first is not None and (valid or arc - first > stretch_m):
                return first, np.array(points)
            if not valid:
                first = arc if first is None else first
                points.append(point)
        travelled += seg
    return None if first is None else (first, np.array(points))


def cells_within(frame: GridFrame, points_xy: np.ndarray, radius_m: float) -> np.ndarray:
    """(H, W) bool: the cells of ``frame`` whose centres lie within ``radius_m`` of any of the
    points ``points_xy`` ((N, 2) or (2,), metres)."""
    pts = np.asarray(points_xy, float).reshape(-1, 2)
    mask = np.zeros(frame.shape, bool)
    lo = frame.world_to_cell(pts.min(axis=0) - radius_m)
    hi = frame.world_to_cell(pts.max(axis=0) + radius_m)
    h, w = frame.shape
    r0, r1 = max(int(lo[1]), 0), min(int(hi[1]) + 1, h)
    c0, c1 = max(int(lo[0]), 0), min(int(hi[0]) + 1, w)
    if r0 >= r1 or c0 >= c1:
        return mask
    rows, cols = np.mgrid[r0:r1, c0:c1]
    centres = frame.cell_to_world(np.stack([cols, rows], axis=-1)).reshape(-1, 1, 2)
    near = (np.sum((centres - pts[None]) ** 2, axis=-1) <= radius_m**2 + 1e-12).any(axis=1)
    mask[r0:r1, c0:c1] = near.reshape(rows.shape)
    return mask


class GridPlanner:
    """RRT* on one planning grid, obstacles inflated by ``inflation_m``."""

    def __init__(
        self,
        occupied: np.ndarray,
        frame: GridFrame,
        inflation_m: float,
        start_xy: np.ndarray,
        goal_xy: np.ndarray,
        edge_distance_m: np.ndarray | None = None,
        inflated: InflatedGrid | None = None,
    ):
        """``edge_distance_m``: distance from each cell centre to the nearest obstacle cell's
        edge; when not given, from ``occupied`` with the map edge a wall, as every planning grid
        has it (the simulator's boundary walls: ``cgsim.grid.fields.walled_edge_distance_m``).
        ``inflated``: the valid cells and clearance, start and goal carved, when the caller has
        them (``cgsim.planning.field_cache``); built from ``occupied`` otherwise.
        """
        self.frame = frame
        res = frame.resolution_m
        self.start_xy = np.asarray(start_xy, dtype=float)
        self.goal_xy = np.asarray(goal_xy, dtype=float)
        if inflated is None:
            occupied = np.asarray(occupied, dtype=bool)
            if edge_distance_m is None:
                edge_distance_m = walled_edge_distance_m(occupied, res)[0]
            inflated = inflated_grid(
                occupied, edge_distance_m, frame, inflation_m, (self.start_xy, self.goal_xy)
            )
        self.valid = inflated.valid
        # clearance in cells from each valid cell centre to the nearest invalid cell centre
        self._clear = inflated.clear_cells
        self._w = frame.shape[1]
        self._h = frame.shape[0]
        self._ox, self._oy = frame.origin_xy
        self._res = res
        self._inv_res = 1.0 / res

    # --- checks (hot: called by OMPL per state / per motion) ---------------------------------
    def _clearance(self, x: float, y: float) -> float:
        ix = math.floor((x - self._ox) * self._inv_res)
        iy = math.floor((y - self._oy) * self._inv_res)
        if ix < 0 or iy < 0 or ix >= self._w or iy >= self._h:
            return 0.0
        return self._clear[iy * self._w + ix]

    def is_valid(self, x: float, y: float) -> bool:
        return self._clearance(x, y) > 0.0

    def segment_free(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        """Whether the straight segment stays on valid cells (sphere tracing, half-cell minimum)."""
        dx, dy = x1 - x0, y1 - y0
        length = math.hypot(dx, dy)
        if length < 1e-12:
            return self._clearance(x0, y0) > 0.0
        ux, uy = dx / length, dy / length
        # _clearance inlined (the same arithmetic): this loop is RRT*'s hot path
        ox, oy, inv, w, h, clear = self._ox, self._oy, self._inv_res, self._w, self._h, self._clear
        res, min_step = self._res, 0.5 * self._res
        floor = math.floor
        t = 0.0
        while True:
            ix = floor((x0 + ux * t - ox) * inv)
            iy = floor((y0 + uy * t - oy) * inv)
            if ix < 0 or iy < 0 or ix >= w or iy >= h:
                return False
            c = clear[iy * w + ix]
            if c <= 0.0:
                return False
            if t >= length:
                return True
            # the nearest invalid cell is >= c cells from this cell's centre; keep 1.5 cells spare
            step = (c - 1.5) * res
            t += step if step > min_step else min_step
            if t > length:
                t = length

    def path_free(self, path_xy: np.ndarray) -> bool:
        p = np.asarray(path_xy, dtype=float).tolist()
        return all(
            self.segment_free(a[0], a[1], b[0], b[1]) for a, b in zip(p[:-1], p[1:], strict=True)
        )

    def shortcut(self, path_xy: np.ndarray) -> np.ndarray:
        """Greedy line-of-sight shortcut: from each kept vertex jump to the farthest visible one."""
        p = np.asarray(path_xy, dtype=float)
        if len(p) <= 2:
            return p
        keep = [0]
        i = 0
        while i < len(p) - 1:
            j = len(p) - 1
            while j > i + 1 and not self.segment_free(p[i, 0], p[i, 1], p[j, 0], p[j, 1]):
                j -= 1
            keep.append(j)
            i = j
        return p[keep]

    # --- planning ------------------------------------------------------------------------------
    def plan(
        self,
        time_budget_s: float,
        range_m: float,
        goal_bias: float,
        previous: MeanPath | None = None,
        iterations: int | None = None,
        seed: int = 1,
        k_nearest: bool = False,
        grid_search: bool = True,
        grid_check: bool = False,
    ) -> MeanPath:
        """The mean path from start to goal: direct line, reused path, RRT*, a grid path (with
        ``grid_search``, when RRT* reaches no goal, or with ``grid_check`` too, when it is
        shorter than RRT*'s) or the fallback.

        RRT* stops after ``iterations`` (if given) or ``time_budget_s``, whichever comes first;
        ``seed`` (> 0) seeds OMPL's random numbers, so a solve bounded by iterations is
        reproducible. ``k_nearest`` rewires over the k nearest tree nodes instead of a shrinking
        ball (OMPL's default is k-nearest; the ball is cheaper per iteration here, docs/planning.md
        has the figures).
        """
        t0 = time.perf_counter()
        s, g = self.start_xy, self.goal_xy
        if self.segment_free(s[0], s[1], g[0], g[1]):
            return MeanPath(np.stack([s, g]), True, 2, PathMethod.DIRECT, time.perf_counter() - t0)
        if previous is not None and previous.found:
            reused = self.shortcut(_rejoin(previous.path_xy, s, 0.5 * self._res))
            if self.path_free(reused):
                return MeanPath(
                    reused, True, len(reused), PathMethod.REUSED, time.perf_counter() - t0
                )
        if not self.is_valid(s[0], s[1]):
            # the drone sits in a cell the map calls blocked: nothing to grow a tree from
            return MeanPath(
                np.stack([s, g]), False, 1, PathMethod.FALLBACK, time.perf_counter() - t0
            )
        pts, exact = self._rrt_star(time_budget_s, range_m, goal_bias, iterations, seed, k_nearest)
        if exact:
            path = self.shortcut(pts)
            length = path_length_m(path)
            grid = self.grid_path(length) if grid_search and grid_check else None
            if grid is not None and path_length_m(grid) < length:
                return MeanPath(grid, True, len(grid), PathMethod.GRID, time.perf_counter() - t0)
            return MeanPath(path, True, len(path), PathMethod.RRT, time.perf_counter() - t0)
        grid = self.grid_path() if grid_search else None
        if grid is not None:
            return MeanPath(grid, True, len(grid), PathMethod.GRID, time.perf_counter() - t0)
        reach = self.shortcut(pts) if len(pts) else s[None, :]
        path = np.vstack([reach, g[None, :]])
        return MeanPath(path, False, len(reach), PathMethod.FALLBACK, time.perf_counter() - t0)

    def grid_path(self, shorter_than_m: float | None = None) -> np.ndarray | None:
        """A shortest 8-connected path over the valid cells from start to goal, shortcut along
        lines of sight and starting / ending exactly at them; None if they are not connected.

        ``shorter_than_m``: only a path that could be shorter than this is looked for (the
        search is bounded, see ``cgsim.grid.search``); None when there is none.
        """
        start = self.frame.cells(self.start_xy)
        goal = self.frame.cells(self.goal_xy)
        if not (start[2] and goal[2]):
            return None
        max_cells = None
        if shorter_than_m is not None:
            # an octile path is at most 1/cos(22.5 deg) longer than the line of sight it is
            # shortcut to; the spare cells cover the exact start and goal inside their cells
            max_cells = OCTILE_STRETCH * shorter_than_m * self._inv_res + BOUND_SPARE_CELLS
        cells = cell_path(
            self.valid, (int(start[1]), int(start[0])), (int(goal[1]), int(goal[0])), max_cells
        )
        if cells is None:
            return None
        xy = self.frame.cell_to_world(straight_runs_removed(cells)[:, ::-1])
        xy[0], xy[-1] = self.start_xy, self.goal_xy
        return self.shortcut(xy)

    def _rrt_star(
        self,
        time_budget_s: float,
        range_m: float,
        goal_bias: float,
        iterations: int | None = None,
        seed: int = 1,
        k_nearest: bool = False,
    ) -> tuple[np.ndarray, bool]:
        # Re-seeding OMPL restarts the seed sequence its RNGs draw from, so the planner and
        # sampler created below get the same streams for the same seed, whatever ran before.
        ou.RNG.setSeed(max(1, int(seed)))
        x0, y0, x1, y1 = self._bounds()
        space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, x0)
        bounds.setHigh(0, x1)
        bounds.setLow(1, y0)
        bounds.setHigh(1, y1)
        space.setBounds(bounds)
        ss = og.SimpleSetup(space)
        si = ss.getSpaceInformation()
        ss.setStateValidityChecker(lambda st: self._clearance(st[0], st[1]) > 0.0)
        validator = _SegmentValidator(si, self)
        si.setMotionValidator(validator)
        start, goal = space.allocState(), space.allocState()
        start[0], start[1] = float(self.start_xy[0]), float(self.start_xy[1])
        goal[0], goal[1] = float(self.goal_xy[0]), float(self.goal_xy[1])
        ss.setStartAndGoalStates(start, goal, 0.5 * self._res)
        ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
        planner = og.RRTstar(si)
        planner.setRange(range_m)
        planner.setGoalBias(goal_bias)
        planner.setKNearest(k_nearest)
        ss.setPlanner(planner)
        deadline = time.perf_counter() + time_budget_s
        max_iterations = iterations if iterations is not None else 2**62

        def done() -> bool:
            return planner.numIterations() >= max_iterations or time.perf_counter() > deadline

        status = ss.solve(ob.PlannerTerminationCondition(done))
        if not bool(status):
            return np.zeros((0, 2)), False
        exact = bool(ss.haveExactSolutionPath())
        pts = np.array([(st[0], st[1]) for st in ss.getSolutionPath().getStates()], dtype=float)
        if exact:
            pts[-1] = self.goal_xy  # the goal region has a half-cell tolerance
        return pts, exact

    def _bounds(self) -> tuple[float, float, float, float]:
        h, w = self.frame.shape
        ox, oy = self.frame.origin_xy
        eps = 1e-6 * self._res
        return ox, oy, ox + w * self._res - eps, oy + h * self._res - eps


class _SegmentValidator(ob.MotionValidator):
    """OMPL motion validator delegating to :meth:`GridPlanner.segment_free`."""

    def __init__(self, si: ob.SpaceInformation, grid: GridPlanner):
        super().__init__(si)
        self._segment_free = grid.segment_free

    def checkMotion(self, s1, s2, *args) -> bool:  # noqa: N802 (OMPL's name)
        return self._segment_free(s1[0], s1[1], s2[0], s2[1])


def _rejoin(path_xy: np.ndarray, start_xy: np.ndarray, min_gap_m: float) -> np.ndarray:
    """The previous path re-started at ``start_xy``: jump onto its closest point, keep the rest.

    Vertices closer than ``min_gap_m`` to their predecessor are dropped (no zero-length spans).
    """
    p = np.asarray(path_xy, dtype=float)
    a, b = p[:-1], p[1:]
    ab = b - a
    den = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12)
    t = np.clip(np.einsum("ij,ij->i", start_xy - a, ab) / den, 0.0, 1.0)
    proj = a + ab * t[:, None]
    i = int(np.argmin(np.linalg.norm(proj - start_xy, axis=1)))
    pts = np.vstack([start_xy[None, :], proj[i][None, :], p[i + 1 :]])
    keep = [0]
    for j in range(1, len(pts)):
        if np.linalg.norm(pts[j] - pts[keep[-1]]) >= min_gap_m or j == len(pts) - 1:
            keep.append(j)
    if len(keep) >= 3 and np.linalg.norm(pts[keep[-1]] - pts[keep[-2]]) < min_gap_m:
        del keep[-2]  # the goal replaces a vertex just before it
    pts = pts[keep]
    # Drop leading vertices behind the drone (the next one lies the other way): going back to
    # them would put a hairpin at the start, and the curvature speed limit would then pin the
    # reference near standstill, replan after replan. The caller re-checks the path is free.
    while len(pts) > 2 and np.dot(pts[1] - pts[0], pts[2] - pts[0]) < 0.0:
        pts = np.delete(pts, 1, axis=0)
    return pts
