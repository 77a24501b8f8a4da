"""Report figures (matplotlib, Agg backend): curves vs time, path lengths, flown paths on maps.

Each function takes result rows and a figure path, writes the figure in every format of its
``FigureStyle`` (``path`` with each format's suffix) and returns the first file written, or None
when the rows hold nothing to draw (e.g. no M_Acc without a predictor planner).

Figures are for papers: the Okabe-Ito palette with a line style per planner (told apart without
colour), the statistic behind every line, band and bar written on the figure, and confidence
bands and error bars clipped to each metric's range (a distance is never below 0 m, an accuracy
never above 1), which the figure says.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import stats as _stats  # noqa: E402

from cgsim.experiments.aggregate import (  # noqa: E402
    planner_sort_key,
    resample_series,
    row_context,
    row_family,
    row_planner,
)

# Okabe & Ito (2008), "Color Universal Design": told apart under every common colour blindness
OKABE_ITO = {
    "orange": "#E69F00",
    "sky_blue": "#56B4E9",
    "bluish_green": "#009E73",
    "yellow": "#F0E442",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "reddish_purple": "#CC79A7",
    "black": "#000000",
}
PLANNER_STYLE = {
    "ci": {"color": OKABE_ITO["orange"], "label": "CI", "linestyle": ":"},
    "cn": {"color": OKABE_ITO["blue"], "label": "CN", "linestyle": "-"},
    "cg": {"color": OKABE_ITO["vermillion"], "label": "CG", "linestyle": "-."},
    "oracle": {"color": OKABE_ITO["black"], "label": "oracle", "linestyle": "--"},
}
_OTHER_COLOURS = ("bluish_green", "reddish_purple", "sky_blue", "yellow")
_HATCH = {":": "..", "-.": "//", "--": "xx"}
"""Bar hatching by planner line style: bars told apart without colour too."""
START_COLOUR, GOAL_COLOUR = OKABE_ITO["bluish_green"], OKABE_ITO["reddish_purple"]

FORMATS = ("png", "svg", "pdf")
SERIES_RANGE: dict[str, tuple[float, float]] = {
    "dist_to_goal_m": (0.0, math.inf),
    "explored_area_m2": (0.0, math.inf),
    "m_acc_unobserved": (0.0, 1.0),
    "m_acc_map": (0.0, 1.0),
    "n_eff": (-math.inf, math.inf),
}
"""The range each per-step series can take; bands are clipped to it."""


@dataclass(frozen=True)
class FigureStyle:
    """How figures are written: formats (``path`` with each suffix) and raster resolution."""

    formats: tuple[str, ...] = ("png", "svg")
    dpi: int = 200
    """Dots per inch of raster formats (PNG); SVG and PDF are vector."""
    confidence: float = 0.95


DEFAULT_STYLE = FigureStyle()


def style(planner: str, index: int = 0) -> dict[str, Any]:
    colour = OKABE_ITO[_OTHER_COLOURS[index % len(_OTHER_COLOURS)]]
    default = {"color": colour, "label": planner, "linestyle": "-"}
    return dict(PLANNER_STYLE.get(planner, default))


def range_text(bounds: tuple[float, float]) -> str:
    """ "[0, 1]" or "[0, inf)" for a figure's note; "" for an unbounded metric."""
    lo, hi = bounds
    if math.isinf(lo) and math.isinf(hi):
        return ""
    left = "(-inf" if math.isinf(lo) else f"[{lo:g}"
    right = "inf)" if math.isinf(hi) else f"{hi:g}]"
    return f"{left}, {right}"


def _note(fig, text: str) -> None:
    """The statistic behind the figure, written under it."""
    fig.text(0.01, 0.005, text, fontsize=7, ha="left", va="bottom", wrap=True)


def _ok(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if r.get("status") == "ok"]


def t_half_width(values: np.ndarray, confidence: float = 0.95) -> np.ndarray:
    """Half the Student-t confidence interval of the mean over axis 0 (0 for one sample)."""
    n = values.shape[0]
    if n < 2:
        return np.zeros(values.shape[1:])
    q = _stats.t.ppf(0.5 + confidence / 2, n - 1)
    return q * values.std(axis=0, ddof=1) / math.sqrt(n)


def _band(
    ax,
    grid: np.ndarray,
    values: np.ndarray,
    st: dict[str, Any],
    bounds: tuple[float, float] = (-math.inf, math.inf),
    confidence: float = 0.95,
) -> None:
    """Mean curve and its t confidence band over episodes, clipped to ``bounds``."""
    mean = values.mean(axis=0)
    n = values.shape[0]
    label = f"{st.pop('label')} (n={n})"
    ax.plot(grid, mean, label=label, **st)
    if n > 1:
        half = t_half_width(values, confidence)
        low, high = np.clip(mean - half, *bounds), np.clip(mean + half, *bounds)
        ax.fill_between(grid, low, high, color=st["color"], alpha=0.15, lw=0)


def band_note(bounds: tuple[float, float], confidence: float) -> str:
    clip = range_text(bounds)
    return (
        f"Lines: mean over the n episodes (hold-last after an episode ends); bands: "
        f"{100 * confidence:g} % Student-t confidence interval of the mean"
        + (f", clipped to the metric's range {clip}." if clip else ".")
    )


def _families(rows: list[dict[str, Any]]) -> list[str]:
    return sorted({row_family(r) for r in rows})


def _planners(rows: list[dict[str, Any]]) -> list[str]:
    return sorted({row_planner(r) for r in rows}, key=planner_sort_key)


def _subplots(n: int, width: float = 4.6, height: float = 3.4):
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n])


def _save(fig, path: Path, fig_style: FigureStyle) -> Path:
    """Write ``path`` in each format of ``fig_style``; returns the first file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout(rect=(0, 0.05, 1, 1))  # room for the note at the bottom
    written = []
    for fmt in fig_style.formats:
        out = path.with_suffix(f".{fmt}")
        # no creation date in SVG/PDF metadata: the same rows give the same files
        fig.savefig(out, dpi=fig_style.dpi, metadata={"Date": None} if fmt != "png" else None)
        written.append(out)
    plt.close(fig)
    return written[0]


def plot_series_vs_time(
    rows: list[dict[str, Any]],
    series: str,
    ylabel: str,
    path: Path,
    context: float | None = 0.0,
    fig_style: FigureStyle = DEFAULT_STYLE,
) -> Path | None:
    """One panel per world family, a mean curve per planner (episodes at ``context`` only)."""
    rows = [r for r in _ok(rows) if context is None or row_context(r) == context]
    families = [
        f
        for f in _families(rows)
        if resample_series([r for r in rows if row_family(r) == f], series)[0].size
    ]
    if not families:
        return None
    bounds = SERIES_RANGE.get(series, (-math.inf, math.inf))
    fig, axes = _subplots(len(families))
    for ax, family in zip(axes, families, strict=True):
        members = [r for r in rows if row_family(r) == family]
        for i, planner in enumerate(_planners(members)):
            grid, values = resample_series(
                [r for r in members if row_planner(r) == planner], series
            )
            if values.size:
                _band(ax, grid, values, style(planner, i), bounds, fig_style.confidence)
        ax.set_title(family)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    _note(fig, band_note(bounds, fig_style.confidence))
    return _save(fig, path, fig_style)


def plot_n_eff_by_context(
    rows: list[dict[str, Any]], path: Path, fig_style: FigureStyle = DEFAULT_STYLE
) -> Path | None:
    """N_eff vs time, one panel per planner, a curve per initial-context level."""
    rows = _ok(rows)
    levels = sorted({row_context(r) for r in rows})
    planners = _planners(rows)
    if not rows or len(levels) < 2:
        return None
    fig, axes = _subplots(len(planners))
    cmap = plt.get_cmap("viridis")  # perceptually uniform and colour-blind safe: ordered levels
    bounds = SERIES_RANGE["n_eff"]
    for ax, planner in zip(axes, planners, strict=True):
        for j, level in enumerate(levels):
            members = [r for r in rows if row_planner(r) == planner and row_context(r) == level]
            grid, values = resample_series(members, "n_eff")
            if values.size:
                st = {"color": cmap(j / max(1, len(levels) - 1)), "label": f"{100 * level:.0f} %"}
                _band(ax, grid, values, st, bounds, fig_style.confidence)
        ax.set_title(f"{style(planner)['label']}: N_eff by initial context")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("N_eff (m / m²)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, title="revealed")
    _note(fig, band_note(bounds, fig_style.confidence))
    return _save(fig, path, fig_style)


def plot_path_length_per_map(
    rows: list[dict[str, Any]], path: Path, fig_style: FigureStyle = DEFAULT_STYLE
) -> Path | None:
    """Grouped bars: mean flown path length of successful episodes per world and planner, with
    the t confidence interval of each mean (clipped at 0 m)."""
    rows = [r for r in _ok(rows) if r["outcome"] == "goal" and row_context(r) == 0.0]
    if not rows:
        return None
    worlds = sorted({r["config"]["world"] for r in rows})
    planners = _planners(rows)
    width = 0.8 / len(planners)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.6 * len(worlds) * len(planners)), 3.8))
    x = np.arange(len(worlds))
    for i, planner in enumerate(planners):
        means, below, above = [], [], []
        for world in worlds:
            v = np.array(
                [
                    r["summary"]["path_length_m"]
                    for r in rows
                    if r["config"]["world"] == world and row_planner(r) == planner
                ],
                dtype=float,
            )
            mean = float(v.mean()) if v.size else np.nan
            half = float(t_half_width(v[:, None], fig_style.confidence)[0]) if v.size else 0.0
            means.append(mean)
            below.append(min(half, mean) if v.size else 0.0)  # a length is never below 0 m
            above.append(half)
        st = style(planner, i)
        ax.bar(
            x + (i - (len(planners) - 1) / 2) * width,
            means,
            width,
            yerr=np.array([below, above]),
            color=st["color"],
            hatch=_HATCH.get(st["linestyle"], ""),
            edgecolor="white",
            label=st["label"],
            capsize=2,
        )
    ax.set_xticks(x, worlds, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("path length (m), successful flights")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    _note(
        fig,
        f"Bars: mean path length of the successful flights; error bars: "
        f"{100 * fig_style.confidence:g} % Student-t confidence interval of the mean, clipped "
        f"at 0 m (none for a single flight).",
    )
    return _save(fig, path, fig_style)


def plot_flown_paths(
    rows: list[dict[str, Any]],
    maps: dict[str, Any],
    path: Path,
    max_maps: int = 4,
    fig_style: FigureStyle = DEFAULT_STYLE,
) -> Path | None:
    """A few maps with every planner's flown paths overlaid (``maps``: world name -> World)."""
    rows = [r for r in _ok(rows) if r.get("flown_path_xy") and r["config"]["world"] in maps]
    worlds = sorted({r["config"]["world"] for r in rows})[:max_maps]
    if not worlds:
        return None
    fig, axes = _subplots(len(worlds), width=4.4, height=4.4)
    for ax, name in zip(axes, worlds, strict=True):
        world = maps[name]
        x0, y0, x1, y1 = world.map.bounds_m
        ax.imshow(
            world.map.occupied,
            origin="lower",
            extent=(x0, x1, y0, y1),
            cmap="Greys",
            vmin=0,
            vmax=1.6,
            interpolation="nearest",
        )
        seen: set[str] = set()
        members = sorted(
            (r for r in rows if r["config"]["world"] == name),
            key=lambda r: planner_sort_key(row_planner(r)),
        )
        for r in members:
            planner = row_planner(r)
            st = style(planner, _planners(rows).index(planner))
            xy = np.asarray(r["flown_path_xy"])
            ax.plot(
                xy[:, 0],
                xy[:, 1],
                color=st["color"],
                lw=1.2,
                alpha=0.8,
                linestyle=st.get("linestyle", "-"),
                label=None if planner in seen else st["label"],
            )
            if r["outcome"] == "collision":
                ax.plot(*xy[-1], "x", color=st["color"], ms=7)
            seen.add(planner)
        ax.plot(*world.start_xy, "o", color=START_COLOUR, ms=6, label="start")
        ax.plot(*world.goal_xy, "*", color=GOAL_COLOUR, ms=10, label="goal")
        ax.set_title(name, fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(fontsize=7, loc="best")
    _note(fig, "Every flight's path (obstacles dark); x: a collision.")
    return _save(fig, path, fig_style)
