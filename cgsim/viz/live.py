"""``LiveViewer``: a ``cgsim.run.recorder.Recorder`` that draws a flight while it is flown.

Hand it to the episode loop instead of an ``McapRecorder``, or next to one through
``cgsim.run.recorder.TeeRecorder`` (as ``cgsim fly --viser`` does). Updates are throttled on the
wall clock so that a viewer never slows the loop down much: the drone at ``max_fps``, map layers
every ``grid_period_s``, plots every ``plot_period_s``.
"""

from __future__ import annotations

import time
from collections import defaultdict
from dataclasses import dataclass

import numpy as np
import viser
from viser import uplot

from cgsim.record.flight_log import PlanFrame, ScanFrame
from cgsim.viz import scene as S
from cgsim.viz.placement import place
from cgsim.viz.primitives import Lines
from cgsim.viz.server import SceneServer, ViewerConfig
from cgsim.world.grid import OccupancyMap


@dataclass
class LiveViewerConfig:
    max_fps: float = 30.0
    """Most drone/scan/plan redraws per wall second."""
    grid_period_s: float = 0.5
    """Wall seconds between redraws of one map layer."""
    plot_period_s: float = 1.0
    """Wall seconds between plot refreshes."""
    flown_spacing_m: float = 0.05
    max_text_lines: int = 8


class LiveViewer:
    """A viser viewer fed through the ``Recorder`` methods."""

    def __init__(self, viewer: ViewerConfig | None = None, config: LiveViewerConfig | None = None):
        self.config = config or LiveViewerConfig()
        self.scene = SceneServer(viewer)
        gui = self.scene.server.gui
        self.title = gui.add_markdown("waiting for a flight")
        self.status = gui.add_markdown("")
        self.text = gui.add_markdown("")
        self._plots_folder = gui.add_folder("metrics")
        self._plots: dict[str, viser.GuiUplotHandle] = {}
        self._series: dict[str, list[tuple[float, float]]] = defaultdict(list)
        self._lines: list[str] = []
        self._flown: list[np.ndarray] = []
        self._last: dict[str, float] = defaultdict(lambda: -np.inf)
        self._beacon_top_m: float | None = None  # set by start (from the obstacle height)
        self._last_state: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.counts: dict[str, int] = defaultdict(int)
        """Calls received per method (for tests and the status line)."""

    @property
    def url(self) -> str:
        return self.scene.url

    def _due(self, key: str, period_s: float) -> bool:
        now = time.monotonic()
        if now - self._last[key] < period_s:
            return False
        self._last[key] = now
        return True

    # --- Recorder ----------------------------------------------------------------------------
    def start(self, meta: dict, world_map: OccupancyMap, obstacle_height_m: float) -> None:
        self.counts["start"] += 1
        self._beacon_top_m = S.beacon_top_m(obstacle_height_m)
        self.scene.frame_area(world_map.bounds_m, obstacle_height_m)
        self.scene.apply(
            S.world_primitives(
                world_map,
                obstacle_height_m,
                meta.get("start_xy"),
                meta.get("goal_xy"),
                float(meta.get("altitude_m", 1.0)),
            )
        )
        self.title.content = (
            f"**live: {meta.get('world', '?')}** / {meta.get('planner', '?')} / "
            f"seed {meta.get('seed', '?')}"
        )

    def log_state(
        self, t_s, pos_w, quat_wxyz, vel_w, setpoint_pos_w, setpoint_vel_w, motor_thrust_n
    ) -> None:
        self.counts["log_state"] += 1
        pos = np.asarray(pos_w, dtype=float)
        if not self._flown or np.linalg.norm(pos - self._flown[-1]) >= self.config.flown_spacing_m:
            self._flown.append(pos.copy())
        self._last_state = (pos, np.asarray(quat_wxyz, float), np.asarray(setpoint_pos_w, float))
        if not self._due("state", 1.0 / self.config.max_fps):
            return
        self._draw_state(*self._last_state)
        speed = float(np.linalg.norm(vel_w))
        x, y, z = pos
        self.status.content = (
            f"t = {t_s:.2f} s, drone at ({x:.2f}, {y:.2f}, {z:.2f}) m, {speed:.2f} m/s"
        )

    def _draw_state(self, pos: np.ndarray, quat_wxyz: np.ndarray, setpoint: np.ndarray) -> None:
        prims = S.drone_primitives(pos, quat_wxyz, self._beacon_top_m)
        prims.append(S.Sphere("/setpoint", setpoint, 0.04, S.SETPOINT_RGB))
        segs = S.path_segments(S.thin_points(np.asarray(self._flown)))
        if len(segs):
            prims.append(Lines("/flown", segs, S.FLOWN_RGB, 0.02))
        place(self.scene, prims)

    def log_scan(self, t_s, origin_w, dirs_w, ranges_m, max_range_m) -> None:
        self.counts["log_scan"] += 1
        if not self._due("scan", 1.0 / self.config.max_fps):
            return
        ranges = np.asarray(ranges_m, dtype=float)
        scan = ScanFrame(
            t_s,
            np.asarray(origin_w, float),
            np.asarray(dirs_w, float),
            ranges,
            ranges < max_range_m,
            float(max_range_m),
        )
        self.scene.apply(S.scan_primitives(scan))

    def log_grid(self, t_s, name, values, resolution_m, origin_xy) -> None:
        self.counts["log_grid"] += 1
        if name == "true_map" or not self._due(f"grid/{name}", self.config.grid_period_s):
            return  # the true map is already drawn on the floor
        z = S.layer_height_m(name)
        self.scene.apply(
            [S.flat_image(f"/grids/{name}", S.grid_rgba(name, values), resolution_m, origin_xy, z)]
        )

    def log_plan(self, t_s, mean_path_w, samples_w, weights, executed_w) -> None:
        self.counts["log_plan"] += 1
        if not self._due("plan", 1.0 / self.config.max_fps):
            return
        plan = PlanFrame(
            t_s,
            np.asarray(mean_path_w, float),
            np.asarray(samples_w, float),
            np.asarray(weights, float),
            np.asarray(executed_w, float),
            np.zeros((0, 3)),
        )
        self.scene.apply(S.plan_primitives(plan))

    def log_metrics(self, t_s: float, metrics: dict[str, float]) -> None:
        self.counts["log_metrics"] += 1
        for k, v in metrics.items():
            self._series[k].append((t_s, float(v)))
        if self._due("plots", self.config.plot_period_s):
            self._refresh_plots()

    def _refresh_plots(self) -> None:
        for k, pts in self._series.items():
            arr = np.nan_to_num(np.asarray(pts, dtype=float), nan=0.0)
            data = (arr[:, 0], arr[:, 1])
            if k in self._plots:
                self._plots[k].data = data
                continue
            with self._plots_folder:
                self._plots[k] = self.scene.server.gui.add_uplot(
                    data=data,
                    series=(
                        uplot.Series(label="t (s)"),
                        uplot.Series(label=k, stroke="#d62728", width=2),
                    ),
                    title=k,
                    scales={"x": uplot.Scale(time=False)},  # seconds, not dates
                    aspect=2.0,
                )

    def log_text(self, t_s: float, level: str, msg: str) -> None:
        self.counts["log_text"] += 1
        self._lines = (self._lines + [f"`{t_s:7.2f} s` {level}: {msg}"])[
            -self.config.max_text_lines :
        ]
        self.text.content = "  \n".join(self._lines)

    def close(self, summary: dict) -> None:
        self.counts["close"] += 1
        if self._last_state is not None:  # the throttle may have skipped the last states
            self._draw_state(*self._last_state)
        self._refresh_plots()
        brief = ", ".join(
            f"{k} = {v:.3g}" if isinstance(v, float) else f"{k} = {v}"
            for k, v in summary.items()
            if isinstance(v, (int, float, str))
        )
        self.status.content = f"flight over: {brief}"

    def stop(self) -> None:
        self.scene.stop()
