"""Square patches of prior knowledge: which cells an initial context reveals.

The flights' initial context (``cgsim.run.initial_context``) and the predictor's training
contexts (``train.reveal_prob``) draw them the same way, so the model is trained on the
contexts those flights give it.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from cgsim.mapping.context import FREE, OCCUPIED


def patch_mask(
    shape: tuple[int, int], fraction: float, patch_cells: int, rng: np.random.Generator
) -> np.ndarray:
    """(H, W) bool: random square patches of ``patch_cells`` covering about ``fraction`` of the
    cells (at least that share; none for 0)."""
    if not 0.0 <= fraction <= 1.0:
        raise ValueError(f"initial context fraction must be in [0, 1], got {fraction}")
    h, w = shape
    mask = np.zeros((h, w), dtype=bool)
    if fraction == 0.0:
        return mask
    patch = max(1, int(patch_cells))
    target = fraction * h * w
    seeds = np.zeros((h, w), dtype=bool)
    while mask.sum() < target:
        n_new = max(1, int((target - mask.sum()) / patch**2))
        seeds[rng.integers(0, h, n_new), rng.integers(0, w, n_new)] = True
        mask = ndimage.binary_dilation(seeds, structure=np.ones((patch, patch), bool))
    return mask


def reveal_square_patches(
    state: np.ndarray,
    truth: np.ndarray,
    fraction: float,
    patch_cells: int,
    rng: np.random.Generator,
) -> None:
    """Write the true value (free / occupied) of about ``fraction`` of the cells of a context
    ``state`` (H, W) int8, in random square patches (:func:`patch_mask`), in place."""
    mask = patch_mask(state.shape, fraction, patch_cells, rng)
    state[mask] = np.where(truth[mask], OCCUPIED, FREE)
