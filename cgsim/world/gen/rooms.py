"""An indoor floor plan: an outer wall, rooms made by seeded recursive division, and a door in
every dividing wall (sometimes two, which adds loops), plus optional furniture blocks.

Each dividing wall gets a door and later walls never land on an earlier door, so every room is
reachable from every other. Rooms are at least ``min_room_m`` across; doors at least 1.2 m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cgsim.tables import Checked, setting
from cgsim.world.gen.common import (
    MIN_GAP_M,
    gap_cells,
    grid_shape,
    rect_is_clear,
    require,
    to_cells,
)

KIND = "rooms"


@dataclass(frozen=True)
class RoomsParams(Checked):
    """Parameters of the rooms generator (metres unless named otherwise)."""

    where = f"generator {KIND!r}"

    resolution_m: float = setting(0.2, gt=0)
    size_m: float = setting(24.0, gt=0)
    size_y_m: float | None = setting(None, gt=0)
    min_room_m: float = setting(3.0, ge=MIN_GAP_M)
    max_room_m: float = 8.0
    """Rooms larger than this (on either side) are always divided further."""
    stop_prob: float = setting(0.3, ge=0, le=1)
    """Chance of keeping a room whole once it is no larger than ``max_room_m``."""
    wall_m: float = setting(0.2, gt=0)
    door_min_m: float = setting(1.2, ge=MIN_GAP_M)
    door_max_m: float = 1.8
    extra_door_prob: float = setting(0.2, ge=0, le=1)
    furniture_prob: float = setting(0.4, ge=0, le=1)
    """Chance that a room gets a furniture block (kept >= 1.2 m from walls and other blocks)."""
    outer_wall: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        require(
            self.max_room_m >= self.min_room_m,
            KIND,
            "max_room_m",
            self.max_room_m,
            "must be >= min_room_m",
        )
        require(
            self.door_min_m <= self.door_max_m <= self.min_room_m,
            KIND,
            "door_max_m",
            self.door_max_m,
            "must be >= door_min_m and <= min_room_m",
        )


@dataclass
class _Divider:
    """The recursive division's working state (cells)."""

    occ: np.ndarray
    rng: np.random.Generator
    wall: int
    min_room: int
    max_room: int
    door: tuple[int, int]
    p: RoomsParams
    doors_h: list[tuple[int, int, int]]  # doors in horizontal walls: (wall row0, x lo, x hi)
    doors_v: list[tuple[int, int, int]]  # doors in vertical walls: (wall col0, y lo, y hi)
    leaves: list[tuple[int, int, int, int]]

    def _ok_vertical(self, c: int, y0: int, y1: int) -> bool:
        """A vertical wall at columns [c, c+wall) must not touch a door in the walls it meets."""
        t = self.wall
        return not any(
            (r + t == y0 or r == y1) and lo - 1 < c + t and c < hi + 1 for r, lo, hi in self.doors_h
        )

    def _ok_horizontal(self, r: int, x0: int, x1: int) -> bool:
        t = self.wall
        return not any(
            (c + t == x0 or c == x1) and lo - 1 < r + t and r < hi + 1 for c, lo, hi in self.doors_v
        )

    def divide(self, x0: int, y0: int, x1: int, y1: int) -> None:
        """Divide the free room [x0, x1) x [y0, y1) or keep it as a leaf."""
        w, h = x1 - x0, y1 - y0
        t, m = self.wall, self.min_room
        can_v, can_h = w >= 2 * m + t, h >= 2 * m + t
        small = w <= self.max_room and h <= self.max_room
        if not (can_v or can_h) or (small and self.rng.random() < self.p.stop_prob):
            self.leaves.append((x0, y0, x1, y1))
            return
        axes = ["v", "h"] if (w > h or (w == h and self.rng.random() < 0.5)) else ["h", "v"]
        for axis in axes:
            if axis == "v" and can_v:
                cands = [c for c in range(x0 + m, x1 - m - t + 1) if self._ok_vertical(c, y0, y1)]
                if cands:
                    c = int(self.rng.choice(cands))
                    self.occ[y0:y1, c : c + t] = True
                    cols = slice(c, c + t)
                    self._doors(
                        self.doors_v, c, y0, y1, lambda lo, hi, s=cols: self._clear(lo, hi, s)
                    )
                    self.divide(x0, y0, c, y1)
                    self.divide(c + t, y0, x1, y1)
                    return
            if axis == "h" and can_h:
                cands = [r for r in range(y0 + m, y1 - m - t + 1) if self._ok_horizontal(r, x0, x1)]
                if cands:
                    r = int(self.rng.choice(cands))
                    self.occ[r : r + t, x0:x1] = True
                    rows = slice(r, r + t)
                    self._doors(
                        self.doors_h, r, x0, x1, lambda lo, hi, s=rows: self._clear(s, lo, hi)
                    )
                    self.divide(x0, y0, x1, r)
                    self.divide(x0, r + t, x1, y1)
                    return
        self.leaves.append((x0, y0, x1, y1))

    def _clear(self, a: int | slice, b: int | slice, c: int | slice) -> None:
        """Clear a door: (lo, hi, cols) in a vertical wall or (rows, lo, hi) in a horizontal one."""
        if isinstance(c, slice):
            self.occ[a:b, c] = False
        else:
            self.occ[a, b:c] = False

    def _doors(self, store: list, at: int, lo: int, hi: int, cut) -> None:
        """Cut one door (two with ``extra_door_prob``) along the wall span [lo, hi)."""
        n = 2 if self.rng.random() < self.p.extra_door_prob else 1
        taken: list[tuple[int, int]] = []
        for _ in range(n):
            d = int(self.rng.integers(self.door[0], self.door[1] + 1))
            if hi - lo < d:
                d = hi - lo
            for _try in range(10):
                a = int(self.rng.integers(lo, hi - d + 1))
                if all(a + d + 1 < b0 or b1 + 1 < a for b0, b1 in taken):
                    cut(a, a + d)
                    taken.append((a, a + d))
                    store.append((at, a, a + d))
                    break


def generate_rooms(seed: int, p: RoomsParams) -> np.ndarray:
    """Occupancy (H, W) bool of a floor plan; see :class:`RoomsParams`."""
    rng = np.random.default_rng(seed)
    res = p.resolution_m
    size_y = p.size_y_m if p.size_y_m is not None else p.size_m
    h, w = grid_shape(p.size_m, size_y, res)
    occ = np.zeros((h, w), dtype=bool)
    t = max(1, to_cells(p.wall_m, res))
    b = t if p.outer_wall else 0
    if b:
        occ[:b, :] = occ[-b:, :] = True
        occ[:, :b] = occ[:, -b:] = True
    gap = gap_cells(MIN_GAP_M, res)
    div = _Divider(
        occ=occ,
        rng=rng,
        wall=t,
        min_room=max(gap, to_cells(p.min_room_m, res)),
        max_room=to_cells(p.max_room_m, res),
        door=(
            gap_cells(p.door_min_m, res),
            max(gap_cells(p.door_min_m, res), to_cells(p.door_max_m, res)),
        ),
        p=p,
        doors_h=[],
        doors_v=[],
        leaves=[],
    )
    div.divide(b, b, w - b, h - b)
    for x0, y0, x1, y1 in div.leaves:
        if rng.random() >= p.furniture_prob:
            continue
        for _try in range(10):
            fw = max(1, to_cells(rng.uniform(0.4, 1.6), res))
            fh = max(1, to_cells(rng.uniform(0.4, 1.6), res))
            if x1 - x0 - fw - 2 * gap < 0 or y1 - y0 - fh - 2 * gap < 0:
                continue
            fx = int(rng.integers(x0 + gap, x1 - gap - fw + 1))
            fy = int(rng.integers(y0 + gap, y1 - gap - fh + 1))
            if rect_is_clear(occ, fx, fy, fx + fw, fy + fh, gap):
                occ[fy : fy + fh, fx : fx + fw] = True
                break
    return occ
