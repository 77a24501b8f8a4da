"""The approach probe (``cgsim predictor eval --probe approach``): does the predictor foresee a
dead end before the drone flies into it?

For each dead-end preset the drone's approach is replayed on the grid: scans (the flight
sensor's 360 beams, 4 m) every ``step_m`` along the straight line from the start to the trap's
mouth, stopping ``distance_m`` (2-4 m) before it. From each such context the predictor completes
the trap's surroundings, and the probe counts:

- **recall**: the fraction of the trap's unseen wall cells predicted occupied, by the mean
  (``prob >= threshold``) and by each of the K samples (``*_sample``: pooled over samples);
- **precision**: the fraction of unobserved cells predicted occupied (same two ways) that are
  truly occupied (any obstacle), inside the scored region (the trap's bounding box plus
  ``margin_m``);
- **seen_wall_fraction**: how much of the trap's wall the context had already observed, i.e.
  what the predictor had to go on (from 2-4 m before the mouth with the 4 m sensor, little more
  than the tips of the U's arms);
- **by_reach_m**: the same scores by how far an unseen cell lies from the nearest observed cell
  (bands of ``reach_bands_m``: 0-1 m, 1-2 m, ...): how far past its context the predictor sees.
  The flights' ceiling reference with the true map only that near observed cells
  (``cg_truth`` with ``predicted_reach_m``, docs/cg.md) says how far it would have to.

The trap is the obstacle the start-goal line meets first (its 8-connected component of the true
map); the mouth is where that line enters the trap's bounding box. Counts are pooled over the
distances and sampling seeds of a preset (and over presets for ``all``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from scipy import ndimage

from cgsim import strict_json
from cgsim.errors import ConfigError
from cgsim.mapping.context import ContextMap
from cgsim.mapping.raycast import raycast_grid
from cgsim.predict.base import MapPredictor, Region
from cgsim.tables import Checked, setting
from cgsim.world.spec import World

DEAD_ENDS = ("dead_end", "dead_end_cluttered", "dead_end_deep", "dead_end_wide")
"""The dead-end world presets (``worlds/dead_end*.toml``)."""


@dataclass(frozen=True)
class ApproachProbeConfig(Checked):
    """What the approach probe flies and scores (values checked as a config file's are)."""

    where: ClassVar[str] = "approach probe"

    distances_m: tuple[float, ...] = (4.0, 3.0, 2.0)
    """How far before the trap's mouth each context stops (along the approach line); 0 is at
    the mouth, a negative distance that far past it, inside the trap."""
    k: int = setting(4, ge=1)
    """Samples per prediction."""
    seeds: int = setting(3, ge=1)
    """Sampling seeds per context (the contexts themselves are deterministic)."""
    threshold: float = setting(0.5, gt=0, le=1)
    """A cell counts as predicted occupied when the mean P(occupied) reaches this."""
    step_m: float = setting(0.25, gt=0)
    """Scan spacing along the approach (the flight scans every ~0.1 m at 1 m/s)."""
    n_beams: int = setting(360, ge=1)
    max_range_m: float = setting(4.0, gt=0)
    """Range of the scans (the flights' ``planar_360``: 4 m)."""
    margin_m: float = setting(2.0, ge=0)
    """Scored region: the trap's bounding box grown by this much (clipped to the map)."""
    reach_bands_m: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0)
    """Upper edges of the distance-from-context bands of ``by_reach_m`` (a last band beyond)."""


@dataclass(frozen=True)
class Trap:
    """Where a dead end lies on a world's grid."""

    walls: np.ndarray  # (H, W) bool
    """The trap's wall cells (one 8-connected component of the true map)."""
    mouth_xy: np.ndarray  # (2,) world, m
    """Where the start-goal line enters the trap's bounding box."""
    region: Region
    """The scored region (bounding box + margin)."""


@dataclass
class _Counts:
    """Cell counts behind recall and precision, for the mean and pooled over samples."""

    unseen_wall: int = 0
    seen_wall: int = 0
    """the trap's wall cells already observed in the context (what there is to go on)"""
    hit_mean: int = 0
    predicted_mean: int = 0
    correct_mean: int = 0
    hit_sample: int = 0
    predicted_sample: int = 0
    correct_sample: int = 0
    wall_sample: int = 0
    """unseen wall cells x samples (the denominator of the per-sample recall)."""
    n_predictions: int = 0
    """contexts x sampling seeds"""

    def add(self, other: _Counts) -> None:
        for key in vars(self):
            setattr(self, key, getattr(self, key) + getattr(other, key))

    def summary(self) -> dict[str, Any]:
        return {
            "predictions": self.n_predictions,
            "unseen_wall_cells": self.unseen_wall,
            "seen_wall_fraction": _ratio(self.seen_wall, self.seen_wall + self.unseen_wall),
            "recall_mean": _ratio(self.hit_mean, self.unseen_wall),
            "precision_mean": _ratio(self.correct_mean, self.predicted_mean),
            "recall_sample": _ratio(self.hit_sample, self.wall_sample),
            "precision_sample": _ratio(self.correct_sample, self.predicted_sample),
        }


def find_trap(world: World, margin_m: float = 2.0) -> Trap:
    """The dead end the straight start-goal line runs into (see the module docstring)."""
    truth = world.map.occupied
    frame = world.map.frame
    start, goal = np.asarray(world.start_xy, float), np.asarray(world.goal_xy, float)
    res = frame.resolution_m
    n = max(2, int(np.ceil(np.linalg.norm(goal - start) / (0.25 * res))))
    line = start + np.linspace(0.0, 1.0, n)[:, None] * (goal - start)  # (n, 2) world, m
    ix, iy, _ = frame.cells(line)
    hits = np.flatnonzero(truth[iy, ix])
    if hits.size == 0:
        raise ConfigError(
            f"world {world.name!r}: the start-goal line meets no obstacle: no dead end to probe"
        )
    labels, _ = ndimage.label(truth, structure=np.ones((3, 3), int))
    first = hits[0]
    walls = labels == labels[iy[first], ix[first]]
    rows, cols = np.flatnonzero(walls.any(axis=1)), np.flatnonzero(walls.any(axis=0))
    inside = (ix >= cols[0]) & (ix <= cols[-1]) & (iy >= rows[0]) & (iy <= rows[-1])
    mouth = line[int(np.argmax(inside))]
    m = int(round(margin_m / res))
    h, w = truth.shape
    region = (
        slice(max(0, int(rows[0]) - m), min(h, int(rows[-1]) + 1 + m)),
        slice(max(0, int(cols[0]) - m), min(w, int(cols[-1]) + 1 + m)),
    )
    return Trap(walls, mouth, region)


def approach_context(world: World, stop_xy: np.ndarray, cfg: ApproachProbeConfig) -> ContextMap:
    """The context sensed by scans every ``cfg.step_m`` on the line from the start to
    ``stop_xy`` (both ends scanned)."""
    start = np.asarray(world.start_xy, float)
    stop = np.asarray(stop_xy, float)
    length = float(np.linalg.norm(stop - start))
    n = max(1, int(np.ceil(length / cfg.step_m))) + 1
    angles = np.linspace(-np.pi, np.pi, cfg.n_beams, endpoint=False)
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    ctx = ContextMap.like(world.map)
    for pos in start + np.linspace(0.0, 1.0, n)[:, None] * (stop - start):
        ranges, hit = raycast_grid(world.map, pos, angles, cfg.max_range_m)
        ctx.integrate_beams(pos, pos + ranges[:, None] * dirs, hit)
    return ctx


def probe_world(
    predictor: MapPredictor, world: World, cfg: ApproachProbeConfig | None = None
) -> dict:
    """Recall and precision of ``predictor`` on one dead end: per distance, pooled, and pooled by
    distance from the context."""
    return _probe(predictor, world, cfg or ApproachProbeConfig())[0]


def _probe(
    predictor: MapPredictor, world: World, cfg: ApproachProbeConfig
) -> tuple[dict, _Counts, dict[str, _Counts]]:
    trap = find_trap(world, cfg.margin_m)
    start = np.asarray(world.start_xy, float)
    to_mouth = trap.mouth_xy - start
    length = float(np.linalg.norm(to_mouth))
    unit = to_mouth / max(length, 1e-9)
    truth = world.map.occupied[trap.region]
    walls = trap.walls[trap.region]
    bands = _band_names(cfg.reach_bands_m)
    pooled, by_distance = _Counts(), {}
    pooled_bands = {name: _Counts() for name in bands}
    for d in cfg.distances_m:
        if d >= length:
            raise ConfigError(
                f"world {world.name!r}: the mouth is {length:.2f} m from the start, so no "
                f"context can stop {d:g} m before it (distances_m)"
            )
        stop_xy = trap.mouth_xy - d * unit
        if bool(world.map.is_occupied_world(stop_xy)):
            raise ConfigError(
                f"world {world.name!r}: {d:g} m before the mouth, ({stop_xy[0]:.2f}, "
                f"{stop_xy[1]:.2f}) m, is inside an obstacle: no flight stops there (distances_m)"
            )
        ctx = approach_context(world, stop_xy, cfg)
        known = ctx.known[trap.region]
        band_of = _reach_band(ctx, cfg.reach_bands_m)[trap.region]
        in_band = {name: band_of == i for i, name in enumerate(bands)}  # observed cells: none
        counts = _Counts()
        for seed in range(cfg.seeds):
            rng = np.random.default_rng(seed)
            pred = predictor.predict(ctx, trap.region, cfg.k, rng)
            counts.add(_score(pred.prob, pred.samples, known, truth, walls, cfg))
            for name, mask in in_band.items():
                pooled_bands[name].add(
                    _score(pred.prob, pred.samples, ~mask, truth, walls & mask, cfg)
                )
        by_distance[f"{d:g}"] = counts.summary()
        pooled.add(counts)
    result = {
        "mouth_xy": [round(float(v), 3) for v in trap.mouth_xy],
        "wall_cells": int(trap.walls.sum()),
        "by_distance_m": by_distance,
        "pooled": pooled.summary(),
        "by_reach_m": _band_summaries(pooled_bands),
    }
    return result, pooled, pooled_bands


def approach_probe(
    predictor: MapPredictor,
    worlds: list[World],
    cfg: ApproachProbeConfig | None = None,
) -> dict:
    """The probe over several dead ends: each world's result and ``all`` (counts pooled)."""
    cfg = cfg or ApproachProbeConfig()
    out: dict = {
        "predictor": predictor.name,
        "k": cfg.k,
        "seeds": cfg.seeds,
        "threshold": cfg.threshold,
        "distances_m": list(cfg.distances_m),
        "max_range_m": cfg.max_range_m,
        "worlds": {},
    }
    total = _Counts()
    total_bands = {name: _Counts() for name in _band_names(cfg.reach_bands_m)}
    for world in worlds:
        result, counts, bands = _probe(predictor, world, cfg)
        total.add(counts)
        for name, band in bands.items():
            total_bands[name].add(band)
        out["worlds"][world.name] = result
    out["all"] = total.summary() | {"by_reach_m": _band_summaries(total_bands)}
    return out


def run_approach_probe(
    checkpoint: str | None = None,
    k: int = 4,
    out_dir: str | Path | None = None,
    presets: tuple[str, ...] = DEAD_ENDS,
    distances_m: tuple[float, ...] | None = None,
    sampler_steps: int | None = None,
    max_range_m: float | None = None,
) -> dict:
    """The probe of a diffusion checkpoint (default: the committed one) on the dead-end presets,
    torch on one thread (as flights run); with ``out_dir`` also written to
    ``<out_dir>/approach_probe.json`` (strict JSON). ``distances_m``: as
    :attr:`ApproachProbeConfig.distances_m` (default 4, 3, 2 m before the mouth);
    ``sampler_steps``: reverse steps per sample (None: the checkpoint's); ``max_range_m``: the
    scans' range (None: :attr:`ApproachProbeConfig.max_range_m`, the flights' 4 m sensor)."""
    import torch

    from cgsim.predict.diffusion import DiffusionPredictor
    from cgsim.world.presets import load_world

    torch.set_num_threads(1)
    overrides: dict[str, Any] = {} if sampler_steps is None else {"steps": sampler_steps}
    predictor = DiffusionPredictor.load(checkpoint, **overrides)
    cfg = ApproachProbeConfig(k=k)
    if distances_m is not None:
        cfg = replace(cfg, distances_m=tuple(distances_m))
    if max_range_m is not None:
        cfg = replace(cfg, max_range_m=float(max_range_m))
    report = approach_probe(predictor, [load_world(p) for p in presets], cfg)
    report["checkpoint"] = str(checkpoint) if checkpoint else "committed"
    report["sampler_steps"] = predictor.sampler_cfg.steps
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "approach_probe.json").write_text(strict_json.dumps(report, indent=2) + "\n")
    return report


def _score(
    prob: np.ndarray,
    samples: np.ndarray,
    known: np.ndarray,
    truth: np.ndarray,
    walls: np.ndarray,
    cfg: ApproachProbeConfig,
) -> _Counts:
    unknown = ~known
    unseen_wall = walls & unknown
    mean = (prob >= cfg.threshold) & unknown
    samp = samples & unknown[None]
    k = samples.shape[0]
    return _Counts(
        unseen_wall=int(unseen_wall.sum()),
        seen_wall=int((walls & known).sum()),
        hit_mean=int((mean & unseen_wall).sum()),
        predicted_mean=int(mean.sum()),
        correct_mean=int((mean & truth).sum()),
        hit_sample=int((samp & unseen_wall[None]).sum()),
        predicted_sample=int(samp.sum()),
        correct_sample=int((samp & truth[None]).sum()),
        wall_sample=int(unseen_wall.sum()) * k,
        n_predictions=1,
    )


def _band_names(edges_m: tuple[float, ...]) -> list[str]:
    """``(1, 2)`` -> ``["0-1", "1-2", ">2"]`` (metres from the nearest observed cell)."""
    if not edges_m or any(b <= a for a, b in zip((0.0, *edges_m), edges_m, strict=False)):
        raise ConfigError(f"reach_bands_m must be increasing and > 0, got {edges_m}")
    lows = (0.0, *edges_m)
    return [f"{a:g}-{b:g}" for a, b in zip(lows, edges_m, strict=False)] + [f">{edges_m[-1]:g}"]


def _reach_band(ctx: ContextMap, edges_m: tuple[float, ...]) -> np.ndarray:
    """(H, W) int: each unobserved cell's band by its distance to the nearest observed cell (as
    ``predicted_reach_m`` measures it); -1 on observed cells."""
    band = np.searchsorted(np.asarray(edges_m, float), ctx.distance_to_observed_m(), side="left")
    return np.where(ctx.known, -1, band)


def _band_summaries(bands: dict[str, _Counts]) -> dict[str, dict[str, Any]]:
    """Per band: the scores without ``seen_wall_fraction`` (a band holds no observed cell)."""
    return {
        name: {k: v for k, v in counts.summary().items() if k != "seen_wall_fraction"}
        for name, counts in bands.items()
    }


def _ratio(num: int, den: int) -> float | None:
    return round(num / den, 4) if den else None
