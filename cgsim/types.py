"""The plain data types every stage shares: drone state and setpoint, vehicle facts, a scan in the
map plane, the frame of a map grid and what a guidance reports after each replan.

Stages (sim, mapping, planning, control, run) import these from here, never from one another.
Frames and units are in the names: ``_w`` world, ``_b`` body, ``_m`` metres; quaternions are
MuJoCo order (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

GRAVITY_M_S2 = 9.81
"""Magnitude of gravity (MuJoCo's default ``opt.gravity`` is (0, 0, -9.81))."""


@dataclass
class DroneState:
    """Rigid-body state of the drone."""

    pos_w: np.ndarray  # (3,) world frame, m
    """Position of the centre of mass."""
    quat_wxyz: np.ndarray  # (4,) body-to-world rotation, w first (MuJoCo order)
    """Attitude."""
    vel_w: np.ndarray  # (3,) world frame, m/s
    """Linear velocity of the centre of mass."""
    angvel_b: np.ndarray  # (3,) body frame, rad/s
    """Angular velocity."""


@dataclass
class Setpoint:
    """A flat-output reference for the tracking controller."""

    pos_w: np.ndarray  # (3,) m
    vel_w: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) m/s
    acc_w: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) m/s^2
    yaw_rad: float = 0.0
    yaw_rate_rad_s: float = 0.0


@dataclass(frozen=True)
class VehicleParams:
    """Rigid-body and rotor facts a controller needs (sources: models/crazyflie/README.md).

    The simulator reads the same facts from the compiled MuJoCo model
    (``cgsim.sim.drone.vehicle_params_from_model``); ``crazyflie()`` gives the published values
    so the controller can be built without MuJoCo.
    """

    mass_kg: float
    inertia_kg_m2: tuple[float, float, float]  # (Ixx, Iyy, Izz) body principal axes
    rotor_xy_b: tuple[tuple[float, float], ...]  # (4, 2) rotor centres in the body frame, m
    yaw_torque_per_thrust_m: tuple[float, ...]  # (4,) body-z reaction torque per N of thrust
    max_thrust_n: float
    """Per-rotor thrust limit (commands are clipped to [0, max_thrust_n])."""
    gravity_m_s2: float = GRAVITY_M_S2

    @classmethod
    def crazyflie(cls) -> VehicleParams:
        """The Crazyflie 2.1 of models/crazyflie/cf2.xml (M1 front-right, counted clockwise)."""
        a = 0.0325  # arm 0.046 m at 45 degrees
        k = 0.005964552  # firmware thrustToTorque
        return cls(
            mass_kg=0.027,
            inertia_kg_m2=(1.657e-5, 1.666e-5, 2.926e-5),
            rotor_xy_b=((a, -a), (-a, -a), (-a, a), (a, a)),
            yaw_torque_per_thrust_m=(-k, k, -k, k),
            max_thrust_n=0.1125,
        )

    @property
    def hover_thrust_n(self) -> float:
        """Per-rotor thrust that balances gravity."""
        return self.mass_kg * self.gravity_m_s2 / len(self.rotor_xy_b)

    @property
    def thrust_to_weight(self) -> float:
        return len(self.rotor_xy_b) * self.max_thrust_n / (self.mass_kg * self.gravity_m_s2)


@dataclass
class Beams2D:
    """One scan projected to the map plane."""

    origin_xy: np.ndarray  # (2,) world, m
    end_xy: np.ndarray  # (N, 2) world, m: hit point, or max-range point when no hit
    hit: np.ndarray  # (N,) bool

    @classmethod
    def empty(cls, origin_xy: np.ndarray) -> Beams2D:
        return cls(np.asarray(origin_xy, float), np.zeros((0, 2)), np.zeros(0, bool))


_CELL_LIMIT = float(2**62)
"""``world_to_cell`` clips cell indices to +-this before the int64 cast: a point absurdly far off
the grid (a typo'd start of 1e19 m) stays off the grid instead of overflowing the cast. (The hot
``cells`` needs no clip: it serves points the planner made, near the grid.)"""


@dataclass(frozen=True)
class GridFrame:
    """Where a map grid lies in the world: cell (ix, iy) covers
    ``origin_xy + [ix, ix + 1) x [iy, iy + 1) * resolution_m``; arrays are indexed [iy, ix],
    row 0 = south."""

    shape: tuple[int, int]
    """(H, W) = (rows south-north, columns west-east)."""
    resolution_m: float
    """Metres per cell (square cells)."""
    origin_xy: tuple[float, float]
    """World position (m) of the south-west corner of cell (0, 0)."""

    @property
    def height_m(self) -> float:
        return self.shape[0] * self.resolution_m

    @property
    def width_m(self) -> float:
        return self.shape[1] * self.resolution_m

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) in world metres."""
        x0, y0 = self.origin_xy
        return x0, y0, x0 + self.width_m, y0 + self.height_m

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """World points (..., 2) in metres -> int64 cells (..., 2) as (ix, iy); may lie off
        the grid."""
        with np.errstate(over="ignore"):  # a point at 1e308 m overflows to inf, clipped below
            rel = (np.asarray(xy, dtype=float) - np.asarray(self.origin_xy)) / self.resolution_m
        return np.clip(np.floor(rel), -_CELL_LIMIT, _CELL_LIMIT).astype(np.int64)

    def cell_to_world(self, cells: np.ndarray) -> np.ndarray:
        """Cells (..., 2) as (ix, iy) -> world (..., 2) metres of the cell centres."""
        cells = np.asarray(cells, dtype=float)
        return np.asarray(self.origin_xy) + (cells + 0.5) * self.resolution_m

    def contains_cell(self, cells: np.ndarray) -> np.ndarray:
        """Mask (...) of the cells (..., 2) as (ix, iy) that lie on the grid."""
        cells = np.asarray(cells)
        h, w = self.shape
        ix, iy = cells[..., 0], cells[..., 1]
        return (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)

    def contains_world(self, xy: np.ndarray) -> np.ndarray:
        """Mask (...) of the world points (..., 2) that lie on the grid."""
        return self.contains_cell(self.world_to_cell(xy))

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ix, iy, inside) for world points (..., 2); ix/iy are clipped onto the grid."""
        rel = (np.asarray(xy, dtype=float) - np.asarray(self.origin_xy)) / self.resolution_m
        ix = np.floor(rel[..., 0]).astype(np.int64)
        iy = np.floor(rel[..., 1]).astype(np.int64)
        h, w = self.shape
        inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
        return np.clip(ix, 0, w - 1), np.clip(iy, 0, h - 1), inside

    def lookup(self, field: np.ndarray, xy: np.ndarray, off_map: float) -> np.ndarray:
        """Nearest-cell values of ``field`` at world points (..., 2); ``off_map`` outside."""
        ix, iy, inside = self.cells(xy)
        return np.where(inside, field[iy, ix], off_map)

    def bilinear(self, field: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bilinear value (N,) and gradient (N, 2) per metre of ``field`` at points (N, 2).

        Points off the grid are clamped to its border cells. Hot (every B-spline iteration): the
        four corners are read from the flat field at index offsets 0, 1, W and W + 1.
        """
        h, w = self.shape
        xy = np.asarray(xy, dtype=float)
        inv = 1.0 / self.resolution_m
        gx = (xy[:, 0] - self.origin_xy[0]) * inv - 0.5
        gy = (xy[:, 1] - self.origin_xy[1]) * inv - 0.5
        # clamped to [0, n - 1 - eps]: the lower corner index is in [0, n - 2] (floor = truncation)
        np.clip(gx, 0.0, max(w - 1.000001, 0.0), out=gx)
        np.clip(gy, 0.0, max(h - 1.000001, 0.0), out=gy)
        x0 = gx.astype(np.intp)
        y0 = gy.astype(np.intp)
        fx = gx - x0
        fy = gy - y0
        flat = field.ravel()
        i00 = y0 * w + x0
        dx = 1 if w > 1 else 0  # a one-cell-wide grid has no neighbour to interpolate with
        dy = w if h > 1 else 0
        f00, f10 = flat[i00], flat[i00 + dx]
        f01, f11 = flat[i00 + dy], flat[i00 + (dx + dy)]
        gx0 = f10 - f00
        gx1 = f11 - f01
        bottom = f00 + gx0 * fx
        top = f01 + gx1 * fx
        value = bottom + (top - bottom) * fy
        grad = np.empty((len(xy), 2))
        grad[:, 0] = (gx0 + (gx1 - gx0) * fy) * inv
        grad[:, 1] = (top - bottom) * inv
        return value, grad


class LoggedPlan(Protocol):
    """The part of one replan the loop hands to the recorders (e.g. ``planning.plan.ItbrPlan``)."""

    mean_path_w: np.ndarray  # (M, 3) m, the default policy's mean path
    samples_w: np.ndarray  # (L, H, 3) m, sampled trajectories
    weights: np.ndarray  # (L,) normalised importance weights
    executed_w: np.ndarray  # (H, 3) m, the executed trajectory


@dataclass(frozen=True)
class GuidanceOutput:
    """What one ``Guidance.update`` produced besides its setpoints, for metrics and logs."""

    plan: LoggedPlan | None = None
    """The replan just made, or None (a scripted flight does not plan)."""
    ess: float | None = None
    """Effective sample size 1 / sum w^2 of the replan's importance weights (of L samples), or
    None when it weighed no samples (no plan, or a hold at the goal)."""
    predicted_occupancy: np.ndarray | None = None  # (H, W) float32 in [0, 1], [iy, ix]
    """P(occupied) of a map prediction made since the previous update (logged as the
    "predicted" layer), or None when there is no new one."""
    belief_map: np.ndarray | None = None  # (H, W) bool, [iy, ix]
    """The cells the guidance takes as blocked (for M_Acc), or None: the context's obstacles,
    unknown cells free. Cells observed after the update count as the context says."""
    warnings: tuple[str, ...] = ()
    """Things the guidance did that a person reading the log should know (e.g. the progress
    watchdog firing and what it does instead); logged as warnings and counted in the summary."""


NO_OUTPUT = GuidanceOutput()
"""The output of an update that plans, predicts and believes nothing."""


__all__ = [
    "GRAVITY_M_S2",
    "NO_OUTPUT",
    "Beams2D",
    "DroneState",
    "GridFrame",
    "GuidanceOutput",
    "LoggedPlan",
    "Setpoint",
    "VehicleParams",
]
