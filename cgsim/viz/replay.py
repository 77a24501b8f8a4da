"""``ReplayViewer``: a recorded flight on a timeline (slider, play/pause, speed, layers, plots).

Every plot carries a time cursor (a vertical line at the slider's time: ``cursor_plot_data``)
and the layers have a legend of their colours; play advances the slider, which redraws the scene.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
from viser import uplot

from cgsim.errors import ConfigError
from cgsim.record.flight_log import FlightLog
from cgsim.viz.placement import place
from cgsim.viz.scene import DEFAULT_LAYERS, LAYERS, log_world_primitives
from cgsim.viz.server import SceneServer, ViewerConfig

SPEEDS = ("0.25", "0.5", "1", "2", "4", "8")
_PLOT_COLOURS = ("#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9")  # Okabe-Ito
CURSOR_COLOUR = "#000000"

LEGEND = "  \n".join(  # two spaces before a newline: a Markdown line break
    [
        "**legend**",
        "drone: yellow rear and vermillion front rotors, a yellow beacon above it",
        "setpoint (the controller's target): magenta ball",
        "flown path: blue",
        "scan hits: red points",
        "plan: green mean path, orange executed segment, samples from blue (light) to red "
        "(heavy importance weight)",
        "context: white observed free, red observed occupied",
        "predicted: P(occupied) from blue (0) to red (1)",
        "walls: grey boxes; the map's boundary walls see-through",
    ]
)


def cursor_plot_data(
    t_s: np.ndarray, values: np.ndarray, t_cursor_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, cursor, series) for a uPlot with a vertical time cursor at ``t_cursor_s``.

    Four samples at the cursor's time are inserted into the x axis; the series passes through
    them at its interpolated value (its line is unchanged) and so does the cursor series, but for
    the middle two, which are the series' minimum and maximum: a vertical line. Elsewhere the
    cursor lies under the series (drawn after it, thicker), as uPlot has no gaps without nulls.
    """
    t = np.asarray(t_s, dtype=float)
    v = np.nan_to_num(np.asarray(values, dtype=float), nan=0.0)  # NaN breaks uPlot's ranges
    if len(t) == 0:
        return t, v.copy(), v
    tc = float(np.clip(t_cursor_s, t[0], t[-1]))
    k = int(np.searchsorted(t, tc, side="right"))
    at = float(np.interp(tc, t, v))
    lo, hi = float(v.min()), float(v.max())
    x = np.concatenate([t[:k], [tc] * 4, t[k:]])
    series = np.concatenate([v[:k], [at] * 4, v[k:]])
    cursor = series.copy()
    cursor[k + 1 : k + 3] = (lo, hi)
    return x, cursor, series


@dataclass
class ReplayConfig:
    speed: float = 1.0
    """Playback speed (log seconds per wall second); one of 0.25 .. 8."""
    fps: float = 20.0
    """Frames per wall second while playing."""
    autoplay: bool = False
    layers: tuple[str, ...] = DEFAULT_LAYERS
    """Layers shown at first (the others can be switched on in the GUI)."""
    max_plots: int = 6

    def __post_init__(self) -> None:
        if f"{self.speed:g}" not in SPEEDS:
            raise ConfigError(
                f"replay: speed must be one of {', '.join(SPEEDS)}, got {self.speed:g}"
            )
        if not self.fps > 0:
            raise ConfigError(f"replay: fps must be > 0, got {self.fps}")
        unknown = set(self.layers) - set(LAYERS)
        if unknown:
            raise ConfigError(f"replay: unknown layers {sorted(unknown)}; known: {sorted(LAYERS)}")


class ReplayViewer:
    """Serves ``log``; moving the time slider redraws every visible layer at that time."""

    def __init__(
        self, log: FlightLog, viewer: ViewerConfig | None = None, config: ReplayConfig | None = None
    ):
        self.log = log
        self.config = config or ReplayConfig()
        self.scene = SceneServer(viewer)
        self.scene.frame_area(log.world_map.bounds_m, log.obstacle_height_m)
        self.scene.apply(log_world_primitives(log))
        self.t0, self.t1 = log.start_time_s, max(log.end_time_s, log.start_time_s + 1e-3)
        self._shown: dict[str, object] = {}  # layer -> key of what is drawn
        self._cursor_t: float | None = None  # where the plots' cursors were last drawn
        self._names: dict[str, list[str]] = {}  # layer -> scene names drawn
        self._lock = threading.RLock()
        self._playing = self.config.autoplay
        self._stop = threading.Event()
        self._build_gui()
        self.show(self.t0)
        self._thread = threading.Thread(target=self._play_loop, name="replay-play", daemon=True)
        self._thread.start()

    # --- GUI -------------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.scene.server.gui
        meta = self.log.meta
        gui.add_markdown(
            f"**{meta.get('world', '?')}** / {meta.get('planner', '?')} / "
            f"seed {meta.get('seed', '?')}"
            f"  \n{self.log.path.name}, {self.t1 - self.t0:.1f} s"
        )
        self.status = gui.add_markdown("")
        step = float(np.median(np.diff(self.log.states.t_s))) if len(self.log.states) > 1 else 0.01
        self.slider = gui.add_slider(
            "time (s)", min=self.t0, max=self.t1, step=step, initial_value=self.t0
        )
        self.slider.on_update(lambda _: self.show(self.slider.value))
        self.play_button = gui.add_button("Pause" if self._playing else "Play")
        self.play_button.on_click(lambda _: self.toggle_play())
        self.speed = gui.add_dropdown(
            "speed", options=SPEEDS, initial_value=f"{self.config.speed:g}"
        )
        self.checkboxes = {}
        with gui.add_folder("layers"):
            for name in LAYERS:
                box = gui.add_checkbox(name, initial_value=name in self.config.layers)
                box.on_update(lambda _: self.show(self.slider.value))
                self.checkboxes[name] = box
            self.legend = gui.add_markdown(LEGEND)
        self.plots = {}
        with gui.add_folder("metrics"):
            for i, (name, (t, v)) in enumerate(
                sorted(self.log.metrics.items())[: self.config.max_plots]
            ):
                colour = _PLOT_COLOURS[i % len(_PLOT_COLOURS)]
                self.plots[name] = gui.add_uplot(
                    data=cursor_plot_data(t, v, self.t0),
                    series=(
                        uplot.Series(label="t (s)"),
                        uplot.Series(label="now", stroke=CURSOR_COLOUR, width=1),
                        uplot.Series(label=name, stroke=colour, width=2.5),  # drawn on top
                    ),
                    title=name,
                    scales={"x": uplot.Scale(time=False)},  # seconds, not dates
                    aspect=2.0,
                )

    def toggle_play(self) -> None:
        self._playing = not self._playing
        if self._playing and self.slider.value >= self.t1:
            # viser's value setter is not seen by mypy through the generic handle base
            self.slider.value = self.t0  # type: ignore[misc]
        self.play_button.label = "Pause" if self._playing else "Play"

    def _play_loop(self) -> None:
        period = 1.0 / self.config.fps
        while not self._stop.wait(period):
            if not self._playing:
                continue
            t = min(self.slider.value + float(self.speed.value) * period, self.t1)
            if t >= self.t1:  # the end: stop before drawing the last frame
                self._playing = False
                self.play_button.label = "Play"
            # fires the slider callback, which draws (ignore: viser setter unseen by mypy)
            self.slider.value = t  # type: ignore[misc]

    # --- drawing ---------------------------------------------------------------------------
    @property
    def visible_layers(self) -> list[str]:
        return [name for name, box in self.checkboxes.items() if box.value]

    def show(self, t_s: float) -> None:
        """Draw every visible layer at ``t_s`` (unchanged layers are not resent)."""
        with self._lock:
            visible = set(self.visible_layers)
            for name, layer in LAYERS.items():
                if name not in visible:
                    self._clear(name)
                    continue
                key, prims = layer(self.log, t_s)
                if name in self._shown and self._shown[name] == key:
                    continue
                stale = set(self._names.get(name, [])) - {p.name for p in prims}
                for node in stale:
                    self.scene.remove(node)
                place(self.scene, prims)
                self._names[name] = [p.name for p in prims]
                self._shown[name] = key
            self._move_cursors(t_s)
            self.status.content = self.status_text(t_s)

    def _move_cursors(self, t_s: float) -> None:
        """Redraw each plot's time cursor (skipped while it moved less than a pixel's worth)."""
        if self._cursor_t is not None and abs(t_s - self._cursor_t) < (self.t1 - self.t0) / 500:
            return
        self._cursor_t = t_s
        for name, plot in self.plots.items():
            t, v = self.log.metrics[name]
            plot.data = cursor_plot_data(t, v, t_s)

    def _clear(self, layer: str) -> None:
        for node in self._names.pop(layer, []):
            self.scene.remove(node)
        self._shown.pop(layer, None)

    def status_text(self, t_s: float) -> str:
        i = self.log.states.index_at(t_s)
        if i < 0:
            return f"t = {t_s:.2f} s"
        x, y, z = self.log.states.pos_w[i]
        return f"t = {t_s:.2f} s, drone at ({x:.2f}, {y:.2f}, {z:.2f}) m"

    @property
    def url(self) -> str:
        return self.scene.url

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.scene.stop()
