"""The map-predictor interface: what the planner asks for and what it gets back.

A predictor reads the context map (unknown / free / occupied cells) and returns, for a region of
it, an occupancy probability per cell and ``K`` complete boolean maps. Observed cells are copied
from the context into every sample and into ``prob`` (0 or 1), so a prediction never contradicts
what the drone has seen.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from cgsim.errors import ConfigError
from cgsim.mapping.context import ContextMap
from cgsim.world.grid import OccupancyMap

Region = tuple[slice, slice]  # (rows iy, columns ix) of the context grid


@dataclass
class Prediction:
    """A predicted completion of (a region of) the context map."""

    prob: np.ndarray  # (H, W) float32 in [0, 1], [iy, ix]
    """Probability that each cell is occupied (observed cells are exactly 0 or 1)."""
    samples: np.ndarray  # (K, H, W) bool
    """K complete maps drawn from the predictor (observed cells equal the context)."""
    region: Region
    """Which rows and columns of the context these arrays cover."""

    @property
    def k(self) -> int:
        return int(self.samples.shape[0])


@runtime_checkable
class MapPredictor(Protocol):
    """Anything that completes a context map."""

    name: str

    def predict(
        self,
        context: ContextMap,
        region: Region | None = None,
        k: int = 4,
        rng: np.random.Generator | None = None,
    ) -> Prediction:
        """Predict the cells of ``region`` (default: the whole map) with ``k`` samples."""
        ...


@runtime_checkable
class ReferencePredictor(MapPredictor, Protocol):
    """A predictor that reads the true map (``truth``): a ceiling reference, never a result.

    Whoever runs it hands it the world's map before each flight; the ``cg`` provider does so in
    its ``reset``, which receives the world.
    """

    def reset(self, truth: OccupancyMap) -> None:
        """Predict from ``truth`` from now on (the map of the flight about to start)."""


def resolve_region(shape: tuple[int, int], region: Region | None) -> Region:
    """Normalise ``region`` to concrete, non-empty slices with step 1 inside ``shape``."""
    if region is None:
        return slice(0, shape[0]), slice(0, shape[1])
    if len(region) != 2 or not all(isinstance(s, slice) for s in region):
        raise ConfigError(f"region must be a (rows, cols) pair of slices, got {region!r}")
    out = []
    for axis, (s, n) in enumerate(zip(region, shape, strict=True)):
        start, stop, step = s.indices(n)
        if step != 1 or stop <= start:
            raise ConfigError(
                f"region axis {axis}: need a non-empty step-1 slice inside {n}, got {s}"
            )
        out.append(slice(start, stop))
    return out[0], out[1]


def check_k(k: int) -> int:
    if int(k) < 1:
        raise ConfigError(f"k (number of samples) must be >= 1, got {k}")
    return int(k)


def finalize(
    context: ContextMap, region: Region, prob: np.ndarray, samples: np.ndarray
) -> Prediction:
    """Clip ``prob`` to [0, 1] and copy the observed cells of ``region`` into both arrays."""
    known = context.known[region]
    occ = context.occupied[region]
    prob = np.clip(np.asarray(prob, dtype=np.float32), 0.0, 1.0)
    prob = np.where(known, occ.astype(np.float32), prob)
    samples = np.where(known[None], occ[None], np.asarray(samples, dtype=bool))
    return Prediction(prob=prob.astype(np.float32), samples=samples, region=region)
