"""A family of dead-end worlds: one structure per world, closed or open, across the way to the goal.

Each seed draws one structure and a start and goal: a U (a back wall and two arms), an L (a back
wall and one arm) or a courtyard (a U with walls metres thick), of random width, depth, wall
thickness, orientation and lips at the mouth, among random clutter. A share ``closed_fraction``
of the structures is closed; the others are open-backed twins drawn from the same distribution,
whose back wall is absent (a courtyard without its back is a street between two blocks) or has a
gap wide enough to fly through, so their arms look like a closed one's. The start lies in front
of the mouth and the goal behind the back, so the straight way enters the mouth and, when the
structure is closed, meets its back wall.

:func:`dead_end_family_layout` gives each world's facts (start, goal, closed or open, mouth centre,
inward direction, depth) without rasterising. Gaps follow the ``traps`` rules: ``MIN_GAP_M``
(Euclidean) between obstacles and to the border, mouths and back gaps at least ``mouth_min_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cgsim.errors import ConfigError
from cgsim.tables import Checked, from_table, setting
from cgsim.world.gen.common import MIN_GAP_M, gap_cells, grid_shape, near_cells, require
from cgsim.world.gen.traps import Rect, rasterise

KIND = "dead_end_family"
SHAPES = ("u", "l", "courtyard")
"""Structure shapes; each may be closed or open-backed."""
FIT_TRIES = 50
"""Draws of a structure tried before a map too small for the parameters is refused."""


@dataclass(frozen=True)
class DeadEndFamilyParams(Checked):
    """Parameters of the dead-end family (metres unless named otherwise)."""

    where = f"generator {KIND!r}"

    resolution_m: float = setting(0.2, gt=0)
    size_m: float = setting(32.0, gt=0)
    size_y_m: float | None = setting(None, gt=0)
    closed_fraction: float = setting(0.5, ge=0, le=1)
    """Share of worlds whose structure is closed (the straight way meets its back wall)."""
    u_prob: float = setting(0.5, ge=0)
    l_prob: float = setting(0.2, ge=0)
    courtyard_prob: float = setting(0.3, ge=0)
    """Relative weights of the shapes (normalised)."""
    depth_min_m: float = setting(3.0, gt=0)
    depth_max_m: float = 8.0
    """Inner depth, mouth to back wall."""
    width_min_m: float = setting(3.0, ge=MIN_GAP_M)
    width_max_m: float = 9.0
    """Inner width across the mouth."""
    wall_min_m: float = setting(0.2, gt=0)
    wall_max_m: float = 0.6
    courtyard_wall_min_m: float = setting(1.0, gt=0)
    courtyard_wall_max_m: float = 3.0
    lip_prob: float = setting(0.3, ge=0, le=1)
    """Chance of inward lips at the mouth (drawn alike for closed and open structures)."""
    mouth_min_m: float = setting(1.6, ge=MIN_GAP_M)
    """Narrowest mouth lips may leave, and narrowest back gap (above 1.2 m: a rotated raster
    loses up to a cell)."""
    open_back_absent_prob: float = setting(0.5, ge=0, le=1)
    """Chance that an open structure has no back wall at all (else a gap in it)."""
    free_rotation_prob: float = setting(0.5, ge=0, le=1)
    """Chance of an arbitrary orientation; otherwise the mouth faces one of the four axes."""
    approach_min_m: float = setting(5.0, gt=0)
    approach_max_m: float = 8.0
    """Distance of the start in front of the mouth."""
    beyond_min_m: float = setting(2.0, gt=0)
    beyond_max_m: float = 5.0
    """Distance of the goal behind the back wall's outer face."""
    lateral_frac: float = setting(0.4, ge=0, le=1)
    """Start and goal lie sideways of the axis by up to this share of the open half-mouth."""
    endpoint_clear_m: float = setting(1.0, gt=0)
    """Free room round the start and the goal (to walls, clutter and the map edge)."""
    n_clutter_min: int = setting(12, ge=0)
    n_clutter_max: int = 24
    """Clutter blocks tried per world: a random count in this range."""
    clutter_min_m: float = setting(0.4, gt=0)
    clutter_max_m: float = 2.0

    def __post_init__(self) -> None:
        super().__post_init__()
        for lo, hi in (
            ("depth_min_m", "depth_max_m"),
            ("width_min_m", "width_max_m"),
            ("wall_min_m", "wall_max_m"),
            ("courtyard_wall_min_m", "courtyard_wall_max_m"),
            ("approach_min_m", "approach_max_m"),
            ("beyond_min_m", "beyond_max_m"),
            ("n_clutter_min", "n_clutter_max"),
            ("clutter_min_m", "clutter_max_m"),
        ):
            require(
                getattr(self, hi) >= getattr(self, lo),
                KIND,
                hi,
                getattr(self, hi),
                f"must be >= {lo}",
            )
        require(
            self.u_prob + self.l_prob + self.courtyard_prob > 0,
            KIND,
            "u_prob",
            self.u_prob,
            "the shape weights u_prob, l_prob, courtyard_prob must not all be 0",
        )
        require(
            self.width_min_m >= self.mouth_min_m,
            KIND,
            "width_min_m",
            self.width_min_m,
            f"must be >= mouth_min_m = {self.mouth_min_m} (an open back's gap must fit)",
        )


@dataclass(frozen=True)
class DeadEndFamilyWorld:
    """One world of the family as facts (metres, world frame, origin 0, 0)."""

    seed: int
    shape: str
    """One of :data:`SHAPES`."""
    closed: bool
    """Whether the structure is closed: no way through its back."""
    back: str
    """'wall' (closed), 'gap' (a fly-through gap in the back) or 'none' (no back wall)."""
    start_xy: tuple[float, float]
    goal_xy: tuple[float, float]
    mouth_xy: tuple[float, float]
    """Centre of the mouth (the open side facing the start)."""
    inward_xy: tuple[float, float]
    """Unit vector from the mouth into the structure, towards its back."""
    angle_rad: float
    """Direction of ``inward_xy``."""
    depth_m: float
    """Inner depth, mouth to back wall."""
    width_m: float
    wall_m: float
    lip_m: float
    gap_m: float
    """Width of the gap in the back wall (0 without one)."""
    walls: tuple[Rect, ...]
    """The structure's walls in its frame (origin the mouth centre, u along ``inward_xy``)."""

    @property
    def variant(self) -> str:
        """A name for reports: 'u', 'l', 'courtyard', 'open_u', 'open_l', 'street', ..."""
        if self.closed:
            return self.shape
        if self.shape == "courtyard" and self.back == "none":
            return "street"
        return f"open_{self.shape}"

    @property
    def mouth_along_m(self) -> float:
        """Distance from the start, along the straight way to the goal, where it crosses the
        mouth (the line u = 0)."""
        d = np.subtract(self.goal_xy, self.start_xy)
        u_start = float(np.dot(np.subtract(self.start_xy, self.mouth_xy), self.inward_xy))
        u_rate = float(np.dot(d, self.inward_xy)) / float(np.hypot(*d))
        return -u_start / u_rate

    def before_mouth_xy(self, distance_m: float) -> tuple[float, float]:
        """The point of the straight way ``distance_m`` before its mouth crossing (negative:
        inside the structure)."""
        d = np.subtract(self.goal_xy, self.start_xy)
        along = self.mouth_along_m - distance_m
        x, y = np.asarray(self.start_xy) + d / float(np.hypot(*d)) * along
        return float(x), float(y)

    def in_interior(self, xy: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """(N,) bool for points ``xy`` (N, 2) world m: inside the interior, the region between
        the arms (and where an L's missing arm would be) from the mouth to the back wall, i.e.
        0 <= u <= depth, |v| <= width / 2 in the structure frame, shrunk by ``margin_m``."""
        rel = np.atleast_2d(np.asarray(xy, float)) - np.asarray(self.mouth_xy)
        inward = np.asarray(self.inward_xy)
        u = rel @ inward
        v = rel @ np.array([-inward[1], inward[0]])
        return (
            (u >= margin_m)
            & (u <= self.depth_m - margin_m)
            & (np.abs(v) <= self.width_m / 2 - margin_m)
        )


def dead_end_family_world(seed: int, **params: object) -> DeadEndFamilyWorld:
    """The facts of the family's world ``seed`` with ``params`` read like a TOML table (an
    unknown key or a bad value raises ConfigError naming the field)."""
    p = from_table(DeadEndFamilyParams, params, where=f"generator {KIND!r}")
    return dead_end_family_layout(int(seed), p)


def dead_end_family_layout(seed: int, p: DeadEndFamilyParams) -> DeadEndFamilyWorld:
    """The structure, start and goal of world ``seed``; the same draws as the generated map."""
    rng = np.random.default_rng([seed, 0])
    size_y = p.size_y_m if p.size_y_m is not None else p.size_m
    margin = MIN_GAP_M + 2 * p.resolution_m  # walls: the gap to the border plus raster slack
    for _ in range(FIT_TRIES):
        world = _draw(seed, rng, p)
        rot = _rotation(world.angle_rad)
        corners = np.array([(u, v) for r in world.walls for u in r[::2] for v in r[1::2]])
        walls_w = corners @ rot.T
        ends_w = np.array([world.start_xy, world.goal_xy]) @ rot.T  # drawn in the frame
        lo = np.minimum(walls_w.min(0) - margin, ends_w.min(0) - p.endpoint_clear_m)
        hi = np.maximum(walls_w.max(0) + margin, ends_w.max(0) + p.endpoint_clear_m)
        slack = np.array([p.size_m, size_y]) - (hi - lo)
        if (slack < 0).any():
            continue
        mouth = rng.uniform(0, 1, 2) * slack - lo  # the whole task inside the map, jittered
        return _placed(world, mouth, rot)
    raise ConfigError(
        f"generator {KIND!r}: field 'size_m' = {p.size_m!r}: the structures (depth up to "
        f"{p.depth_max_m} m, width up to {p.width_max_m} m) with their start and goal do not fit "
        f"a {p.size_m} x {size_y} m map in {FIT_TRIES} draws"
    )


def generate_dead_end_family(seed: int, p: DeadEndFamilyParams) -> np.ndarray:
    """Occupancy (H, W) bool of the family's world ``seed``; see :class:`DeadEndFamilyParams`."""
    world = dead_end_family_layout(seed, p)
    res = p.resolution_m
    size_y = p.size_y_m if p.size_y_m is not None else p.size_m
    shape = grid_shape(p.size_m, size_y, res)
    mouth = np.asarray(world.mouth_xy)
    occ = rasterise(list(world.walls), mouth, world.angle_rad, shape, res)
    hw = world.width_m / 2
    corridor = (  # interior and the straight way, start to goal: no clutter there
        -p.approach_max_m - p.endpoint_clear_m,
        -hw,
        world.depth_m + world.wall_m + p.beyond_max_m + p.endpoint_clear_m,
        hw,
    )
    keep_out = rasterise([corridor], mouth, world.angle_rad, shape, res)
    for xy in (world.start_xy, world.goal_xy):
        point = np.zeros(shape, dtype=bool)
        point[_cell(xy, res, shape)] = True
        keep_out |= near_cells(point, (p.endpoint_clear_m + MIN_GAP_M) / res)
    _scatter_clutter(occ, keep_out, np.random.default_rng([seed, 1]), p)
    return occ


def _draw(seed: int, rng: np.random.Generator, p: DeadEndFamilyParams) -> DeadEndFamilyWorld:
    """A structure and its endpoints in the structure frame (``mouth_xy`` at the origin)."""
    weights = np.array([p.u_prob, p.l_prob, p.courtyard_prob])
    shape = SHAPES[int(rng.choice(len(SHAPES), p=weights / weights.sum()))]
    closed = bool(rng.random() < p.closed_fraction)
    depth = float(rng.uniform(p.depth_min_m, p.depth_max_m))
    width = float(rng.uniform(p.width_min_m, p.width_max_m))
    lo, hi = (
        (p.courtyard_wall_min_m, p.courtyard_wall_max_m)
        if shape == "courtyard"
        else (p.wall_min_m, p.wall_max_m)
    )
    wall = float(rng.uniform(lo, hi))
    angle = float(rng.integers(4)) * math.pi / 2
    if rng.random() < p.free_rotation_prob:
        angle += float(rng.uniform(-math.pi / 4, math.pi / 4))
        # a wall one cell thick, rotated, rasterises to diagonal-only steps that beams slip through
        wall = max(wall, 2.0 * p.resolution_m)
    hw = width / 2
    lip = 0.0
    max_lip = (width - p.mouth_min_m) / 2
    if max_lip > 0.2 and rng.random() < p.lip_prob:
        lip = float(rng.uniform(0.2, max_lip))
    arm_side = 1.0 if rng.random() < 0.5 else -1.0  # the L's one arm
    back, gap, gap_lo = "wall", 0.0, 0.0
    if not closed:
        if rng.random() < p.open_back_absent_prob:
            back = "none"
        else:
            back = "gap"
            gap = float(rng.uniform(p.mouth_min_m, max(p.mouth_min_m, 0.8 * width)))
            gap_lo = float(rng.uniform(-hw, hw - gap))
    walls = _walls(shape, back, depth, hw, wall, lip, arm_side, gap_lo, gap)
    open_half = max(0.0, hw - lip - 0.5)
    side_start, side_goal = rng.uniform(-1, 1, 2) * p.lateral_frac * open_half
    start = (-float(rng.uniform(p.approach_min_m, p.approach_max_m)), float(side_start))
    goal = (depth + wall + float(rng.uniform(p.beyond_min_m, p.beyond_max_m)), float(side_goal))
    return DeadEndFamilyWorld(
        seed=seed,
        shape=shape,
        closed=closed,
        back=back,
        start_xy=start,
        goal_xy=goal,
        mouth_xy=(0.0, 0.0),
        inward_xy=(1.0, 0.0),
        angle_rad=angle,
        depth_m=depth,
        width_m=width,
        wall_m=wall,
        lip_m=lip,
        gap_m=gap,
        walls=tuple(walls),
    )


def _walls(
    shape: str,
    back: str,
    depth: float,
    hw: float,
    wall: float,
    lip: float,
    arm_side: float,
    gap_lo: float,
    gap: float,
) -> list[Rect]:
    """The wall rectangles of one structure in its frame (interior [0, depth] x [-hw, hw])."""
    sides = (arm_side,) if shape == "l" else (1.0, -1.0)
    rects: list[Rect] = []
    for side in sides:  # arms, with a lip at the mouth end
        rects.append((0.0, hw, depth, hw + wall) if side > 0 else (0.0, -hw - wall, depth, -hw))
        if lip > 0:
            t = min(wall, depth / 2)
            rects.append((0.0, hw - lip, t, hw) if side > 0 else (0.0, -hw, t, -hw + lip))
    v_lo = -hw - wall if -1.0 in sides else -hw
    v_hi = hw + wall if 1.0 in sides else hw
    if back == "wall":
        rects.append((depth, v_lo, depth + wall, v_hi))
    elif back == "gap":
        rects += [(depth, v_lo, depth + wall, gap_lo), (depth, gap_lo + gap, depth + wall, v_hi)]
    return [r for r in rects if r[2] > r[0] and r[3] > r[1]]


def _rotation(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def _placed(world: DeadEndFamilyWorld, mouth_w: np.ndarray, rot: np.ndarray) -> DeadEndFamilyWorld:
    """``world`` (drawn in its frame) moved so its mouth lies at ``mouth_w``, rotated by ``rot``."""

    def to_world(uv: tuple[float, float]) -> tuple[float, float]:
        x, y = rot @ np.asarray(uv) + mouth_w
        return float(x), float(y)

    inward = rot[:, 0]
    return DeadEndFamilyWorld(
        **{
            **world.__dict__,
            "start_xy": to_world(world.start_xy),
            "goal_xy": to_world(world.goal_xy),
            "mouth_xy": (float(mouth_w[0]), float(mouth_w[1])),
            "inward_xy": (float(inward[0]), float(inward[1])),
        }
    )


def _cell(xy: tuple[float, float], res: float, shape: tuple[int, int]) -> tuple[int, int]:
    iy = min(shape[0] - 1, max(0, int(xy[1] / res)))
    ix = min(shape[1] - 1, max(0, int(xy[0] / res)))
    return iy, ix


def _scatter_clutter(
    occ: np.ndarray, keep_out: np.ndarray, rng: np.random.Generator, p: DeadEndFamilyParams
) -> None:
    """Axis-aligned blocks that keep ``MIN_GAP_M`` from every obstacle and the border, outside
    ``keep_out``."""
    h, w = occ.shape
    res = p.resolution_m
    gap = gap_cells(MIN_GAP_M, res)
    apart_cells = gap + 0.5
    forbidden = near_cells(occ, apart_cells) | keep_out
    forbidden[:gap], forbidden[-gap:], forbidden[:, :gap], forbidden[:, -gap:] = (True,) * 4
    for _ in range(int(rng.integers(p.n_clutter_min, p.n_clutter_max + 1))):
        bw = max(1, round(rng.uniform(p.clutter_min_m, p.clutter_max_m) / res))
        bh = max(1, round(rng.uniform(p.clutter_min_m, p.clutter_max_m) / res))
        if w - bw <= 0 or h - bh <= 0:
            continue
        ix0, iy0 = int(rng.integers(0, w - bw)), int(rng.integers(0, h - bh))
        box = (slice(iy0, iy0 + bh), slice(ix0, ix0 + bw))
        if forbidden[box].any():
            continue
        block = np.zeros_like(occ)
        block[box] = True
        occ |= block
        forbidden |= near_cells(block, apart_cells)
