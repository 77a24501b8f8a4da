"""The dead-end trap: a U-shaped barrier between start and goal whose mouth faces the start.

Layout: the canonical start is on the west side and the goal on the east side, both on the map's
middle row (see :func:`dead_end_endpoints`). The U sits between them with its closed back towards
the goal, so a drone flying straight for the goal enters the U and meets its back wall. Optional
lips turn the arm ends inwards (a bottle trap); seeded clutter blocks are scattered elsewhere.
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

KIND = "dead_end"


@dataclass(frozen=True)
class DeadEndParams(Checked):
    """Parameters of the dead-end generator (metres unless named otherwise)."""

    where = f"generator {KIND!r}"

    resolution_m: float = setting(0.2, gt=0)
    size_m: float = setting(24.0, gt=0)
    """East-west extent of the map."""
    size_y_m: float | None = setting(None, gt=0)
    """North-south extent (defaults to ``size_m``)."""
    u_width_m: float = setting(6.0, ge=MIN_GAP_M)
    """Inner width of the U across the start-goal line (north-south)."""
    u_depth_m: float = setting(4.5, gt=0)
    """Inner depth of the U along the start-goal line, mouth to back wall."""
    wall_m: float = setting(0.4, gt=0)
    """Thickness of the U's walls."""
    lip_m: float = setting(0.0, ge=0)
    """Length of inward lips at the arm ends (0 = plain U); the mouth stays >= 1.2 m wide."""
    center_x_frac: float = setting(0.55, gt=0, lt=1)
    """East-west position of the U's interior centre as a fraction of the map width."""
    jitter_m: float = setting(1.0, ge=0)
    """Seeded random shift of the U (north-south and east-west), up to this much."""
    endpoint_margin_m: float = 3.0
    """Distance of the canonical start and goal from the west and east map edges."""
    n_clutter: int = setting(10, ge=0)
    """Number of seeded clutter blocks tried (each kept only where it leaves the gaps open)."""
    clutter_min_m: float = setting(0.6, gt=0)
    clutter_max_m: float = 2.4

    def __post_init__(self) -> None:
        super().__post_init__()
        require(
            self.u_width_m - 2 * self.lip_m >= MIN_GAP_M,
            KIND,
            "lip_m",
            self.lip_m,
            f"leaves a mouth narrower than {MIN_GAP_M} m (u_width_m - 2*lip_m)",
        )
        require(
            self.clutter_min_m <= self.clutter_max_m,
            KIND,
            "clutter_min_m",
            self.clutter_min_m,
            "must be <= clutter_max_m",
        )


def dead_end_endpoints(
    size_m: float = 24.0, size_y_m: float | None = None, endpoint_margin_m: float = 3.0
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Canonical (start_xy, goal_xy) in metres for a dead-end map of this size (origin 0, 0)."""
    y = (size_y_m if size_y_m is not None else size_m) / 2
    return (endpoint_margin_m, y), (size_m - endpoint_margin_m, y)


def generate_dead_end(seed: int, p: DeadEndParams) -> np.ndarray:
    """Occupancy (H, W) bool of a dead-end map; see :class:`DeadEndParams`."""
    rng = np.random.default_rng(seed)
    res = p.resolution_m
    size_y = p.size_y_m if p.size_y_m is not None else p.size_m
    h, w = grid_shape(p.size_m, size_y, res)
    occ = np.zeros((h, w), dtype=bool)

    wall = max(1, to_cells(p.wall_m, res))
    inner_w = to_cells(p.u_width_m, res)
    inner_d = to_cells(p.u_depth_m, res)
    lip = to_cells(p.lip_m, res)
    jx, jy = rng.uniform(-p.jitter_m, p.jitter_m, size=2)
    cx = to_cells(p.center_x_frac * p.size_m + jx, res)
    cy = to_cells(size_y / 2 + jy, res)
    # interior [mouth_x, back_x) x [y_lo, y_hi); walls around it except on the west (mouth) side
    mouth_x, back_x = cx - inner_d // 2, cx - inner_d // 2 + inner_d
    y_lo, y_hi = cy - inner_w // 2, cy - inner_w // 2 + inner_w
    start_xy, goal_xy = dead_end_endpoints(p.size_m, size_y, p.endpoint_margin_m)
    sx, gx = to_cells(start_xy[0], res), to_cells(goal_xy[0], res)
    gap = gap_cells(MIN_GAP_M, res)
    require(
        mouth_x - sx >= gap
        and gx - (back_x + wall) >= gap
        and y_lo - wall >= gap
        and h - (y_hi + wall) >= gap,
        KIND,
        "u_width_m/u_depth_m",
        (p.u_width_m, p.u_depth_m),
        f"do not fit between start and goal with {MIN_GAP_M} m to spare"
        f" on a {p.size_m} x {size_y} m map",
    )
    occ[y_lo - wall : y_hi + wall, back_x : back_x + wall] = True  # back wall (east)
    occ[y_lo - wall : y_lo, mouth_x:back_x] = True  # south arm
    occ[y_hi : y_hi + wall, mouth_x:back_x] = True  # north arm
    if lip:
        occ[y_lo : y_lo + lip, mouth_x : mouth_x + wall] = True
        occ[y_hi - lip : y_hi, mouth_x : mouth_x + wall] = True

    # keep-outs for clutter: the U's surroundings (so the way round stays open), the approach
    # corridor from the start into the mouth, and discs around the endpoints
    keep = np.zeros_like(occ)
    ring = to_cells(2.0, res)
    keep[
        max(0, y_lo - wall - ring) : y_hi + wall + ring,
        max(0, mouth_x - ring) : back_x + wall + ring,
    ] = True
    keep[y_lo:y_hi, :mouth_x] = True
    for ex, ey in (start_xy, goal_xy):
        r = to_cells(2.0, res)
        ix, iy = to_cells(ex, res), to_cells(ey, res)
        keep[max(0, iy - r) : iy + r, max(0, ix - r) : ix + r] = True
    _scatter_clutter(occ, keep, rng, p, gap)
    return occ


def _scatter_clutter(
    occ: np.ndarray, keep: np.ndarray, rng: np.random.Generator, p: DeadEndParams, gap: int
) -> None:
    """Place up to ``n_clutter`` random blocks that keep ``gap`` cells from everything."""
    h, w = occ.shape
    res = p.resolution_m
    for _ in range(p.n_clutter):
        for _try in range(20):
            bw = max(1, to_cells(rng.uniform(p.clutter_min_m, p.clutter_max_m), res))
            bh = max(1, to_cells(rng.uniform(p.clutter_min_m, p.clutter_max_m), res))
            ix0 = int(rng.integers(gap, max(gap + 1, w - bw - gap)))
            iy0 = int(rng.integers(gap, max(gap + 1, h - bh - gap)))
            ix1, iy1 = ix0 + bw, iy0 + bh
            if iy1 + gap > h or ix1 + gap > w or keep[iy0:iy1, ix0:ix1].any():
                continue
            if rect_is_clear(occ, ix0, iy0, ix1, iy1, gap):
                occ[iy0:iy1, ix0:ix1] = True
                break
