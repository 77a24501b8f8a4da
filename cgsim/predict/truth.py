"""``truth``: the true map inside the requested region, a ceiling reference (never a result).

It answers what a perfect predictor would, in the same windows the planner asks a learned one
about, so a flight with it bounds what better prediction could gain. It needs the true map, which
a flight hands it through :meth:`TruthPredictor.reset` (a :class:`ReferencePredictor`). All K
samples are the true map, so they agree everywhere.
"""

from __future__ import annotations

import numpy as np

from cgsim.errors import ConfigError
from cgsim.mapping.context import ContextMap
from cgsim.predict.base import Prediction, Region, check_k, finalize, resolve_region
from cgsim.world.grid import OccupancyMap


class TruthPredictor:
    """Predicts the true map (a reference: it reads what the drone cannot know)."""

    name = "truth"

    def __init__(self, truth: OccupancyMap | None = None):
        self._truth: np.ndarray | None = None
        if truth is not None:
            self.reset(truth)

    def reset(self, truth: OccupancyMap) -> None:
        self._truth = np.asarray(truth.occupied, dtype=bool).copy()

    def predict(
        self,
        context: ContextMap,
        region: Region | None = None,
        k: int = 4,
        rng: np.random.Generator | None = None,
    ) -> Prediction:
        truth = require_truth("truth", self._truth, context)
        return certain_prediction(context, region, k, truth)


def require_truth(name: str, truth: np.ndarray | None, context: ContextMap) -> np.ndarray:
    """The reference's true-map layer, checked against ``context``'s grid (one-line errors)."""
    if truth is None:
        raise ConfigError(
            f"predictor {name!r} has no true map: it is a reference that a flight hands the "
            "world's map (the cg planner does so at reset)"
        )
    if truth.shape != context.shape:
        raise ConfigError(
            f"predictor {name!r}: the true map is {truth.shape} cells, the context "
            f"{context.shape}: they must be the same grid"
        )
    return truth


def certain_prediction(
    context: ContextMap, region: Region | None, k: int, occupied: np.ndarray
) -> Prediction:
    """A prediction certain of ``occupied`` (H, W) bool: probability 0/1, all K samples alike."""
    region = resolve_region(context.shape, region)
    cells = occupied[region]
    return finalize(
        context, region, cells.astype(np.float32), np.repeat(cells[None], check_k(k), 0)
    )
