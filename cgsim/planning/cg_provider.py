"""``cg``: the context-generative default policy's planning map (observed + predicted cells).

The planning map is the current context with the map predictor's completion of its unknown cells
in one or two 64x64-cell windows around the drone and towards the goal:

- observed cells: occupancy 0 / 1 from the *current* context, reliability 1;
- unknown cells inside a predicted window: a predicted obstacle (occupancy 1) where the
  predictor's probability reaches ``confidence_threshold``, else free (occupancy 0); reliability
  is the agreement of the K samples, ``|2 mean(samples) - 1|``, capped at ``reliability_max``;
- unknown cells outside every window: free with reliability 0, as for ``cn``.

Keeping ``reliability_max`` below 0.5 keeps predicted obstacles out of the planner's "certain"
set (the reward's dead-on-impact rule and the fcl safety check): RRT* routes round them and the
samples pay for entering them, but a wrong prediction never blocks the way.

Prediction is the expensive part (~0.1-0.3 s per window with K = 4 on one CPU core), so it runs
only when the explored area has grown by ``repredict_area_m2`` or ``repredict_period_s`` has
passed (flight time); between predictions the last one is reused and only the observed cells are
refreshed. Planning never imports MuJoCo; torch loads only with the diffusion predictor.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cgsim.errors import ConfigError
from cgsim.mapping.context import ContextMap
from cgsim.mapping.observation import Observation
from cgsim.planning.maps import PlanningMap
from cgsim.predict import make_predictor, predictor_names
from cgsim.predict.base import MapPredictor, Region
from cgsim.tables import Checked, from_table, setting
from cgsim.world.spec import World

_PREDICTORS: dict[tuple[str, tuple], MapPredictor] = {}
"""Predictors loaded in this process, reused across flights (a sweep worker flies many)."""


@dataclass
class CgProviderConfig(Checked):
    """The ``[provider_options]`` of a ``cg`` planner preset."""

    where = "cg planner"
    prefix = "provider_options"

    predictor: str = setting("diffusion", choices=tuple(predictor_names()))
    """Map predictor name (``cgsim.predict.make_predictor``)."""
    predictor_options: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments of the predictor (e.g. ``path`` of a diffusion checkpoint)."""
    k: int = setting(4, ge=1)
    """Samples per prediction (their agreement is the reliability of predicted cells)."""
    repredict_area_m2: float = setting(6.0, ge=0)
    """Predict again once the explored area has grown by this much since the last prediction."""
    repredict_period_s: float = setting(1.0, gt=0)
    """... or once this much flight time has passed since it."""
    window_cells: int = setting(64, ge=8)
    """Side of each predicted window, cells (the diffusion model's tile)."""
    n_windows: int = setting(1, choices=(1, 2))
    """Windows per prediction: 1 (around the drone, towards the goal) or 2 (plus one further on)."""
    behind_fraction: float = setting(0.25, ge=0, le=0.5)
    """Where the drone sits in its window along the goal direction (0 = back edge, 0.5 = centre)."""
    confidence_threshold: float = setting(0.5, gt=0, le=1)
    """A predicted cell is an obstacle when its occupancy probability is at least this."""
    reliability_max: float = setting(0.45, ge=0, le=1)
    """Cap on the reliability of predicted cells (< 0.5: never a certain obstacle)."""
    seed: int = 0
    """Seed of the predictor's sampling (each flight restarts from it: flights are repeatable)."""


@dataclass
class CgPrediction:
    """The latest prediction, on the full map grid (for the planner, metrics and logs)."""

    index: int
    """0 for the first prediction of a flight, then 1, 2, ..."""
    t_s: float
    """Flight time it was made at."""
    prob: np.ndarray  # (H, W) float32
    """P(occupied): observed cells 0/1 (as then), predicted cells the predictor's probability,
    unknown cells outside the windows 0 (unknown = free)."""
    agreement: np.ndarray  # (H, W) float32
    """|2 mean(samples) - 1| on predicted cells, 0 elsewhere."""
    predicted: np.ndarray  # (H, W) bool
    """Cells inside a predicted window."""
    regions: list[Region]
    compute_s: float
    """Wall time the predictor took."""


class ContextGenerativeProvider:
    """``cg``: plans on the observed context completed by a map predictor near the drone
    (a :class:`~cgsim.planning.maps.PredictingProvider`)."""

    name = "cg"

    def __init__(self, config: CgProviderConfig | None = None):
        self.config = config or CgProviderConfig()
        self.predictor = _load_predictor(self.config.predictor, self.config.predictor_options)
        self.last_prediction: CgPrediction | None = None
        self.n_predictions = 0
        self.prediction_time_s = 0.0
        self._rng = np.random.default_rng(self.config.seed)
        self._area_at_prediction_m2 = -np.inf
        self._context: ContextMap | None = None

    def reset(self, world: World) -> None:
        self.last_prediction = None
        self.n_predictions = 0
        self.prediction_time_s = 0.0
        self._rng = np.random.default_rng(self.config.seed)
        self._area_at_prediction_m2 = -np.inf
        self._context = None

    # --- PlanningMapProvider ------------------------------------------------------------------
    def planning_map(self, observation: Observation, world: World) -> PlanningMap:
        ctx = observation.context
        self._context = ctx
        if self._due(observation):
            self._predict(observation, world)
        pred = self.last_prediction
        assert pred is not None
        known = ctx.known
        predicted = pred.predicted & ~known
        obstacle = predicted & (pred.prob >= self.config.confidence_threshold)
        occupancy = (ctx.occupied | obstacle).astype(np.float32)
        soft = np.minimum(pred.agreement, self.config.reliability_max)
        reliability = np.where(known, 1.0, np.where(predicted, soft, 0.0)).astype(np.float32)
        return PlanningMap(occupancy, reliability, ctx.resolution_m, ctx.origin_xy, self.name)

    # --- PredictingProvider (for metrics and logs) ---------------------------------------------
    def predicted_occupancy(self) -> np.ndarray | None:
        """(H, W) float32 P(occupied) of the latest prediction (``CgPrediction.prob``), or None
        before the first prediction of a flight."""
        return None if self.last_prediction is None else self.last_prediction.prob

    def belief_map(self) -> np.ndarray | None:
        """(H, W) bool: what the planner takes as blocked (observed obstacles of the current
        context + confident predictions in the windows; other unknown cells are free), or None
        before the first planning map of a flight."""
        if self._context is None or self.last_prediction is None:
            return None
        ctx, pred = self._context, self.last_prediction
        predicted = pred.predicted & ~ctx.known
        return ctx.occupied | (predicted & (pred.prob >= self.config.confidence_threshold))

    def mean_prediction_time_s(self) -> float:
        return self.prediction_time_s / self.n_predictions if self.n_predictions else 0.0

    # --- internals ------------------------------------------------------------------------------
    def _due(self, observation: Observation) -> bool:
        pred = self.last_prediction
        if pred is None:
            return True
        grown = observation.context.explored_area_m2 - self._area_at_prediction_m2
        elapsed = observation.t_s - pred.t_s
        return grown >= self.config.repredict_area_m2 or elapsed >= self.config.repredict_period_s

    def _predict(self, observation: Observation, world: World) -> None:
        ctx = observation.context
        drone_xy = np.asarray(observation.last_scan.origin_xy, float)
        regions = prediction_windows(ctx, drone_xy, np.asarray(world.goal_xy, float), self.config)
        prob = ctx.occupied.astype(np.float32)
        agree_sum = np.zeros(ctx.shape, np.float32)
        prob_sum = np.zeros(ctx.shape, np.float32)
        count = np.zeros(ctx.shape, np.float32)
        tick = time.perf_counter()
        for region in regions:
            p = self.predictor.predict(ctx, region, self.config.k, self._rng)
            prob_sum[region] += p.prob
            agree_sum[region] += np.abs(2.0 * p.samples.mean(axis=0) - 1.0)
            count[region] += 1.0
        compute_s = time.perf_counter() - tick
        predicted = count > 0
        prob[predicted] = prob_sum[predicted] / count[predicted]
        agreement = np.where(predicted, agree_sum / np.maximum(count, 1.0), 0.0)
        self.last_prediction = CgPrediction(
            index=self.n_predictions,
            t_s=observation.t_s,
            prob=prob,
            agreement=agreement.astype(np.float32),
            predicted=predicted,
            regions=regions,
            compute_s=compute_s,
        )
        self.n_predictions += 1
        self.prediction_time_s += compute_s
        self._area_at_prediction_m2 = ctx.explored_area_m2


def prediction_windows(
    context: ContextMap, drone_xy: np.ndarray, goal_xy: np.ndarray, cfg: CgProviderConfig
) -> list[Region]:
    """The (rows, cols) windows to predict: one of ``window_cells`` with the drone
    ``behind_fraction`` from its back edge along the goal direction, and (``n_windows = 2``) the
    next one a sliding-window stride (3/4 of a window) further on. Windows are kept inside the map
    (a map axis shorter than a window is covered whole)."""
    res = context.resolution_m
    h, w = context.shape
    side = cfg.window_cells
    to_goal = goal_xy - drone_xy
    dist = float(np.hypot(*to_goal))
    unit = to_goal / dist if dist > 1e-9 else np.zeros(2)
    offsets_cells = [side * (0.5 - cfg.behind_fraction)]
    if cfg.n_windows == 2:
        offsets_cells.append(offsets_cells[0] + 0.75 * side)
    drone_c = (drone_xy - np.asarray(context.origin_xy)) / res  # (x, y) in cells
    regions: list[Region] = []
    for off in offsets_cells:
        cx, cy = drone_c + unit * min(off, dist / res)
        rows = _axis_window(cy, h, side)
        cols = _axis_window(cx, w, side)
        if (rows, cols) not in regions:
            regions.append((rows, cols))
    return regions


def _axis_window(centre_cells: float, size: int, side: int) -> slice:
    if size <= side:
        return slice(0, size)
    start = int(np.clip(round(centre_cells - side / 2), 0, size - side))
    return slice(start, start + side)


def _load_predictor(name: str, options: dict[str, Any]) -> MapPredictor:
    key = (name, tuple(sorted((k, repr(v)) for k, v in options.items())))
    if key not in _PREDICTORS:
        try:
            _PREDICTORS[key] = make_predictor(name, **options)
        except TypeError as exc:
            raise ConfigError(
                f"planner provider_options (cg): predictor_options {options} do not fit "
                f"predictor {name!r} ({exc})"
            ) from exc
    return _PREDICTORS[key]


def make_cg_provider(**options: Any) -> ContextGenerativeProvider:
    """Factory named by ``planners/cg.toml`` (``provider = "cgsim.planning.cg_provider:..."``)."""
    cfg = from_table(CgProviderConfig, options, CgProviderConfig.where, CgProviderConfig.prefix)
    return ContextGenerativeProvider(cfg)
