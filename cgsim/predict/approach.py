"""Approach contexts: what a flight towards a goal has seen when the predictor is asked.

A random walk sees a tile from inside; a flight sees it from behind, along its way to the goal,
with the unknown part ahead. So an approach picks a start and a goal in free space (the goal
``min_goal_m``-``max_goal_m`` away and reachable), takes a route from the start towards it, and
scans every ``step_m`` along the route until it stops:

- ``shortest``: the shortest grid path on the true map (cells ``clearance_m`` from obstacles,
  string-pulled, so its corners are where it bends round an obstacle); it stops
  ``stop_before_min_m``-``stop_before_max_m`` (2-4 m) before a random corner (``bend_stop_prob``
  of the time), or at a random 15-100 % of the path.
- ``straight`` (``straight_fraction`` of the approaches): straight at the goal, as a planner that
  takes unknown space for free flies before it meets anything; it stops 2-4 m before the point
  where the line comes within ``clearance_m`` of an obstacle (or at a random 15-100 % of a free
  line).

A family world (:mod:`cgsim.world.families`) flies its own task instead: its start and goal, and
a straight approach stops ``stop_before_*`` before the structure's mouth, closed or open alike.

The tile is then placed the way the ``cg`` provider places its window: the drone
``behind_min``-``behind_max`` of a tile from its back edge along the direction to the goal.
Scans are the sensor's beams (360 beams of 4 m, :func:`cgsim.mapping.raycast_grid`) integrated
by :meth:`cgsim.mapping.ContextMap.integrate_beams`, as for the random walks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra

from cgsim.errors import ConfigError
from cgsim.grid.search import grid_graph, string_pull
from cgsim.mapping.context import ContextMap
from cgsim.mapping.raycast import raycast_grid
from cgsim.tables import Checked, setting
from cgsim.world.families import FamilyTask
from cgsim.world.grid import OccupancyMap


@dataclass(frozen=True)
class ApproachConfig(Checked):
    """An approach flight that gives a training context."""

    where = "approach contexts"
    prefix = "contexts.approach"

    n_beams: int = setting(360, ge=1)
    max_range_m: float = setting(4.0, gt=0)
    step_m: float = setting(0.5, gt=0)
    """Distance between scans along the route."""
    clearance_m: float = setting(0.3, ge=0)
    """The route keeps this far from obstacles (drone radius plus margin, as the flights)."""
    min_goal_m: float = setting(4.0, gt=0)
    max_goal_m: float = setting(20.0, gt=0)
    """Straight-line distance from start to goal."""
    region_cells: int = setting(160, ge=16)
    """Start, goal and route lie in a square of this many cells, placed at random over a random
    free cell of the map."""
    straight_fraction: float = setting(0.3, ge=0, le=1)
    bend_stop_prob: float = setting(0.8, ge=0, le=1)
    """Chance that a bending shortest path stops before a corner (else at a random fraction)."""
    stop_before_min_m: float = setting(2.0, ge=0)
    stop_before_max_m: float = setting(4.0, ge=0)
    behind_min: float = setting(0.1, ge=0, le=0.5)
    behind_max: float = setting(0.4, ge=0, le=0.5)
    """Where the drone sits in its tile along the goal direction (0 = back edge)."""
    lateral_jitter: float = setting(0.15, ge=0, le=0.5)
    """Random sideways shift of the tile, as a fraction of its side."""

    def __post_init__(self) -> None:
        super().__post_init__()
        for lo, hi in (
            ("min_goal_m", "max_goal_m"),
            ("stop_before_min_m", "stop_before_max_m"),
            ("behind_min", "behind_max"),
        ):
            if getattr(self, hi) < getattr(self, lo):
                raise ConfigError(
                    f"{self.where}: field '{self.prefix}.{hi}' = {getattr(self, hi)!r}: "
                    f"must be >= {self.prefix}.{lo} = {getattr(self, lo)!r}"
                )


@dataclass(frozen=True)
class ContextsConfig(Checked):
    """How training tiles are observed: the ``[contexts]`` table of a split file."""

    where = "split file"
    prefix = "contexts"

    approach_fraction: float = setting(0.0, ge=0, le=1)
    """Share of tiles observed by an approach flight; the rest by a random sensing walk."""
    approach: ApproachConfig = field(default_factory=ApproachConfig)


@dataclass
class ApproachFlight:
    """One approach, in metres on the map it was flown on (origin 0, 0)."""

    route: str
    """'shortest' or 'straight'."""
    start_xy: np.ndarray  # (2,)
    goal_xy: np.ndarray  # (2,)
    path_xy: np.ndarray  # (M, 2) the whole route's polyline, start to goal (or line end)
    poses_xy: np.ndarray  # (N, 2) where it scanned, in order; the last is where it stopped
    context: ContextMap
    """What the scans observed, on the flight's map."""


def safe_cells(occupied: np.ndarray, cell_m: float, clearance_m: float) -> np.ndarray:
    """(H, W) bool: cells whose centre lies at least ``clearance_m`` from every occupied cell
    centre (and are free)."""
    return ndimage.distance_transform_edt(~occupied) * cell_m >= max(clearance_m, cell_m)


def fly_approach(
    occupied: np.ndarray,
    cell_m: float,
    rng: np.random.Generator,
    cfg: ApproachConfig,
    task: FamilyTask | None = None,
) -> ApproachFlight | None:
    """An approach over ``occupied`` (H, W; the whole map it may use), from ``task``'s start
    to its goal when given; None when no start with a reachable goal at the asked distance is
    found."""
    safe = safe_cells(occupied, cell_m, cfg.clearance_m)
    cand = np.flatnonzero(safe)
    if cand.size == 0:
        return None
    h, w = safe.shape
    graph = grid_graph(safe)
    if task is not None:
        s, g = (
            int(xy[1] / cell_m) * w + int(xy[0] / cell_m) for xy in (task.start_xy, task.goal_xy)
        )
        dist, pred = dijkstra(graph, directed=True, indices=s, return_predecessors=True)
        if not (safe.flat[s] and np.isfinite(dist[g])):
            return None
    else:
        for _ in range(4):  # a start in a small pocket has no goal far enough: try another
            s = int(rng.choice(cand))
            dist, pred = dijkstra(graph, directed=True, indices=s, return_predecessors=True)
            sy, sx = divmod(s, w)
            gy, gx = np.divmod(np.arange(h * w), w)
            straight_m = np.hypot(gy - sy, gx - sx) * cell_m
            ok = np.isfinite(dist) & (straight_m >= cfg.min_goal_m)
            goals = np.flatnonzero(ok & (straight_m <= cfg.max_goal_m))
            if goals.size:
                g = int(rng.choice(goals))
                break
        else:
            return None
    chain = [g]
    while chain[-1] != s:
        chain.append(int(pred[chain[-1]]))
    cells = np.stack(np.divmod(np.asarray(chain[::-1]), w), axis=1)  # (N, 2) [iy, ix]
    corners = string_pull(cells, safe)
    path_xy = (corners[:, ::-1] + 0.5) * cell_m
    start_xy, goal_xy = path_xy[0].copy(), path_xy[-1].copy()
    if rng.random() < cfg.straight_fraction:
        route = "straight"
        mouth_m = None if task is None else task.mouth_along_m
        path_xy, stop_m = _straight_route(occupied, cell_m, start_xy, goal_xy, rng, cfg, mouth_m)
    else:
        route = "shortest"
        stop_m = _shortest_stop(path_xy, rng, cfg)
    poses = _poses_along(path_xy, stop_m, cfg.step_m, rng)
    context = _scan(occupied, cell_m, poses, cfg)
    return ApproachFlight(route, start_xy, goal_xy, path_xy, poses, context)


def _arc_lengths(path_xy: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path_xy, axis=0).T))])


def _shortest_stop(path_xy: np.ndarray, rng: np.random.Generator, cfg: ApproachConfig) -> float:
    """Arc length to stop at: before a random corner of the path, or a random fraction of it."""
    s = _arc_lengths(path_xy)
    bends = s[1:-1]
    if bends.size and rng.random() < cfg.bend_stop_prob:
        before = rng.uniform(cfg.stop_before_min_m, cfg.stop_before_max_m)
        return max(0.0, float(rng.choice(bends)) - before)
    return float(rng.uniform(0.15, 1.0) * s[-1])


def _straight_route(
    occupied: np.ndarray,
    cell_m: float,
    start_xy: np.ndarray,
    goal_xy: np.ndarray,
    rng: np.random.Generator,
    cfg: ApproachConfig,
    mouth_m: float | None = None,
) -> tuple[np.ndarray, float]:
    """The line start -> goal cut where it comes within ``clearance_m`` of an obstacle, and the
    arc length to stop at on it: before the obstacle, or before ``mouth_m`` (a family task's
    mouth, whether the way through it is blocked or not) when that comes first."""
    length = float(np.hypot(*(goal_xy - start_xy)))
    t = np.linspace(0.0, 1.0, max(2, int(np.ceil(4 * length / cell_m))))
    pts = start_xy + np.outer(t, goal_xy - start_xy)
    ix = np.clip((pts[:, 0] / cell_m).astype(int), 0, occupied.shape[1] - 1)
    iy = np.clip((pts[:, 1] / cell_m).astype(int), 0, occupied.shape[0] - 1)
    near = ndimage.distance_transform_edt(~occupied)[iy, ix] * cell_m < cfg.clearance_m
    if not near.any() and mouth_m is None:
        return np.stack([start_xy, goal_xy]), float(rng.uniform(0.15, 1.0) * length)
    cut = int(np.argmax(near)) if near.any() else len(t) - 1
    blocked_m = float(t[cut] * length)
    before = rng.uniform(cfg.stop_before_min_m, cfg.stop_before_max_m)
    stop_ref_m = blocked_m if mouth_m is None else min(blocked_m, mouth_m)
    return np.stack([start_xy, pts[cut]]), max(0.0, stop_ref_m - before)


def _poses_along(
    path_xy: np.ndarray, stop_m: float, step_m: float, rng: np.random.Generator
) -> np.ndarray:
    """Scan poses from the start to arc length ``stop_m`` every ~``step_m`` (jittered), the stop
    itself last."""
    s = _arc_lengths(path_xy)
    stop_m = float(np.clip(stop_m, 0.0, s[-1]))
    marks = [0.0]
    while marks[-1] + step_m < stop_m:
        marks.append(marks[-1] + step_m * rng.uniform(0.7, 1.3))
    marks = [m for m in marks if m < stop_m] + [stop_m]
    x = np.interp(marks, s, path_xy[:, 0])
    y = np.interp(marks, s, path_xy[:, 1])
    return np.stack([x, y], axis=1)


def _scan(
    occupied: np.ndarray, cell_m: float, poses_xy: np.ndarray, cfg: ApproachConfig
) -> ContextMap:
    world = OccupancyMap(occupied, cell_m)
    context = ContextMap(occupied.shape, cell_m)
    angles = np.linspace(-np.pi, np.pi, cfg.n_beams, endpoint=False)
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    for pos in poses_xy:
        ranges, hit = raycast_grid(world, pos, angles, cfg.max_range_m)
        context.integrate_beams(pos, pos + ranges[:, None] * dirs, hit)
    return context


def approach_window(
    flight: ApproachFlight,
    shape: tuple[int, int],
    tile: int,
    cell_m: float,
    rng: np.random.Generator,
    cfg: ApproachConfig,
) -> tuple[slice, slice]:
    """The (rows, cols) tile the predictor would be asked for at the end of ``flight``: the
    drone ``behind_*`` from the back edge along the goal direction, shifted sideways at random,
    kept inside a map of ``shape`` (which must be at least a tile on each side)."""
    here = flight.poses_xy[-1]
    to_goal = flight.goal_xy - here
    d = float(np.hypot(*to_goal))
    if d > 1e-9:
        unit = to_goal / d
    else:  # stopped on the goal: any direction
        a = rng.uniform(0, 2 * np.pi)
        unit = np.array([np.cos(a), np.sin(a)])
    side = np.array([-unit[1], unit[0]])
    ahead = tile * (0.5 - rng.uniform(cfg.behind_min, cfg.behind_max))
    sideways = tile * rng.uniform(-cfg.lateral_jitter, cfg.lateral_jitter)
    cx, cy = here / cell_m + unit * ahead + side * sideways
    x0 = int(np.clip(round(cx - tile / 2), 0, shape[1] - tile))
    y0 = int(np.clip(round(cy - tile / 2), 0, shape[0] - tile))
    return slice(y0, y0 + tile), slice(x0, x0 + tile)


def approach_tile(
    occupied: np.ndarray,
    free_cells: np.ndarray,
    tile: int,
    cell_m: float,
    rng: np.random.Generator,
    cfg: ApproachConfig,
    task: FamilyTask | None = None,
) -> tuple[np.ndarray, np.ndarray] | None:
    """(truth (T, T) bool, context (T, T) int8) of one approach in a ``region_cells`` square
    around a random cell of ``free_cells`` (flat indices of free cells of ``occupied``, which is
    at least a tile on each side); None when no approach fits there. With ``task`` (a family
    world's, in the map's metres) the approach flies that task over the whole map."""
    h, w = occupied.shape
    if task is not None:
        region = occupied
    else:
        iy, ix = divmod(int(rng.choice(free_cells)), w)
        side_y, side_x = min(h, max(tile, cfg.region_cells)), min(w, max(tile, cfg.region_cells))
        y0 = int(np.clip(iy - int(rng.integers(side_y)), 0, h - side_y))
        x0 = int(np.clip(ix - int(rng.integers(side_x)), 0, w - side_x))
        region = occupied[y0 : y0 + side_y, x0 : x0 + side_x]
    flight = fly_approach(region, cell_m, rng, cfg, task)
    if flight is None:
        return None
    box = approach_window(flight, region.shape, tile, cell_m, rng, cfg)
    return region[box], flight.context.state[box]
