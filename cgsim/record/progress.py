"""``ProgressRecorder``: prints the simulation time a flight has reached (`cgsim fly --progress`).

One line ``t <seconds>`` per ``period_s`` of simulation time on a text stream (stderr by default),
flushed at once, so that a person or a supervising process can follow a headless flight. Like
``McapRecorder`` it meets the loop's ``Recorder`` protocol by its methods alone, so record/ needs
nothing of run/.
"""

from __future__ import annotations

import sys
from typing import TextIO

from cgsim.errors import ConfigError
from cgsim.world.grid import OccupancyMap


class ProgressRecorder:
    """A recorder that keeps nothing and reports the simulation time it has reached."""

    def __init__(self, period_s: float = 1.0, stream: TextIO | None = None):
        if not period_s > 0:
            raise ConfigError(f"progress: period_s must be > 0, got {period_s}")
        self.period_s = period_s
        self.stream = stream
        self._next_s = 0.0

    def start(self, meta: dict, world_map: OccupancyMap, obstacle_height_m: float) -> None:
        pass

    def log_state(
        self, t_s, pos_w, quat_wxyz, vel_w, setpoint_pos_w, setpoint_vel_w, motor_thrust_n
    ) -> None:
        if t_s + 1e-9 >= self._next_s:
            print(f"t {t_s:.2f}", file=self.stream or sys.stderr, flush=True)
            self._next_s = t_s + self.period_s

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
        print(f"done {summary.get('outcome', '')}", file=self.stream or sys.stderr, flush=True)
