"""Traps: a field of varied dead ends and courtyards, each in its own random size and orientation.

Every trap is a U (a back wall and two arms around an interior open on one side, the mouth),
drawn with a seeded depth, width, wall thickness and rotation; some have inward lips at the mouth
(a bottle trap), some are courtyards (walls metres thick, like a building round a yard with one
entrance). Clutter blocks fill part of the rest. This is training data for the map predictor, so
the shapes vary from map to map where the ``dead_end`` generator keeps one U per preset.

Structures keep ``MIN_GAP_M`` (Euclidean) from each other and from the map border, the strip in
front of each mouth stays clear, and every mouth is at least ``mouth_min_m`` wide, so the free
space is connected and every gap admits the drone. Rotated shapes are rasterised cell by cell
(a cell is occupied when its centre lies in a wall).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cgsim.tables import Checked, setting
from cgsim.world.gen.common import MIN_GAP_M, gap_cells, grid_shape, near_cells, require

KIND = "traps"

Rect = tuple[float, float, float, float]
"""(u0, v0, u1, v1) in metres in a trap's frame: u from the mouth (0) towards the back, v across."""


@dataclass(frozen=True)
class TrapsParams(Checked):
    """Parameters of the traps generator (metres unless named otherwise)."""

    where = f"generator {KIND!r}"

    resolution_m: float = setting(0.2, gt=0)
    size_m: float = setting(32.0, gt=0)
    size_y_m: float | None = setting(None, gt=0)
    n_traps: int = setting(4, ge=0)
    """Traps tried per map (each kept only where it fits with the gaps)."""
    depth_min_m: float = setting(3.0, gt=0)
    depth_max_m: float = 10.0
    """Inner depth, mouth to back wall."""
    width_min_m: float = setting(3.0, ge=MIN_GAP_M)
    width_max_m: float = 8.0
    """Inner width across the mouth."""
    wall_min_m: float = setting(0.2, gt=0)
    wall_max_m: float = 0.6
    lip_prob: float = setting(0.35, ge=0, le=1)
    """Chance of inward lips at the mouth."""
    mouth_min_m: float = setting(1.6, ge=MIN_GAP_M)
    """Narrowest mouth lips may leave (above 1.2 m: a rotated raster loses up to a cell)."""
    courtyard_prob: float = setting(0.3, ge=0, le=1)
    """Chance that a trap is a courtyard: walls ``courtyard_wall_*`` thick."""
    courtyard_lip_prob: float = setting(0.7, ge=0, le=1)
    """Chance of lips on a courtyard (an entrance narrower than the yard)."""
    courtyard_wall_min_m: float = setting(1.0, gt=0)
    courtyard_wall_max_m: float = 3.0
    free_rotation_prob: float = setting(0.3, ge=0, le=1)
    """Chance of an arbitrary rotation; otherwise the mouth faces one of the four axes."""
    approach_clear_m: float = setting(3.0, ge=0)
    """Length of the strip in front of a mouth kept free of structures and clutter."""
    n_clutter: int = setting(14, ge=0)
    """Clutter blocks tried (kept only where they leave the gaps open)."""
    clutter_min_m: float = setting(0.4, gt=0)
    clutter_max_m: float = 2.0

    def __post_init__(self) -> None:
        super().__post_init__()
        for lo, hi in (
            ("depth_min_m", "depth_max_m"),
            ("width_min_m", "width_max_m"),
            ("wall_min_m", "wall_max_m"),
            ("courtyard_wall_min_m", "courtyard_wall_max_m"),
            ("clutter_min_m", "clutter_max_m"),
        ):
            require(
                getattr(self, hi) >= getattr(self, lo),
                KIND,
                hi,
                getattr(self, hi),
                f"must be >= {lo}",
            )


def trap_rects(depth: float, width: float, wall: float, lip: float) -> list[Rect]:
    """The walls of one U in its own frame: interior [0, depth] x [-width/2, width/2], open at
    u = 0 (the mouth); ``lip`` > 0 adds inward lips at the arm ends."""
    hw = width / 2
    rects = [
        (depth, -hw - wall, depth + wall, hw + wall),  # back wall
        (0.0, hw, depth, hw + wall),  # arms
        (0.0, -hw - wall, depth, -hw),
    ]
    if lip > 0:
        t = min(wall, depth / 2)
        rects += [(0.0, hw - lip, t, hw), (0.0, -hw, t, -hw + lip)]
    return rects


def rasterise(
    rects: list[Rect], centre_xy: np.ndarray, angle: float, shape: tuple[int, int], res: float
) -> np.ndarray:
    """(H, W) bool: cells whose centre lies in one of ``rects`` (a trap frame rotated by
    ``angle`` about the world point ``centre_xy``, which is the frame's origin)."""
    h, w = shape
    occ = np.zeros(shape, dtype=bool)
    c, s = math.cos(angle), math.sin(angle)
    reach = max(max(abs(r[0]), abs(r[1]), abs(r[2]), abs(r[3])) for r in rects) * math.sqrt(2)
    ix0 = max(0, int((centre_xy[0] - reach) / res))
    ix1 = min(w, int((centre_xy[0] + reach) / res) + 1)
    iy0 = max(0, int((centre_xy[1] - reach) / res))
    iy1 = min(h, int((centre_xy[1] + reach) / res) + 1)
    if ix1 <= ix0 or iy1 <= iy0:
        return occ
    xs = (np.arange(ix0, ix1) + 0.5) * res - centre_xy[0]
    ys = (np.arange(iy0, iy1) + 0.5) * res - centre_xy[1]
    dx, dy = np.meshgrid(xs, ys)
    u, v = c * dx + s * dy, -s * dx + c * dy  # world offset in the trap frame
    hit = np.zeros(dx.shape, dtype=bool)
    for u0, v0, u1, v1 in rects:
        hit |= (u >= u0) & (u < u1) & (v >= v0) & (v < v1)
    occ[iy0:iy1, ix0:ix1] = hit
    return occ


def generate_traps(seed: int, p: TrapsParams) -> np.ndarray:
    """Occupancy (H, W) bool of a traps map; see :class:`TrapsParams`."""
    rng = np.random.default_rng(seed)
    res = p.resolution_m
    size_y = p.size_y_m if p.size_y_m is not None else p.size_m
    h, w = grid_shape(p.size_m, size_y, res)
    occ = np.zeros((h, w), dtype=bool)
    gap = gap_cells(MIN_GAP_M, res)
    forbidden = np.zeros((h, w), dtype=bool)  # within the gap of a structure or the border
    forbidden[:gap], forbidden[-gap:], forbidden[:, :gap], forbidden[:, -gap:] = (True,) * 4
    reserved = np.zeros((h, w), dtype=bool)  # interiors and approach strips of placed traps
    approaches = np.zeros((h, w), dtype=bool)
    apart_cells = gap + 0.5  # cells nearer a structure than this stay free (its gap)
    for _ in range(p.n_traps):
        rects, interior, approach, angle = _draw_trap(rng, p)
        for _try in range(20):
            centre = rng.uniform([0.0, 0.0], [p.size_m, size_y])
            walls = rasterise(rects, centre, angle, (h, w), res)
            inside = rasterise([interior], centre, angle, (h, w), res)
            front = rasterise([approach], centre, angle, (h, w), res)
            keep_free = inside | front
            if not walls.any() or (walls & (forbidden | reserved)).any():
                continue
            if (keep_free & occ).any() or _touches_border(walls | keep_free, gap):
                continue
            occ |= walls
            forbidden |= near_cells(walls, apart_cells)
            reserved |= keep_free
            approaches |= front
            break
    _scatter_clutter(occ, forbidden, approaches, rng, p, apart_cells)
    return occ


def _draw_trap(rng: np.random.Generator, p: TrapsParams) -> tuple[list[Rect], Rect, Rect, float]:
    """(walls, interior, approach strip, rotation) of one random trap."""
    depth = rng.uniform(p.depth_min_m, p.depth_max_m)
    width = rng.uniform(p.width_min_m, p.width_max_m)
    courtyard = rng.random() < p.courtyard_prob
    lo, hi = (
        (p.courtyard_wall_min_m, p.courtyard_wall_max_m)
        if courtyard
        else (p.wall_min_m, p.wall_max_m)
    )
    wall = rng.uniform(lo, hi)
    angle = float(rng.integers(4)) * math.pi / 2
    if rng.random() < p.free_rotation_prob:
        angle += rng.uniform(-math.pi / 4, math.pi / 4)
        # a wall one cell thick, rotated, rasterises to diagonal-only steps that beams slip through
        wall = max(wall, 2.0 * p.resolution_m)
    lip = 0.0
    max_lip = (width - p.mouth_min_m) / 2
    if max_lip > 0.2 and rng.random() < (p.courtyard_lip_prob if courtyard else p.lip_prob):
        lip = rng.uniform(0.2, max_lip)
    hw = width / 2
    interior = (0.0, -hw, depth, hw)
    approach = (-p.approach_clear_m, -hw, 0.0, hw)
    # the frame's origin is the mouth; shift so the trap's middle sits at the drawn centre
    shift = (depth + wall) / 2
    walls = [
        (u0 - shift, v0, u1 - shift, v1) for u0, v0, u1, v1 in trap_rects(depth, width, wall, lip)
    ]
    interior = (interior[0] - shift, interior[1], interior[2] - shift, interior[3])
    approach = (approach[0] - shift, approach[1], approach[2] - shift, approach[3])
    return walls, interior, approach, angle


def _touches_border(mask: np.ndarray, gap: int) -> bool:
    """Whether any cell of ``mask`` lies within ``gap`` cells of the map border (or the shape was
    clipped by it)."""
    return bool(
        mask[:gap].any() or mask[-gap:].any() or mask[:, :gap].any() or mask[:, -gap:].any()
    )


def _scatter_clutter(
    occ: np.ndarray,
    forbidden: np.ndarray,
    approaches: np.ndarray,
    rng: np.random.Generator,
    p: TrapsParams,
    apart_cells: float,
) -> None:
    """Axis-aligned blocks outside every gap zone and approach strip (interiors are allowed:
    clutter inside a dead end keeps the gap to its walls)."""
    h, w = occ.shape
    res = p.resolution_m
    for _ in range(p.n_clutter):
        bw = max(1, round(rng.uniform(p.clutter_min_m, p.clutter_max_m) / res))
        bh = max(1, round(rng.uniform(p.clutter_min_m, p.clutter_max_m) / res))
        if w - bw <= 0 or h - bh <= 0:
            continue
        ix0, iy0 = int(rng.integers(0, w - bw)), int(rng.integers(0, h - bh))
        box = (slice(iy0, iy0 + bh), slice(ix0, ix0 + bw))
        if forbidden[box].any() or approaches[box].any():
            continue
        block = np.zeros_like(occ)
        block[box] = True
        occ |= block
        forbidden |= near_cells(block, apart_cells)
