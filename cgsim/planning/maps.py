"""The planning map a default policy plans on, and the provider interface that builds it.

A provider turns what has been observed (an :class:`~cgsim.mapping.observation.Observation`) into
a :class:`PlanningMap` on the world's frame: an occupancy probability per cell plus a reliability
in [0, 1] per cell (1 = observed or otherwise certain). RRT* plans on the thresholded occupancy;
the reward treats obstacles by their reliability (certain ones collide, unreliable ones only earn
the minimal reward and stay passable). A provider that predicts unknown cells is a
:class:`PredictingProvider`: it also says what it predicted and what it takes as blocked.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from cgsim.errors import ConfigError
from cgsim.mapping.observation import Observation
from cgsim.types import GridFrame
from cgsim.world.spec import World


@dataclass
class PlanningMap:
    """What one default policy believes about the world, cell by cell."""

    occupancy: np.ndarray  # (H, W) float32 in [0, 1], [iy, ix]; bool accepted
    """Probability that each cell is blocked."""
    reliability: np.ndarray  # (H, W) float32 in [0, 1]
    """How certain the occupancy of each cell is (1 = observed / certain)."""
    resolution_m: float
    origin_xy: tuple[float, float]
    source: str = ""
    """The provider that built it (for logs and messages)."""

    _occupied_given: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)
    _reliable_given: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)
    _occupied_at: dict[float, np.ndarray] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        occ, rel = np.asarray(self.occupancy), np.asarray(self.reliability)
        if occ.ndim != 2 or rel.shape != occ.shape:
            raise ConfigError(
                f"planning map {self.source!r}: occupancy {occ.shape} and reliability {rel.shape} "
                "must be equal 2D shapes"
            )
        # bool layers (the context-neutral and oracle maps) are 0 / 1 already: kept as given for
        # the thresholds below, converted without a clip (on large maps every whole-grid pass
        # of a replan counts)
        self._occupied_given = occ if occ.dtype == bool else None
        self._reliable_given = rel if rel.dtype == bool else None
        self.occupancy = _unit_interval(occ)
        self.reliability = _unit_interval(rel)
        self._occupied_at = {}

    @property
    def shape(self) -> tuple[int, int]:
        return self.occupancy.shape

    @property
    def frame(self) -> GridFrame:
        return GridFrame(self.shape, self.resolution_m, self.origin_xy)

    def occupied(self, threshold: float = 0.5) -> np.ndarray:
        """(H, W) bool obstacles for path planning: read-only, made once per threshold (the
        field cache and the path search both ask at every replan)."""
        cached = self._occupied_at.get(threshold)
        if cached is None:
            if self._occupied_given is not None and 0.0 < threshold <= 1.0:
                cached = self._occupied_given.view()  # a 0 / 1 layer at any such threshold
            else:
                cached = self.occupancy >= threshold
            cached.flags.writeable = False
            self._occupied_at[threshold] = cached
        return cached

    def certain(self, occupied: np.ndarray) -> np.ndarray:
        """The certain ones of the obstacles ``occupied`` (reliability >= 0.5: observed, or a
        reference's truth); predicted obstacles, always below 0.5, are left out."""
        if self._reliable_given is not None:
            return occupied & self._reliable_given
        return occupied & (self.reliability >= 0.5)


def _unit_interval(layer: np.ndarray) -> np.ndarray:
    """A planning layer as float32 in [0, 1] (a new array: the caller's stays as it is)."""
    if layer.dtype == bool:
        return layer.astype(np.float32)
    return np.clip(np.asarray(layer, dtype=np.float32), 0.0, 1.0)


@runtime_checkable
class PlanningMapProvider(Protocol):
    """Builds the planning map of one default policy."""

    name: str

    def reset(self, world: World) -> None:
        """Start a new flight in ``world`` (only an oracle may read ``world.map``)."""

    def planning_map(self, observation: Observation, world: World) -> PlanningMap:
        """The planning map for the current context, on ``world``'s frame."""
        ...


@runtime_checkable
class PredictingProvider(PlanningMapProvider, Protocol):
    """A provider that completes unknown cells by map prediction (``cg``).

    The guidance reports what it predicted (to log) and what it believes (for M_Acc) after each
    replan; providers that predict nothing (``ci``, ``cn``, ``oracle``) need neither.
    """

    def predicted_occupancy(self) -> np.ndarray | None:
        """(H, W) float32 P(occupied) of the latest prediction (a new array per prediction), or
        None before the first prediction of a flight."""
        ...

    def belief_map(self) -> np.ndarray | None:
        """(H, W) bool: the cells the planning map takes as blocked, or None before the first
        planning map of a flight."""
        ...
