"""``completion``: the true map's structures, each drawn whole once enough of it has been sensed.

A reference, never a result (it reads the true map, like ``truth``): it stands for a prior that
knows that two parallel arms usually close. At :meth:`CompletionPredictor.reset` it labels the
true map's obstacle structures (8-connected components of occupied cells); a prediction marks an
unobserved cell occupied, in every sample and with probability 1, when its structure has at least
``min_sensed_cells`` cells observed occupied in the context, and free otherwise. Drawing the whole
structure, it also knows how deep a dead end goes, which no predictor can: an upper bound on what
completing structures is worth.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from cgsim.errors import ConfigError
from cgsim.mapping.context import ContextMap
from cgsim.predict.base import Prediction, Region
from cgsim.predict.truth import certain_prediction, require_truth
from cgsim.world.grid import OccupancyMap

MIN_SENSED_CELLS = 5
"""Default evidence: observed occupied cells of a structure before it is drawn whole."""


class CompletionPredictor:
    """Completes every structure of the true map of which ``min_sensed_cells`` cells are sensed
    (a reference: it reads what the drone cannot know)."""

    name = "completion"

    def __init__(self, min_sensed_cells: int = MIN_SENSED_CELLS, truth: OccupancyMap | None = None):
        if isinstance(min_sensed_cells, bool) or int(min_sensed_cells) != min_sensed_cells:
            raise ConfigError(
                f"predictor 'completion': min_sensed_cells must be an integer, got "
                f"{min_sensed_cells!r}"
            )
        if min_sensed_cells < 1:
            raise ConfigError(
                f"predictor 'completion': min_sensed_cells must be >= 1, got {min_sensed_cells}"
            )
        self.min_sensed_cells = int(min_sensed_cells)
        self._labels: np.ndarray | None = None  # (H, W) int32: 0 free, 1.. a structure
        self._n_labels = 0
        if truth is not None:
            self.reset(truth)

    def reset(self, truth: OccupancyMap) -> None:
        labels, n = ndimage.label(
            np.asarray(truth.occupied, dtype=bool), structure=np.ones((3, 3), int)
        )
        self._labels, self._n_labels = labels, int(n)

    def completed(self, context: ContextMap) -> np.ndarray:
        """(H, W) bool: the cells of every structure with enough cells observed occupied."""
        labels = require_truth("completion", self._labels, context)
        sensed = np.bincount(labels[context.occupied], minlength=self._n_labels + 1)
        drawn = sensed >= self.min_sensed_cells
        drawn[0] = False  # free space is no structure
        return drawn[labels]

    def predict(
        self,
        context: ContextMap,
        region: Region | None = None,
        k: int = 4,
        rng: np.random.Generator | None = None,
    ) -> Prediction:
        return certain_prediction(context, region, k, self.completed(context))
