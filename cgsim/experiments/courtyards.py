"""Find U-shaped courtyards (dead ends) in a real map and turn them into sweep world entries.

A courtyard cell is a reachable free cell that sees walls within ``reach_m`` in most directions,
with the open directions forming one arc (the mouth). The start is placed outside the mouth, the
goal behind the back wall, so the straight line start -> goal runs into the U and the real path
must go round it. ``cgsim suite courtyards MAP`` prints TOML entries (the map is read with the
world loaders at its family's scale, :mod:`cgsim.world.scales`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from cgsim.run.metrics import shortest_path_length_m
from cgsim.world.build import read_map
from cgsim.world.grid import OccupancyMap
from cgsim.world.schema import MapSpec


@dataclass(frozen=True)
class CourtyardSearch:
    """Search parameters (metres unless named otherwise)."""

    reach_m: float = 8.0
    """Rays longer than this count as open."""
    n_rays: int = 16
    min_blocked: int = 11
    """Rays (of ``n_rays``) that must hit a wall within ``reach_m``."""
    max_open_rays: int = 5
    """Widest mouth, in rays (5 of 16 = 112 deg)."""
    stride_m: float = 0.6
    """Spacing of the candidate courtyard cells."""
    min_clearance_m: float = 0.8
    """Clearance of the courtyard cell, the start and the goal."""
    standoff_m: float = 6.0
    """Start distance beyond the mouth; goal distance behind the back wall (at most)."""
    margin_m: float = 5.0
    """Crop padding around start, goal and courtyard."""
    margin_step_m: float = 3.0
    """The margin grows by this (up to twice) while the crop lengthens the route round the U."""
    edge_clearance_m: float = 1.0
    """Routes are planned this far off the crop edges (the flown world walls them)."""
    max_crop_m: float = 48.0
    """Largest crop side."""
    min_detour: float = 1.4
    """Shortest path / straight distance needed to count as a dead end."""
    path_clearance_m: float = 0.3


@dataclass(frozen=True)
class Courtyard:
    """A dead-end crop: ``crop`` in cells of the full map (package frame, row 0 = south); start,
    goal and ``pocket_xy`` in metres in the crop's frame."""

    crop: tuple[int, int, int, int]
    start_xy: tuple[float, float]
    goal_xy: tuple[float, float]
    pocket_xy: tuple[float, float]
    blocked_rays: int
    detour: float
    """Shortest path length / straight-line distance."""

    def toml(self, name: str, map_ref: str, resolution_m: float | None = None) -> str:
        """A study's ``[[worlds]]`` entry (the world schema); ``resolution_m`` None: the map
        family's scale."""
        res = "" if resolution_m is None else f", resolution_m = {resolution_m}"
        return (
            f'[[worlds]]\nname = "{name}"\nfamily = "courtyard"\n'
            f'description = "U-shaped courtyard, detour x{self.detour:.2f}"\n'
            f"start = [{self.start_xy[0]:.2f}, {self.start_xy[1]:.2f}]\n"
            f"goal = [{self.goal_xy[0]:.2f}, {self.goal_xy[1]:.2f}]\n"
            f'map = {{ file = "{map_ref}", crop = {list(self.crop)}{res} }}\n'
        )


def ray_hits(occupied: np.ndarray, cells: np.ndarray, n_rays: int, reach: int) -> np.ndarray:
    """(K, R) distance in cells to the first occupied cell along each ray (``inf`` if none)."""
    h, w = occupied.shape
    angles = 2 * np.pi * np.arange(n_rays) / n_rays
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (R, 2) x, y
    steps = np.arange(1, reach + 1, dtype=float)
    pts = cells[:, None, None, :] + 0.5 + dirs[None, :, None, :] * steps[None, None, :, None]
    ix = np.floor(pts[..., 0]).astype(int)
    iy = np.floor(pts[..., 1]).astype(int)
    inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
    # off the map counts as open: a courtyard must be walled by buildings, not the map edge
    blocked = np.where(inside, occupied[np.clip(iy, 0, h - 1), np.clip(ix, 0, w - 1)], False)
    first = np.where(blocked.any(axis=2), blocked.argmax(axis=2) + 1, np.inf)
    return first


def _walled(hits_k: np.ndarray, mouth: np.ndarray, angles: np.ndarray) -> bool:
    """Both arms (90 deg either side of the mouth) and the back wall (180 deg) are hit."""
    mouth_angle = math.atan2(mouth[1], mouth[0])
    for offset in (0.5 * np.pi, np.pi, 1.5 * np.pi):
        nearest = np.argmin(np.abs(np.angle(np.exp(1j * (angles - mouth_angle - offset)))))
        if not np.isfinite(hits_k[nearest]):
            return False
    return True


def _one_arc(open_rays: np.ndarray) -> bool:
    """Whether the True entries of a circular boolean array form exactly one run."""
    if not open_rays.any() or open_rays.all():
        return False
    starts = open_rays & ~np.roll(open_rays, 1)
    return int(starts.sum()) == 1


def find_courtyards(
    world_map: OccupancyMap, search: CourtyardSearch | None = None, limit: int = 20
) -> list[Courtyard]:
    """Dead-end crops of ``world_map``, most enclosed first, at most one per ~crop area."""
    s = search or CourtyardSearch()
    res = world_map.resolution_m
    occ = world_map.occupied
    free = ~occ
    labels, _ = ndimage.label(free)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    main = labels == sizes.argmax()
    # the map edge counts as a wall (the sweep's worlds have boundary walls)
    clearance_m = ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1] * res
    ok = main & (clearance_m >= s.min_clearance_m)
    iy, ix = np.nonzero(ok)
    stride = max(1, round(s.stride_m / res))
    keep = (iy % stride == 0) & (ix % stride == 0)
    cells = np.stack([ix[keep], iy[keep]], axis=1)
    reach = int(round(s.reach_m / res))
    hits = np.concatenate(
        [
            ray_hits(occ, c, s.n_rays, reach)
            for c in np.array_split(cells, max(1, len(cells) // 2000))
        ]
    )
    n_blocked = np.isfinite(hits).sum(axis=1)
    order = np.argsort(-n_blocked, kind="stable")
    found: list[Courtyard] = []
    taken: list[np.ndarray] = []
    angles = 2 * np.pi * np.arange(s.n_rays) / s.n_rays
    for k in order:
        if n_blocked[k] < s.min_blocked or len(found) >= limit:
            break
        open_rays = ~np.isfinite(hits[k])
        if not _one_arc(open_rays) or open_rays.sum() > s.max_open_rays:
            continue
        cell = cells[k]
        if any(np.abs(cell - t).max() * res < s.max_crop_m / 2 for t in taken):
            continue
        mouth = np.array([np.cos(angles[open_rays]).sum(), np.sin(angles[open_rays]).sum()])
        mouth /= np.linalg.norm(mouth)
        if not _walled(hits[k], mouth, angles):
            continue  # an L-shaped corner, not a U
        court = _place(world_map, cell, mouth, hits[k], clearance_m, main, s, n_blocked[k])
        if court is not None:
            found.append(court)
            taken.append(cell)
    return found


def _march(
    start_xy: np.ndarray,
    direction: np.ndarray,
    world_map: OccupancyMap,
    clearance_m,
    mask,
    want: float,
    lo_m: float,
    hi_m: float,
) -> np.ndarray | None:
    """First point along the ray, between lo_m and hi_m, in ``mask`` with clearance >= want."""
    for dist in np.arange(lo_m, hi_m, world_map.resolution_m):
        p = start_xy + direction * dist
        cx, cy = world_map.world_to_cell(p)
        if not world_map.contains_cell(np.array([cx, cy])):
            return None
        if mask[cy, cx] and clearance_m[cy, cx] >= want:
            return p
    return None


def _place(
    world_map, cell, mouth, hits_k, clearance_m, main, s: CourtyardSearch, n_blocked: int
) -> Courtyard | None:
    res = world_map.resolution_m
    pocket = world_map.cell_to_world(cell)
    # the back wall is the nearest hit opposite the mouth; the goal lies behind it
    start = _march(
        pocket,
        mouth,
        world_map,
        clearance_m,
        main,
        s.min_clearance_m + 0.4,
        s.reach_m,
        s.reach_m + 2 * s.standoff_m,
    )
    back_hits = hits_k[np.isfinite(hits_k)]
    goal = _march(
        pocket,
        -mouth,
        world_map,
        clearance_m,
        main,
        s.min_clearance_m,
        float(back_hits.min()) * res + 0.4,
        s.reach_m + s.standoff_m,
    )
    if start is None or goal is None:
        return None
    pts = np.stack([start, goal, pocket])
    straight = float(np.linalg.norm(goal - start))
    # grow the margin until the crop no longer forces a longer route round the U
    reference = _route_m(world_map, pts, s.margin_m + 3 * s.margin_step_m, s)
    if not math.isfinite(reference) or reference / straight < s.min_detour:
        return None
    for margin in s.margin_m + s.margin_step_m * np.arange(3):
        lo, size = _window(world_map, pts, margin)
        if (size * res > s.max_crop_m + 1e-9).any():
            return None
        path = _route_m(world_map, pts, margin, s)
        if path <= 1.05 * reference:
            break
    else:
        return None
    offset = lo * res
    start_c, goal_c = start - offset, goal - offset
    return Courtyard(
        crop=(int(lo[0]), int(lo[1]), int(size[0]), int(size[1])),
        start_xy=(round(float(start_c[0]), 2), round(float(start_c[1]), 2)),
        goal_xy=(round(float(goal_c[0]), 2), round(float(goal_c[1]), 2)),
        pocket_xy=(round(float(pocket[0] - offset[0]), 2), round(float(pocket[1] - offset[1]), 2)),
        blocked_rays=int(n_blocked),
        detour=round(path / straight, 3),
    )


def find_courtyards_multi(
    world_map: OccupancyMap,
    reaches_m=(8.0, 10.0, 12.0, 14.0),
    min_blocked: int = 10,
    min_separation_m: float = 10.0,
    limit: int = 10,
) -> list[Courtyard]:
    """Search at several ray reaches (small and large U's) and keep distinct pockets."""
    kept: list[tuple[np.ndarray, Courtyard]] = []
    for reach in reaches_m:
        search = CourtyardSearch(reach_m=reach, min_blocked=min_blocked)
        for court in find_courtyards(world_map, search, limit=4 * limit):
            pocket = np.add(court.pocket_xy, np.array(court.crop[:2]) * world_map.resolution_m)
            if all(np.linalg.norm(pocket - p) >= min_separation_m for p, _ in kept):
                kept.append((pocket, court))
    return [c for _, c in kept][:limit]


def _window(world_map: OccupancyMap, pts: np.ndarray, margin_m: float):
    """(lo (2,), size (2,)) cells of the box around ``pts`` plus ``margin_m``, on the map."""
    res = world_map.resolution_m
    h, w = world_map.shape
    lo = np.maximum(np.floor((pts.min(axis=0) - margin_m) / res).astype(int), 0)
    hi = np.minimum(np.ceil((pts.max(axis=0) + margin_m) / res).astype(int), [w, h])
    return lo, hi - lo


def _route_m(
    world_map: OccupancyMap, pts: np.ndarray, margin_m: float, s: CourtyardSearch
) -> float:
    """Shortest start -> goal path in the crop, kept ``edge_clearance_m`` off the crop's edges
    (the flown world has walls there)."""
    res = world_map.resolution_m
    lo, size = _window(world_map, pts, margin_m)
    sub = world_map.occupied[lo[1] : lo[1] + size[1], lo[0] : lo[0] + size[0]]
    ring = max(1, math.ceil(s.edge_clearance_m / res))
    padded = np.pad(sub, ring, constant_values=True)
    padded[ring:-ring, ring:-ring] = sub
    grid = OccupancyMap(padded, res)
    shift = (ring - lo) * res
    return shortest_path_length_m(grid, pts[0] + shift, pts[1] + shift, s.path_clearance_m)


def courtyard_entries(
    map_ref: str, resolution_m: float | None = None, limit: int = 10, prefix: str = "berlin_court"
) -> list[str]:
    """The ``[[worlds]]`` entries (TOML text) of the courtyards found in the map ``map_ref`` (a
    file or ``"shared:..."``), named ``<prefix>_<i>``; ``resolution_m`` None: the family's scale."""
    world_map = read_map(MapSpec(file=map_ref, resolution_m=resolution_m))
    courts = find_courtyards_multi(world_map, limit=limit)
    return [court.toml(f"{prefix}_{i}", map_ref, resolution_m) for i, court in enumerate(courts)]
