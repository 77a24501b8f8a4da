"""The recorder contract between the episode loop and whatever keeps or shows a flight.

The loop (``cgsim.run.episode``) calls ``start`` once, then the ``log_*`` methods at its own
rates, then ``close``; it is handed one recorder, so several (an MCAP file and a live viewer) go
through ``TeeRecorder``. Everything it hands over is plain data (numpy arrays in the world frame,
metres, seconds of simulation time), so a recorder never reaches back into the loop. Quaternions
are MuJoCo order (w, x, y, z) at this boundary; the MCAP writer converts to Foxglove's
(x, y, z, w). Implementations: ``cgsim.record.McapRecorder``, ``cgsim.viz.live.LiveViewer``,
``cgsim.record.progress.ProgressRecorder`` and the two below.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from cgsim.world.grid import OccupancyMap


@runtime_checkable
class Recorder(Protocol):
    def start(self, meta: dict, world_map: OccupancyMap, obstacle_height_m: float) -> None:
        """Begin a flight: run metadata (world, planner preset values, seed, start/goal, ...)
        and the true map so that a replay needs nothing else."""

    def log_state(
        self,
        t_s: float,
        pos_w: np.ndarray,  # (3,) m
        quat_wxyz: np.ndarray,  # (4,) body -> world, w first
        vel_w: np.ndarray,  # (3,) m/s
        setpoint_pos_w: np.ndarray,  # (3,) m
        setpoint_vel_w: np.ndarray,  # (3,) m/s
        motor_thrust_n: np.ndarray,  # (4,) N
    ) -> None:
        """Drone state, its setpoint and the motor commands (the loop calls this at >= 50 Hz)."""

    def log_scan(
        self,
        t_s: float,
        origin_w: np.ndarray,  # (3,) m
        dirs_w: np.ndarray,  # (N, 3) unit vectors, world
        ranges_m: np.ndarray,  # (N,) m; >= max_range_m means no hit
        max_range_m: float,
    ) -> None:
        """One range scan."""

    def log_grid(
        self,
        t_s: float,
        name: str,
        values: np.ndarray,  # (H, W) int8 or float, [iy, ix], row 0 = south
        resolution_m: float,
        origin_xy: tuple[float, float],
    ) -> None:
        """A map layer: "true_map", "context" (-1/0/1), "predicted" (P(occupied))."""

    def log_plan(
        self,
        t_s: float,
        mean_path_w: np.ndarray,  # (H, 3) m
        samples_w: np.ndarray,  # (L, H, 3) m
        weights: np.ndarray,  # (L,) normalised importance weights
        executed_w: np.ndarray,  # (M, 3) m, the path flown so far
    ) -> None:
        """One replan: the default policy's mean path, the sampled trajectories and weights."""

    def log_metrics(self, t_s: float, metrics: dict[str, float]) -> None:
        """Scalar metrics (N_eff, explored area, distance to goal, timings, ...)."""

    def log_text(self, t_s: float, level: str, msg: str) -> None:
        """A text message; level is debug, info, warning, error or fatal."""

    def close(self, summary: dict) -> None:
        """End the flight with its summary (outcome, metrics); the recorder is done after this."""


class NullRecorder:
    """A recorder that keeps nothing (the default when no log is wanted)."""

    def start(self, meta: dict, world_map: OccupancyMap, obstacle_height_m: float) -> None:
        pass

    def log_state(
        self, t_s, pos_w, quat_wxyz, vel_w, setpoint_pos_w, setpoint_vel_w, motor_thrust_n
    ) -> None:
        pass

    def log_scan(self, t_s, origin_w, dirs_w, ranges_m, max_range_m) -> None:
        pass

    def log_grid(self, t_s, name, values, resolution_m, origin_xy) -> None:
        pass

    def log_plan(self, t_s, mean_path_w, samples_w, weights, executed_w) -> None:
        pass

    def log_metrics(self, t_s: float, metrics: dict[str, float]) -> None:
        pass

    def log_text(self, t_s: float, level: str, msg: str) -> None:
        pass

    def close(self, summary: dict) -> None:
        pass


class TeeRecorder:
    """Hands every call to several recorders in order (e.g. an MCAP file and a live viewer)."""

    def __init__(self, *recorders: Recorder):
        self.recorders = list(recorders)

    def start(self, meta: dict, world_map: OccupancyMap, obstacle_height_m: float) -> None:
        for r in self.recorders:
            r.start(meta, world_map, obstacle_height_m)

    def log_state(self, *args, **kwargs) -> None:
        for r in self.recorders:
            r.log_state(*args, **kwargs)

    def log_scan(self, *args, **kwargs) -> None:
        for r in self.recorders:
            r.log_scan(*args, **kwargs)

    def log_grid(self, *args, **kwargs) -> None:
        for r in self.recorders:
            r.log_grid(*args, **kwargs)

    def log_plan(self, *args, **kwargs) -> None:
        for r in self.recorders:
            r.log_plan(*args, **kwargs)

    def log_metrics(self, t_s: float, metrics: dict[str, float]) -> None:
        for r in self.recorders:
            r.log_metrics(t_s, metrics)

    def log_text(self, t_s: float, level: str, msg: str) -> None:
        for r in self.recorders:
            r.log_text(t_s, level, msg)

    def close(self, summary: dict) -> None:
        for r in self.recorders:
            r.close(summary)
