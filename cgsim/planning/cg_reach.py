"""The reach cap of the ``cg`` provider: predicted walls count only near the sensed area.

How far is a property of the predictor (:func:`model_reach_m`): a learned model states its own
(``reach_m``, from its checkpoint's card), a reference that reads the true map counts everywhere.
A preset may override it (``CgProviderConfig.predicted_reach_m``).
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np
from scipy import ndimage

from cgsim.grid.incremental_edt import distance_with_added_in_window
from cgsim.mapping.context import ContextMap
from cgsim.predict.base import MapPredictor, ReferencePredictor


@runtime_checkable
class StatesReach(Protocol):
    """A predictor that says how far past the sensed area its walls count (a learned model:
    ``reach_m`` from its card)."""

    reach_m: float


def model_reach_m(predictor: MapPredictor) -> float:
    """How far past the sensed area ``predictor``'s walls count when the preset leaves it to the
    model: a reference's everywhere (0), a learned model's its own (:class:`StatesReach`), a
    baseline's everywhere (0, as before the reach became the model's)."""
    if isinstance(predictor, ReferencePredictor) or not isinstance(predictor, StatesReach):
        return 0.0
    return float(predictor.reach_m)


class ReachField:
    """The cells within ``reach_m`` of an observed cell, kept as the context grows.

    The test is ``distance * resolution <= reach_m`` on the distance transform of the unobserved
    cells (:meth:`ContextMap.distance_to_observed_m`). Observed cells only ever grow, so the
    transform is updated in a window round the newly observed ones
    (:mod:`cgsim.grid.incremental_edt`), and it is held capped a little above the reach (every
    cell beyond the cap fails the test either way): the same cells pass as with a whole transform
    of the context, at a fraction of its cost on a large map."""

    def __init__(self, reach_m: float):
        self.reach_m = float(reach_m)
        self._cells: np.ndarray | None = None
        self._known: np.ndarray | None = None

    def mask(self, ctx: ContextMap) -> np.ndarray | bool:
        """(H, W) bool, or True everywhere when ``reach_m`` is 0."""
        if self.reach_m <= 0:
            return True
        known = ctx.known
        cap = math.ceil(self.reach_m / ctx.resolution_m) + 2  # cap * resolution > reach_m
        cells = None
        previous, held = self._known, self._cells
        if previous is not None and held is not None and previous.shape == known.shape:
            if not (previous & ~known).any():  # observed cells only grew: a windowed update
                updated = distance_with_added_in_window(held, known & ~previous, in_place=True)
                cells = None if updated is None else updated[0]
        if cells is None:  # the first mask of a flight, or a window as large as the map
            cells = np.minimum(ndimage.distance_transform_edt(~known), cap)
        self._cells, self._known = cells, known.copy()
        return cells * ctx.resolution_m <= self.reach_m
