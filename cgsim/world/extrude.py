"""Extrusion of an occupancy map to MuJoCo boxes, and the world's MJCF geoms.

:func:`extrude_boxes` covers the occupied cells with axis-aligned, non-overlapping boxes whose
union is exactly the occupied set, using the minimum rectangle partition of
:mod:`cgsim.world.rectangles` (fewer boxes make MuJoCo stepping and ray casts faster).
:func:`check_box_budget` refuses a map whose boxes would be too many before any of that work.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cgsim.errors import WorldError
from cgsim.world.grid import OccupancyMap
from cgsim.world.rectangles import (
    greedy_row_merge,
    min_rectangle_partition,
    partition_lower_bound,
)
from cgsim.world.spec import World

FLOOR_GEOM_GROUP = 0
OBSTACLE_GEOM_GROUP = 1
"""Obstacle boxes and boundary walls: the group the range sensor should cast against."""
MARKER_GEOM_GROUP = 2
"""Visual-only start/goal markers (no contacts)."""
FLOOR_GEOM_NAME = "floor"
START_MARKER_NAME = "start_marker"
GOAL_MARKER_NAME = "goal_marker"
BOUNDARY_WALL_NAMES = ("boundary_south", "boundary_north", "boundary_west", "boundary_east")
BOUNDARY_WALL_THICKNESS_M = 0.1
OBSTACLE_RGBA = "0.55 0.57 0.62 1"
MAX_BOXES = 20_000
"""Most obstacle boxes a world may have. MuJoCo's compile time grows faster than the count and
every scan casts against every box: past this a flight is impractical (the measurements:
``docs/notes/module-history.md``). The largest shipped map, Berlin at 1024x1024 cells, needs
5,693."""

__all__ = [
    "BOUNDARY_WALL_NAMES",
    "FLOOR_GEOM_GROUP",
    "FLOOR_GEOM_NAME",
    "GOAL_MARKER_NAME",
    "MARKER_GEOM_GROUP",
    "OBSTACLE_GEOM_GROUP",
    "START_MARKER_NAME",
    "MAX_BOXES",
    "BoxSet",
    "boxes_from_cells",
    "check_box_budget",
    "extrude_boxes",
    "greedy_row_merge",
    "world_geoms_xml",
]


@dataclass(frozen=True)
class BoxSet:
    """Axis-aligned boxes covering a map's occupied cells, in cells and in world metres."""

    cells: np.ndarray  # (N, 4) int64 [ix0, iy0, ix1, iy1), half-open cell rectangles
    """Cell rectangles; cell (ix, iy) is in box i iff ix0 <= ix < ix1 and iy0 <= iy < iy1."""
    center_w: np.ndarray  # (N, 3) world, m
    """Box centres; z is half the obstacle height (boxes stand on the floor)."""
    half_size: np.ndarray  # (N, 3) m
    """Half extents along x, y, z (MuJoCo box ``size``)."""

    def __len__(self) -> int:
        return int(self.cells.shape[0])


def extrude_boxes(
    map: OccupancyMap,  # noqa: A002 - public API name
    height_m: float,
    max_boxes: int = MAX_BOXES,
) -> BoxSet:
    """Boxes of height ``height_m`` standing on z = 0 whose union is exactly the occupied cells.

    Raises WorldError when more than ``max_boxes`` are needed (judged from the map first, so a
    hopeless map is refused before the partition)."""
    check_box_budget(map, max_boxes)
    cells = min_rectangle_partition(map.occupied)
    if len(cells) > max_boxes:
        raise WorldError(_too_many_boxes(map, f"{len(cells):,}", max_boxes))
    return boxes_from_cells(map, cells, height_m)


def check_box_budget(map: OccupancyMap, max_boxes: int = MAX_BOXES) -> None:  # noqa: A002
    """Raise WorldError if ``map`` surely needs more than ``max_boxes`` boxes (a linear-time
    lower bound on the count, milliseconds even for 2000x2000 cells)."""
    at_least = partition_lower_bound(map.occupied)
    if at_least > max_boxes:
        raise WorldError(_too_many_boxes(map, f"at least {at_least:,}", max_boxes))


def _too_many_boxes(map: OccupancyMap, count: str, max_boxes: int) -> str:  # noqa: A002
    h, w = map.shape
    return (
        f"map {map.name or 'without a name'!r} ({w} x {h} cells of {map.resolution_m:g} m, "
        f"{int(map.occupied.sum()):,} occupied) needs {count} obstacle boxes, more than the "
        f"limit of {max_boxes:,} that MuJoCo compiles and ray-casts in reasonable time: "
        "resample it to coarser cells or crop it (fields map.resample_m and map.crop of a "
        "world TOML)"
    )


def boxes_from_cells(map: OccupancyMap, cells: np.ndarray, height_m: float) -> BoxSet:  # noqa: A002
    """World-frame boxes for cell rectangles ``cells`` (N, 4) on ``map``."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 4)
    res = map.resolution_m
    ox, oy = map.origin_xy
    lo = cells[:, :2] * res + np.array([ox, oy])
    hi = cells[:, 2:] * res + np.array([ox, oy])
    n = len(cells)
    center = np.column_stack([(lo + hi) / 2, np.full(n, height_m / 2)])
    half = np.column_stack([(hi - lo) / 2, np.full(n, height_m / 2)])
    return BoxSet(cells=cells, center_w=center, half_size=half)


def _f(v: float) -> str:
    return f"{v:.6g}"


def _vec(v: np.ndarray) -> str:
    return " ".join(_f(float(x)) for x in v)


def boundary_walls(
    map: OccupancyMap,  # noqa: A002 - public API name
    height_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The four walls standing just outside the map edges, in ``BOUNDARY_WALL_NAMES`` order
    (south, north, west, east): ``(centres (4, 3), half sizes (4, 3))`` in world metres. The
    south and north walls span the corners."""
    x0, y0, x1, y1 = map.bounds_m
    cx, cy, t, hz = (x0 + x1) / 2, (y0 + y1) / 2, BOUNDARY_WALL_THICKNESS_M, height_m / 2
    half_w, half_h = (x1 - x0) / 2 + t, (y1 - y0) / 2 + t
    center = [
        (cx, y0 - t / 2, hz),
        (cx, y1 + t / 2, hz),
        (x0 - t / 2, cy, hz),
        (x1 + t / 2, cy, hz),
    ]
    half = [(half_w, t / 2, hz), (half_w, t / 2, hz), (t / 2, half_h, hz), (t / 2, half_h, hz)]
    return np.array(center, dtype=float), np.array(half, dtype=float)


def world_geoms_xml(world: World, boxes: BoxSet | None = None) -> str:
    """MJCF elements to place inside ``<worldbody>``: floor, obstacles, boundary walls, markers.

    Floor: plane ``floor`` (group 0). Obstacles ``obstacle_<i>`` and the four boundary walls just
    outside the map edges: static boxes in ``OBSTACLE_GEOM_GROUP`` (contype=conaffinity=1).
    Start/goal: flat discs on the floor in ``MARKER_GEOM_GROUP`` with no contacts.
    """
    m = world.map
    hz = world.obstacle_height_m
    if boxes is None:
        boxes = extrude_boxes(m, hz)
    x0, y0, x1, y1 = m.bounds_m
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    lines = [
        f'<geom name="{FLOOR_GEOM_NAME}" type="plane" group="{FLOOR_GEOM_GROUP}" '
        f'pos="{_f(cx)} {_f(cy)} 0" size="{_f((x1 - x0) / 2 + 2)} {_f((y1 - y0) / 2 + 2)} 0.5" '
        f'contype="1" conaffinity="1" rgba="0.82 0.82 0.80 1"/>'
    ]
    obstacle = f'group="{OBSTACLE_GEOM_GROUP}" contype="1" conaffinity="1" rgba="{OBSTACLE_RGBA}"'
    for i in range(len(boxes)):
        lines.append(
            f'<geom name="obstacle_{i}" type="box" pos="{_vec(boxes.center_w[i])}" '
            f'size="{_vec(boxes.half_size[i])}" {obstacle}/>'
        )
    walls_center, walls_half = boundary_walls(m, hz)
    for name, pos, half in zip(BOUNDARY_WALL_NAMES, walls_center, walls_half, strict=True):
        lines.append(
            f'<geom name="{name}" type="box" pos="{_vec(pos)}" size="{_vec(half)}" {obstacle}/>'
        )
    for name, xy, rgba in (
        (START_MARKER_NAME, world.start_xy, "0.2 0.8 0.2 0.6"),
        (GOAL_MARKER_NAME, world.goal_xy, "0.9 0.2 0.2 0.6"),
    ):
        lines.append(
            f'<geom name="{name}" type="cylinder" pos="{_f(xy[0])} {_f(xy[1])} 0.005" '
            f'size="0.3 0.005" group="{MARKER_GEOM_GROUP}" contype="0" conaffinity="0" '
            f'rgba="{rgba}"/>'
        )
    return "\n".join(lines) + "\n"
