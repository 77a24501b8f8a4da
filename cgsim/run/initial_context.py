"""Initial context: reveal part of the true map before take-off, as known landmarks would."""

from __future__ import annotations

import numpy as np

from cgsim.mapping.context import ContextMap
from cgsim.mapping.patches import patch_mask
from cgsim.world.grid import OccupancyMap


def reveal_initial_context(
    context: ContextMap,
    truth: OccupancyMap,
    fraction: float,
    rng: np.random.Generator,
    patch_m: float = 3.0,
) -> None:
    """Reveal about ``fraction`` of the map's cells as random square patches of ``patch_m``.

    Patches (rather than scattered cells) mimic known landmarks and regions of prior knowledge.
    """
    patch = max(1, int(round(patch_m / truth.resolution_m)))
    context.reveal(truth.occupied, patch_mask(truth.shape, fraction, patch, rng))
