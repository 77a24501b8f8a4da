"""The simulated range sensor: one ``mujoco.mj_multiRay`` call per scan against the obstacles.

Mounting choice: the beams are fixed in the drone's body frame, so a planar lidar tilts with the
body as a real one does. The 2D context map is fed by projecting each beam onto the map plane
(``Scan.to_beams2d``): hits keep their x-y position (obstacles are vertical extrusions, so the
projection of a hit point lies in the obstacle's footprint), beams steeper than
``max_elevation_rad`` (e.g. the Multi-ranger's up beam) are dropped, and beams that miss are cut
where they leave the obstacle slab (floor to obstacle top), since beyond that a miss says nothing
about the cells underneath.

Only geoms in the obstacle geom group are seen (the floor and the drone's own visual/collision
geoms are not), and the drone's body is excluded explicitly as well.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import StrEnum

import mujoco
import numpy as np

from cgsim.errors import ConfigError
from cgsim.sim.constants import DRONE_BODY
from cgsim.types import Beams2D
from cgsim.world.extrude import OBSTACLE_GEOM_GROUP


class Mount(StrEnum):
    PLANAR = "planar"
    """``n_beams`` beams spread over ``fov_rad`` in the body x-y plane, centred on body +x."""
    DIRECTIONS = "directions"
    """Explicit body-frame unit directions in ``directions_b``."""


@dataclass(frozen=True)
class RangeSensorConfig:
    """A range sensor: beam layout, range, noise and rate."""

    name: str = "planar_360"
    n_beams: int = 360
    """Number of beams (for ``Mount.DIRECTIONS`` it must equal ``len(directions_b)``)."""
    fov_rad: float = 2 * math.pi
    """Planar field of view; a full circle spaces the beams evenly without a duplicate end beam."""
    max_range_m: float = 4.0
    noise_std_m: float = 0.01
    """Standard deviation of the Gaussian noise added to each measured range."""
    rate_hz: float = 10.0
    """Scan rate the episode loop samples the sensor at."""
    mount: Mount = Mount.PLANAR
    directions_b: tuple[tuple[float, float, float], ...] = ()
    """Body-frame beam directions (x forward, y left, z up), for ``Mount.DIRECTIONS``."""
    offset_b: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Sensor origin in the body frame, m."""

    def __post_init__(self) -> None:
        where = f"range sensor {self.name!r}"
        try:
            object.__setattr__(self, "mount", Mount(self.mount))
        except ValueError:
            known = [m.value for m in Mount]
            msg = f"{where}: mount must be one of {known}, got {self.mount!r}"
            raise ConfigError(msg) from None
        if self.n_beams < 1:
            raise ConfigError(f"{where}: n_beams must be >= 1, got {self.n_beams}")
        if not 0 < self.fov_rad <= 2 * math.pi + 1e-9:
            raise ConfigError(f"{where}: fov_rad must lie in (0, 2*pi], got {self.fov_rad}")
        if not (np.isfinite(self.max_range_m) and self.max_range_m > 0):
            raise ConfigError(f"{where}: max_range_m must be > 0, got {self.max_range_m}")
        if not self.noise_std_m >= 0:
            raise ConfigError(f"{where}: noise_std_m must be >= 0, got {self.noise_std_m}")
        if not self.rate_hz > 0:
            raise ConfigError(f"{where}: rate_hz must be > 0, got {self.rate_hz}")
        if len(self.offset_b) != 3:
            raise ConfigError(f"{where}: offset_b must be 3 numbers, got {self.offset_b}")
        if self.mount is Mount.DIRECTIONS:
            d = np.asarray(self.directions_b, dtype=float)
            if d.ndim != 2 or d.shape[1] != 3 or len(d) != self.n_beams:
                raise ConfigError(
                    f"{where}: directions_b must be n_beams={self.n_beams} triples, "
                    f"got {self.directions_b}"
                )
            if np.any(np.linalg.norm(d, axis=1) < 1e-9):
                raise ConfigError(f"{where}: directions_b has a zero vector: {self.directions_b}")

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz

    def beam_dirs_b(self) -> np.ndarray:
        """(N, 3) unit beam directions in the body frame."""
        if self.mount is Mount.DIRECTIONS:
            d = np.asarray(self.directions_b, dtype=float)
            return d / np.linalg.norm(d, axis=1, keepdims=True)
        if self.fov_rad >= 2 * math.pi - 1e-9:
            angles = -math.pi + np.arange(self.n_beams) * (2 * math.pi / self.n_beams)
        elif self.n_beams == 1:
            angles = np.zeros(1)
        else:
            angles = np.linspace(-0.5 * self.fov_rad, 0.5 * self.fov_rad, self.n_beams)
        return np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)


PLANAR_360 = RangeSensorConfig(
    name="planar_360",
    n_beams=360,
    fov_rad=2 * math.pi,
    max_range_m=4.0,
    noise_std_m=0.01,
    rate_hz=10.0,
)
"""A 1-degree 2D lidar, 4 m range, 1 cm noise, 10 Hz (the class of small spinning lidars)."""

MULTIRANGER = RangeSensorConfig(
    name="multiranger",
    n_beams=5,
    max_range_m=4.0,
    # VL53L1x time-of-flight sensors; a few cm of spread in long-distance mode.
    noise_std_m=0.02,
    rate_hz=20.0,
    mount=Mount.DIRECTIONS,
    directions_b=(
        (1.0, 0.0, 0.0),
        (-1.0, 0.0, 0.0),
        (0.0, 1.0, 0.0),
        (0.0, -1.0, 0.0),
        (0.0, 0.0, 1.0),
    ),
)
"""Crazyflie Multi-ranger deck: front, back, left, right and up beams, 4 m."""

PLANAR_360_6M = replace(PLANAR_360, name="planar_360_6m", max_range_m=6.0)
PLANAR_360_8M = replace(PLANAR_360, name="planar_360_8m", max_range_m=8.0)
"""The same lidar with 1.5x and 2x the range: sensors whose contexts reach a dead end's arms
before the drone reaches its mouth (docs/notes/cg-foresight.md, "With a longer-range sensor")."""

SENSOR_PRESETS: dict[str, RangeSensorConfig] = {
    c.name: c for c in (PLANAR_360, PLANAR_360_6M, PLANAR_360_8M, MULTIRANGER)
}


@dataclass
class Scan:
    """One scan in the world frame."""

    origin_w: np.ndarray  # (3,) world, m
    dirs_w: np.ndarray  # (N, 3) unit, world frame
    ranges_m: np.ndarray  # (N,) measured range (noisy), max range where no hit
    hit: np.ndarray  # (N,) bool: the beam hit an obstacle within max range
    max_range_m: float = 4.0
    z_band_m: tuple[float, float] = field(default=(-math.inf, math.inf))
    """Height band of the obstacles (floor, top); a miss only clears cells inside it."""

    @property
    def end_w(self) -> np.ndarray:
        """(N, 3) beam end points (hit points, or max-range points), world, m."""
        return self.origin_w[None, :] + self.dirs_w * self.ranges_m[:, None]

    def to_beams2d(self, max_elevation_rad: float = math.radians(30.0)) -> Beams2D:
        """Project to the map plane (see the module docstring for what is kept)."""
        dz = self.dirs_w[:, 2]
        keep = np.abs(dz) <= math.sin(max_elevation_rad)
        ranges = self.ranges_m.copy()
        miss = ~self.hit
        # a missing beam leaves the obstacle slab at z_lo (going down) or z_hi (going up)
        z0 = self.origin_w[2]
        z_lo, z_hi = self.z_band_m
        with np.errstate(divide="ignore", invalid="ignore"):
            t_exit = np.where(dz > 0, (z_hi - z0) / dz, np.where(dz < 0, (z_lo - z0) / dz, np.inf))
        t_exit = np.maximum(t_exit, 0.0)
        ranges[miss] = np.minimum(ranges[miss], t_exit[miss])
        end_xy = self.origin_w[None, :2] + self.dirs_w[:, :2] * ranges[:, None]
        return Beams2D(self.origin_w[:2].copy(), end_xy[keep], self.hit[keep].copy())


def _obstacle_z_band(model: mujoco.MjModel, group: int) -> tuple[float, float]:
    """(bottom, top) in world z over all geoms of the obstacle group, posed at ``qpos0``."""
    sel = np.flatnonzero(model.geom_group == group)
    if sel.size == 0:
        return -math.inf, math.inf
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    z = data.geom_xpos[sel, 2]
    half = model.geom_rbound[sel].copy()
    box = model.geom_type[sel] == mujoco.mjtGeom.mjGEOM_BOX
    # a box's half-height along world z: |row z of its rotation| . half-sizes
    rot_z = np.abs(data.geom_xmat[sel].reshape(-1, 3, 3)[:, 2, :])
    half[box] = np.sum(rot_z[box] * model.geom_size[sel][box], axis=1)
    return float(np.min(z - half)), float(np.max(z + half))


class RangeSensor:
    """Ray-cast range sensor mounted on one body of a MuJoCo model."""

    def __init__(
        self,
        model: mujoco.MjModel,
        config: RangeSensorConfig = PLANAR_360,
        body_name: str = DRONE_BODY,
    ):
        self.model = model
        self.config = config
        self.body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name)
        if self.body_id < 0:
            raise ConfigError(f"range sensor {config.name!r}: the model has no body {body_name!r}")
        self._check_drone_geoms(body_name)
        self._dirs_b = config.beam_dirs_b()  # (N, 3)
        self._offset_b = np.asarray(config.offset_b, dtype=float)
        n = len(self._dirs_b)
        self._geomgroup = np.zeros(6, dtype=np.uint8)
        self._geomgroup[OBSTACLE_GEOM_GROUP] = 1
        self._dirs_w = np.zeros((n, 3))  # C-contiguous, flattened in place for mj_multiRay
        self._pnt = np.zeros(3)
        self._geomid = np.zeros(n, dtype=np.int32)
        self._dist = np.zeros(n)
        self.z_band_m = _obstacle_z_band(model, OBSTACLE_GEOM_GROUP)
        """(floor, top) of the obstacles in world z; they are static."""

    def _check_drone_geoms(self, body_name: str) -> None:
        """mj_multiRay excludes one body: the drone's child bodies must not be obstacles."""
        parent = self.model.body_parentid
        in_tree = np.zeros(self.model.nbody, dtype=bool)
        in_tree[self.body_id] = True
        for b in range(self.body_id + 1, self.model.nbody):  # children come after parents
            in_tree[b] = in_tree[parent[b]]
        in_tree[self.body_id] = False
        bad = in_tree[self.model.geom_bodyid] & (self.model.geom_group == OBSTACLE_GEOM_GROUP)
        if bad.any():
            raise ConfigError(
                f"range sensor {self.config.name!r}: {int(bad.sum())} geoms of child bodies of "
                f"{body_name!r} are in the obstacle geom group {OBSTACLE_GEOM_GROUP}; the sensor "
                "would see the drone itself"
            )

    @property
    def n_beams(self) -> int:
        return len(self._dirs_b)

    def scan(self, data: mujoco.MjData, rng: np.random.Generator | None = None) -> Scan:
        """Cast all beams from the body's current pose (needs kinematics, e.g. after mj_forward).

        ``rng`` draws the range noise; ``None`` gives noise-free ranges.
        """
        cfg = self.config
        rot_wb = data.xmat[self.body_id].reshape(3, 3)  # body -> world
        self._pnt[:] = data.xpos[self.body_id] + rot_wb @ self._offset_b
        np.matmul(self._dirs_b, rot_wb.T, out=self._dirs_w)
        mujoco.mj_multiRay(
            self.model,
            data,
            self._pnt,
            self._dirs_w.reshape(-1),
            self._geomgroup,
            1,
            self.body_id,
            self._geomid,
            self._dist,
            None,
            self.n_beams,
            cfg.max_range_m,
        )
        hit = (self._geomid >= 0) & (self._dist >= 0) & (self._dist <= cfg.max_range_m)
        ranges = np.where(hit, self._dist, cfg.max_range_m)
        if rng is not None and cfg.noise_std_m > 0:
            noise = rng.normal(0.0, cfg.noise_std_m, size=self.n_beams)
            ranges = np.where(hit, np.clip(ranges + noise, 0.0, cfg.max_range_m), ranges)
        return Scan(
            self._pnt.copy(), self._dirs_w.copy(), ranges, hit, cfg.max_range_m, self.z_band_m
        )
