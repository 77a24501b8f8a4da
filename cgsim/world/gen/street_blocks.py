"""City blocks: a seeded street grid whose blocks hold solid buildings, courtyard buildings
(sometimes with an entrance, which makes a dead end), pairs split by an alley, or open squares.

Streets run along the map border too, so every street is reachable; all streets, alleys,
courtyards and entrances are at least 1.2 m wide.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cgsim.tables import Checked, setting
from cgsim.world.gen.common import MIN_GAP_M, gap_cells, grid_shape, require, to_cells

KIND = "street_blocks"


@dataclass(frozen=True)
class StreetBlocksParams(Checked):
    """Parameters of the street-blocks generator (metres unless named otherwise)."""

    where = f"generator {KIND!r}"

    resolution_m: float = setting(0.2, gt=0)
    size_m: float = setting(28.0, gt=0)
    size_y_m: float | None = setting(None, gt=0)
    street_min_m: float = setting(2.0, ge=MIN_GAP_M)
    street_max_m: float = 3.6
    block_min_m: float = setting(4.0, gt=0)
    block_max_m: float = 9.0
    courtyard_prob: float = setting(0.35, ge=0, le=1)
    """Chance that a block is a ring building around a courtyard."""
    entrance_prob: float = setting(0.6, ge=0, le=1)
    """Chance that a courtyard has an entrance from the street (a dead end for a planner)."""
    split_prob: float = setting(0.3, ge=0, le=1)
    """Chance that a solid block is split in two by an alley."""
    square_prob: float = setting(0.08, ge=0, le=1)
    """Chance that a block is left open (a town square)."""
    ring_min_m: float = setting(1.0, gt=0)
    """Thinnest wall of a courtyard building."""
    setback_max_m: float = setting(0.4, ge=0)
    """Largest random setback of a building from its block edge."""

    def __post_init__(self) -> None:
        super().__post_init__()
        require(
            self.street_max_m >= self.street_min_m,
            KIND,
            "street_max_m",
            self.street_max_m,
            "must be >= street_min_m",
        )
        require(
            self.block_max_m >= self.block_min_m,
            KIND,
            "block_max_m",
            self.block_max_m,
            "must be >= block_min_m",
        )


def _partition(
    rng: np.random.Generator, n: int, street: tuple[int, int], block: tuple[int, int]
) -> list[tuple[int, int]]:
    """Block intervals [a, b) along an axis of ``n`` cells, separated by and framed with streets."""
    blocks = []
    pos = int(rng.integers(street[0], street[1] + 1))
    while True:
        length = int(rng.integers(block[0], block[1] + 1))
        end_street = street[0]
        if pos + length + end_street > n:
            length = n - end_street - pos  # shrink the last block to fit, or drop it
            if length < block[0]:
                break
        blocks.append((pos, pos + length))
        pos += length + int(rng.integers(street[0], street[1] + 1))
        if pos + block[0] + street[0] > n:
            break
    return blocks


def generate_street_blocks(seed: int, p: StreetBlocksParams) -> np.ndarray:
    """Occupancy (H, W) bool of a street-blocks map; see :class:`StreetBlocksParams`."""
    rng = np.random.default_rng(seed)
    res = p.resolution_m
    size_y = p.size_y_m if p.size_y_m is not None else p.size_m
    h, w = grid_shape(p.size_m, size_y, res)
    occ = np.zeros((h, w), dtype=bool)
    street = (
        gap_cells(p.street_min_m, res),
        max(gap_cells(p.street_min_m, res), to_cells(p.street_max_m, res)),
    )
    block = (max(1, to_cells(p.block_min_m, res)), max(1, to_cells(p.block_max_m, res)))
    xs = _partition(rng, w, street, block)
    ys = _partition(rng, h, street, block)
    gap = gap_cells(MIN_GAP_M, res)
    setback_max = to_cells(p.setback_max_m, res)
    ring_min = max(1, to_cells(p.ring_min_m, res))
    for y0, y1 in ys:
        for x0, x1 in xs:
            sb = rng.integers(0, setback_max + 1, size=4)  # west, east, south, north
            bx0, bx1, by0, by1 = x0 + sb[0], x1 - sb[1], y0 + sb[2], y1 - sb[3]
            if bx1 - bx0 < 1 or by1 - by0 < 1:
                continue
            u = rng.random()
            bw, bh = bx1 - bx0, by1 - by0
            if u < p.square_prob:
                continue
            if u < p.square_prob + p.courtyard_prob and min(bw, bh) >= 2 * ring_min + gap + 2:
                _courtyard(occ, rng, bx0, by0, bx1, by1, ring_min, gap, p.entrance_prob)
            elif rng.random() < p.split_prob and max(bw, bh) >= 2 + gap + 2:
                occ[by0:by1, bx0:bx1] = True
                if bw >= bh:  # alley north-south through the longer side
                    a = int(rng.integers(bx0 + 1, bx1 - gap - 1 + 1))
                    occ[by0:by1, a : a + gap] = False
                else:
                    a = int(rng.integers(by0 + 1, by1 - gap - 1 + 1))
                    occ[a : a + gap, bx0:bx1] = False
            else:
                occ[by0:by1, bx0:bx1] = True
    return occ


def _courtyard(
    occ: np.ndarray,
    rng: np.random.Generator,
    x0: int,
    y0: int,
    x1: int,
    y1: int,
    ring_min: int,
    gap: int,
    entrance_prob: float,
) -> None:
    """A ring building on [x0, x1) x [y0, y1) around a courtyard, maybe with one entrance."""
    occ[y0:y1, x0:x1] = True
    max_ring_x = (x1 - x0 - gap) // 2
    max_ring_y = (y1 - y0 - gap) // 2
    tx = int(rng.integers(ring_min, max(ring_min, min(max_ring_x, 2 * ring_min)) + 1))
    ty = int(rng.integers(ring_min, max(ring_min, min(max_ring_y, 2 * ring_min)) + 1))
    cx0, cx1, cy0, cy1 = x0 + tx, x1 - tx, y0 + ty, y1 - ty
    occ[cy0:cy1, cx0:cx1] = False
    if rng.random() >= entrance_prob:
        return
    side = int(rng.integers(4))  # 0 south, 1 north, 2 west, 3 east
    if side < 2:
        if cx1 - cx0 < gap:
            return
        a = int(rng.integers(cx0, cx1 - gap + 1))
        rows = slice(y0, cy0) if side == 0 else slice(cy1, y1)
        occ[rows, a : a + gap] = False
    else:
        if cy1 - cy0 < gap:
            return
        a = int(rng.integers(cy0, cy1 - gap + 1))
        cols = slice(x0, cx0) if side == 2 else slice(cx1, x1)
        occ[a : a + gap, cols] = False
