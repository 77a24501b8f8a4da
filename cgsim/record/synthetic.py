"""A synthetic but realistic flight, as the sequence of calls an episode loop makes on a recorder.

Used by tests and the logging benchmark to exercise a recorder at the loop's rates (state 100 Hz,
scan 10 Hz, plan 10 Hz, grids 2 Hz) without a simulator: a smooth S-curve through a block world,
2D ray-cast scans, an accumulating context map, a blurred "prediction" and Gaussian plan samples.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from cgsim.world.grid import OccupancyMap

Event = tuple[str, tuple]  # (recorder method name, positional arguments)

_GRAVITY_M_S2 = 9.81
_HOVER_THRUST_N = 0.027 * _GRAVITY_M_S2 / 4  # Crazyflie 2 (27 g) per motor


@dataclass
class SyntheticFlightConfig:
    duration_s: float = 60.0
    state_hz: float = 100.0
    scan_hz: float = 10.0
    plan_hz: float = 10.0
    grid_hz: float = 2.0
    metrics_hz: float = 10.0
    n_beams: int = 360
    max_range_m: float = 6.0
    n_samples: int = 100
    """L sampled trajectories per plan."""
    horizon: int = 30
    """H points per trajectory."""
    size_m: float = 32.0
    resolution_m: float = 0.2
    altitude_m: float = 1.0
    obstacle_height_m: float = 2.0
    seed: int = 0


def _start_goal(cfg: SyntheticFlightConfig) -> tuple[np.ndarray, np.ndarray]:
    """Start near the south-west corner; the goal up the diagonal, about 0.6 m/s of flight away."""
    start = np.array([2.0, 2.0])
    dist_m = min((cfg.size_m - 4.0) * np.sqrt(2), 0.6 * cfg.duration_s)
    return start, start + dist_m * np.array([1.0, 1.0]) / np.sqrt(2)


def _trajectory(cfg: SyntheticFlightConfig, t_s: np.ndarray) -> tuple[np.ndarray, ...]:
    """Positions, velocities, accelerations (N, 3): an S-curve from start to goal."""
    start, goal = _start_goal(cfg)
    u = t_s / cfg.duration_s
    s = 3 * u**2 - 2 * u**3  # smoothstep: rest at both ends
    ds = (6 * u - 6 * u**2) / cfg.duration_s
    dds = (6 - 12 * u) / cfg.duration_s**2
    axis = goal - start
    normal = np.array([-axis[1], axis[0]]) / np.linalg.norm(axis)
    amp, k = min(3.0, float(np.linalg.norm(axis)) / 6), 2 * np.pi * 1.5
    lat, dlat, ddlat = amp * np.sin(k * s), amp * k * np.cos(k * s), -amp * k**2 * np.sin(k * s)
    pos = start + s[:, None] * axis + lat[:, None] * normal
    vel = ds[:, None] * axis + (dlat * ds)[:, None] * normal
    acc = dds[:, None] * axis + (ddlat * ds**2 + dlat * dds)[:, None] * normal
    z = np.full((len(t_s), 1), cfg.altitude_m)
    zeros = np.zeros((len(t_s), 1))
    return np.hstack([pos, z]), np.hstack([vel, zeros]), np.hstack([acc, zeros])


def _attitude_wxyz(vel_w: np.ndarray, acc_w: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions: yaw along the velocity, tilt towards the acceleration (ZYX Euler)."""
    yaw = np.arctan2(vel_w[:, 1], vel_w[:, 0])
    cy, sy = np.cos(yaw), np.sin(yaw)
    a_fwd = cy * acc_w[:, 0] + sy * acc_w[:, 1]
    a_left = -sy * acc_w[:, 0] + cy * acc_w[:, 1]
    pitch, roll = np.arctan2(a_fwd, _GRAVITY_M_S2), -np.arctan2(a_left, _GRAVITY_M_S2)
    c = [np.cos(a / 2) for a in (roll, pitch, yaw)]
    s = [np.sin(a / 2) for a in (roll, pitch, yaw)]
    w = c[0] * c[1] * c[2] + s[0] * s[1] * s[2]
    x = s[0] * c[1] * c[2] - c[0] * s[1] * s[2]
    y = c[0] * s[1] * c[2] + s[0] * c[1] * s[2]
    z = c[0] * c[1] * s[2] - s[0] * s[1] * c[2]
    return np.column_stack([w, x, y, z])


def synthetic_map(cfg: SyntheticFlightConfig) -> OccupancyMap:
    """Random blocks, cleared 1.2 m around the flown S-curve so the flight stays in free space."""
    rng = np.random.default_rng(cfg.seed)
    n = int(round(cfg.size_m / cfg.resolution_m))
    occ = np.zeros((n, n), dtype=bool)
    for _ in range(40):
        w, h = rng.integers(5, 25, size=2)
        ix, iy = rng.integers(0, n - 5, size=2)
        occ[iy : iy + h, ix : ix + w] = True
    path = _trajectory(cfg, np.linspace(0, cfg.duration_s, 400))[0][:, :2]
    centres = (np.indices((n, n))[::-1].transpose(1, 2, 0) + 0.5) * cfg.resolution_m  # (x, y)
    near = np.zeros((n, n), dtype=bool)
    for p in path:
        near |= np.sum((centres - p) ** 2, axis=-1) < 1.2**2
    occ &= ~near
    return OccupancyMap(occ, cfg.resolution_m, (0.0, 0.0), name="synthetic")


def _raycast(
    world_map: OccupancyMap, origin_xy: np.ndarray, dirs_xy: np.ndarray, max_range_m: float
):
    """Ranges (N,) and the sampled cells (N, S, 2) with a mask of those before the hit."""
    steps = np.arange(0.0, max_range_m, world_map.resolution_m / 2)
    pts = origin_xy + dirs_xy[:, None, :] * steps[None, :, None]  # (N, S, 2)
    occ = world_map.is_occupied_world(pts)
    hit = occ.any(axis=1)
    first = np.where(hit, occ.argmax(axis=1), len(steps))
    ranges = np.where(hit, steps[np.minimum(first, len(steps) - 1)], max_range_m)
    before = np.arange(len(steps))[None, :] < first[:, None]
    return ranges, world_map.world_to_cell(pts), before, hit


def synthetic_events(cfg: SyntheticFlightConfig | None = None) -> Iterator[Event]:
    """The recorder calls of one flight, in loop order, starting with ``start``."""
    cfg = cfg or SyntheticFlightConfig()
    rng = np.random.default_rng(cfg.seed + 1)
    world_map = synthetic_map(cfg)
    h, w = world_map.shape
    start, goal = _start_goal(cfg)
    meta = {
        "world": "synthetic",
        "seed": cfg.seed,
        "planner": "synthetic",
        "planner_config": {"L": cfg.n_samples, "H": cfg.horizon},
        "start_xy": start.tolist(),
        "goal_xy": goal.tolist(),
        "altitude_m": cfg.altitude_m,
    }
    yield "start", (meta, world_map, cfg.obstacle_height_m)
    n = int(round(cfg.duration_s * cfg.state_hz)) + 1
    t_all = np.arange(n) / cfg.state_hz
    pos, vel, acc = _trajectory(cfg, t_all)
    quat = _attitude_wxyz(vel + 1e-9, acc)
    sp_pos, sp_vel, _ = _trajectory(cfg, np.minimum(t_all + 0.05, cfg.duration_s))  # 50 ms lead
    thrust = _HOVER_THRUST_N * (1 + 0.05 * rng.standard_normal((n, 4)))
    context = np.full((h, w), -1, dtype=np.int8)
    angles = np.linspace(-np.pi, np.pi, cfg.n_beams, endpoint=False)
    dirs_xy = np.column_stack([np.cos(angles), np.sin(angles)])
    dirs_w = np.column_stack([dirs_xy, np.zeros(cfg.n_beams)])
    rates = {
        "scan": cfg.scan_hz,
        "plan": cfg.plan_hz,
        "grid": cfg.grid_hz,
        "metrics": cfg.metrics_hz,
    }
    every = {k: max(int(round(cfg.state_hz / hz)), 1) for k, hz in rates.items()}
    frame = (world_map.resolution_m, world_map.origin_xy)
    cell_area_m2 = world_map.resolution_m**2
    n_eff = float(cfg.n_samples)
    for k in range(n):
        t = float(t_all[k])
        yield "log_state", (t, pos[k], quat[k], vel[k], sp_pos[k], sp_vel[k], thrust[k])
        if k % every["scan"] == 0:
            ranges, cells, before, hit = _raycast(world_map, pos[k, :2], dirs_xy, cfg.max_range_m)
            seen = cells[before & world_map.contains_cell(cells)]
            free = context[seen[:, 1], seen[:, 0]]
            context[seen[:, 1], seen[:, 0]] = np.maximum(free, 0)  # occupied stays occupied
            ends = world_map.world_to_cell(pos[k, :2] + dirs_xy[hit] * (ranges[hit, None] + 1e-3))
            ends = ends[world_map.contains_cell(ends)]
            context[ends[:, 1], ends[:, 0]] = 1
            yield "log_scan", (t, pos[k], dirs_w, ranges, cfg.max_range_m)
        if k % every["plan"] == 0:
            ahead_s = np.minimum(t + np.linspace(0, 3.0, cfg.horizon), cfg.duration_s)
            mean = _trajectory(cfg, ahead_s)[0]
            steps = rng.normal(0, 0.05, (cfg.n_samples, cfg.horizon, 3)) * [1.0, 1.0, 0.2]
            samples = mean[None] + np.cumsum(steps, axis=1)
            cost = np.sum((samples[:, -1, :2] - mean[-1, :2]) ** 2, axis=1)
            weights = np.exp(-(cost - cost.min()) / 0.05)
            weights /= weights.sum()
            n_eff = float(1.0 / np.sum(weights**2))
            executed = np.einsum("l,lhc->hc", weights, samples)
            yield "log_plan", (t, mean, samples, weights, executed)
        if k % every["grid"] == 0:
            prior = np.where(context >= 0, context, 0.3).astype(np.float32)
            padded = np.pad(prior, 1, mode="edge")
            shifted = [padded[i : i + h, j : j + w] for i in range(3) for j in range(3)]
            blurred = np.sum(shifted, axis=0) / 9.0
            yield "log_grid", (t, "context", context.copy(), *frame)
            yield "log_grid", (t, "predicted", blurred.astype(np.float32), *frame)
        if k % every["metrics"] == 0:
            metrics = {
                "speed_m_s": float(np.linalg.norm(vel[k])),
                "dist_to_goal_m": float(np.linalg.norm(pos[-1] - pos[k])),
                "explored_area_m2": float(np.count_nonzero(context >= 0)) * cell_area_m2,
                "n_eff": n_eff,
            }
            yield "log_metrics", (t, metrics)
        if k in (0, n // 2):
            yield "log_text", (t, "info", f"synthetic flight at t={t:.1f} s")
    length_m = float(np.sum(np.linalg.norm(np.diff(pos, axis=0), axis=1)))
    yield "close", ({"outcome": "success", "time_s": cfg.duration_s, "path_length_m": length_m},)


def replay_events(
    recorder,
    events,
    wall_s_per_sim_s: float = 0.0,
    on_state: Callable[[float], None] | None = None,
) -> None:
    """Make the calls in ``events`` on ``recorder``; optionally paced against the wall clock."""
    wall0 = time.monotonic()
    for name, args in events:
        if name == "log_state":
            t_s = args[0]
            if wall_s_per_sim_s > 0:
                delay = wall0 + t_s * wall_s_per_sim_s - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            getattr(recorder, name)(*args)
            if on_state is not None:
                on_state(t_s)
        else:
            getattr(recorder, name)(*args)


class CallRecorder:
    """A ``Recorder`` that keeps every call as an ``Event`` (arrays copied), to replay later.

    The logging benchmark captures a real flight once and replays its calls into a recorder, which
    measures the recorder alone, without the noise of the physics and the planner.
    """

    def __init__(self) -> None:
        self.events: list[Event] = []

    def _keep(self, name: str, *args) -> None:
        self.events.append(
            (name, tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args))
        )

    def start(self, meta, world_map, obstacle_height_m) -> None:
        self._keep("start", meta, world_map, obstacle_height_m)

    def log_state(self, *args) -> None:
        self._keep("log_state", *args)

    def log_scan(self, *args) -> None:
        self._keep("log_scan", *args)

    def log_grid(self, *args) -> None:
        self._keep("log_grid", *args)

    def log_plan(self, *args) -> None:
        self._keep("log_plan", *args)

    def log_metrics(self, t_s, metrics) -> None:
        self._keep("log_metrics", t_s, dict(metrics))

    def log_text(self, *args) -> None:
        self._keep("log_text", *args)

    def close(self, summary) -> None:
        self._keep("close", dict(summary))
