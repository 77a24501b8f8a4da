"""Route consensus: the planning map's predicted walls, chosen by what the samples say of routes.

A per-cell belief averaged over K samples cannot say "closed at an unknown depth": four samples
that close a U at four depths give each back-wall cell a quarter of the vote. Each sample can say
it. So the decision is taken on routes, sample by sample (``CgProviderConfig.belief =
"consensus"``):

- the latest predictions are kept as K whole-map **sample layers** (window k's sample i folded into
  layer i; a cell keeps its last predicted value until it is observed);
- **candidate routes**: the shortest grid path from the drone to the goal on the context's
  obstacles plus sample i's walls (unknown cells free otherwise), for each i, and on the context
  alone (``cn``'s way), with the inflation and walled map edge of the planner's grid check;
- a candidate is **kept open** by a sample when it crosses none of that sample's inflated walls;
  the chosen route is the shortest that at least ``open_fraction`` of the samples keep open (none:
  the one most keep open, ties the shorter). A quorum, not the plain "most": a way through that 3
  of 4 samples leave open beats a detour all 4 leave open;
- the **planning map's predicted walls** are the union of the walls of the samples that keep the
  chosen route open: each misses the route's inflated corridor, so their union does too (the
  chosen way is never blocked), and a U that every such sample closes, at whatever depth, stays
  closed;
- their **agreement**, which the provider scales by ``reliability_max`` into the reliability the
  look rule reads: for a connected wall that blocks another candidate route, the fraction of
  samples in which that route is blocked (route-level odds: four back walls at four depths all
  say "closed"); for any other wall cell, the fraction of samples with a wall there.

Pure numpy on the grid search of :mod:`cgsim.grid.search`; it implements the provider's
``Belief`` protocol (:mod:`cgsim.planning.cg_belief`) plus :meth:`ConsensusBelief.decide`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from cgsim.grid.fields import edge_distance_m
from cgsim.grid.search import cell_path
from cgsim.planning.field_cache import valid_cells
from cgsim.predict.base import Prediction
from cgsim.types import GridFrame

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class Candidate:
    """One candidate route and what the samples say about it."""

    source: int
    """The sample whose walls it was planned on; -1 for the context alone."""
    cells: np.ndarray  # (N, 2) [iy, ix]
    """The grid path, start and goal cells included."""
    length_cells: float
    """Its 8-connected length in cells."""
    open_in: np.ndarray  # (K,) bool
    """Which samples keep it open (it crosses none of their inflated walls)."""

    @property
    def open_fraction(self) -> float:
        return float(self.open_in.mean())


@dataclass(frozen=True)
class Decision:
    """What one consensus decision chose, on the map grid."""

    candidates: list[Candidate]
    chosen: Candidate | None
    """None when no candidate route reaches the goal (the map then holds no predicted wall)."""
    walls: np.ndarray  # (H, W) bool
    """The planning map's predicted walls (unobserved cells only)."""
    agreement: np.ndarray  # (H, W) float32 in [0, 1]
    """The walls' agreement (route-level where a wall blocks another candidate), 0 elsewhere."""


def decide(
    sample_walls: np.ndarray,
    context_occupied: np.ndarray,
    frame: GridFrame,
    inflation_m: float,
    start_xy: np.ndarray,
    goal_xy: np.ndarray,
    open_fraction: float,
) -> Decision:
    """The consensus of ``sample_walls`` (K, H, W) bool, each sample's predicted walls on
    unobserved cells, over the routes from ``start_xy`` to ``goal_xy`` (metres) on
    ``context_occupied`` (H, W) bool plus those walls, obstacles inflated by ``inflation_m``."""
    k = sample_walls.shape[0]
    carve = (np.asarray(start_xy, float), np.asarray(goal_xy, float))
    start, goal = _cell(frame, carve[0]), _cell(frame, carve[1])
    valid = np.stack(
        [_valid(context_occupied | sample_walls[i], frame, inflation_m, carve) for i in range(k)]
    )
    candidates: list[Candidate] = []
    if start is not None and goal is not None:
        context_free = _valid(context_occupied, frame, inflation_m, carve)
        for source, free in [(-1, context_free), *enumerate(valid)]:
            context = candidates[0] if candidates and candidates[0].source == -1 else None
            if source >= 0 and context is not None and context.open_in[source]:
                # the context's route is open in this sample, so it is this sample's shortest
                # too (the sample only adds walls): nothing new to search
                continue
            cells = cell_path(free, start, goal)
            if cells is None:
                continue
            open_in = np.asarray(valid[:, cells[:, 0], cells[:, 1]].all(axis=1))
            candidates.append(Candidate(source, cells, _length_cells(cells), open_in))
    chosen = _choose(candidates, open_fraction)
    walls = np.zeros(context_occupied.shape, bool)
    agreement = np.zeros(context_occupied.shape, np.float32)
    if chosen is not None and chosen.open_in.any():
        walls = sample_walls[chosen.open_in].any(axis=0)
        agreement = _agreement(walls, sample_walls, candidates, chosen, frame, inflation_m)
    return Decision(candidates, chosen, walls, agreement)


def _choose(candidates: list[Candidate], open_fraction: float) -> Candidate | None:
    """The shortest candidate kept open by at least ``open_fraction`` of the samples; else the
    one most keep open, ties the shorter (the first found on equal length: deterministic)."""
    if not candidates:
        return None
    quorum = [c for c in candidates if c.open_fraction >= open_fraction - 1e-9]
    if quorum:
        return min(quorum, key=lambda c: c.length_cells)
    return min(candidates, key=lambda c: (-int(c.open_in.sum()), c.length_cells))


def _agreement(
    walls: np.ndarray,
    sample_walls: np.ndarray,
    candidates: list[Candidate],
    chosen: Candidate,
    frame: GridFrame,
    inflation_m: float,
) -> np.ndarray:
    """Per-cell agreement of ``walls``: the fraction of samples with a wall there, raised, on
    each connected wall that meets another candidate's inflated corridor, to the fraction of
    samples that block that candidate."""
    agree = np.where(walls, sample_walls.mean(axis=0, dtype=np.float32), 0.0).astype(np.float32)
    labels, n = ndimage.label(walls, structure=_EIGHT)
    if n == 0:
        return agree
    radius = inflation_m / frame.resolution_m + 1.0  # the corridor the check inflates, + 1 cell
    level = np.zeros(n + 1, np.float32)
    for c in candidates:
        blocked = 1.0 - c.open_fraction
        if c is chosen or blocked <= 0.0:
            continue
        met = np.unique(labels[_corridor(c.cells, walls.shape, radius)])
        level[met] = np.maximum(level[met], blocked)
    level[0] = 0.0
    return np.maximum(agree, level[labels]).astype(np.float32)


def _corridor(cells: np.ndarray, shape: tuple[int, int], radius_cells: float) -> np.ndarray:
    """(H, W) bool: cells within ``radius_cells`` of a path's cells (on the path's bounding box)."""
    r = int(math.ceil(radius_cells))
    y0, x0 = np.maximum(cells.min(axis=0) - r, 0)
    y1, x1 = np.minimum(cells.max(axis=0) + r + 1, shape)
    on = np.zeros((y1 - y0, x1 - x0), bool)
    on[cells[:, 0] - y0, cells[:, 1] - x0] = True
    near = ndimage.distance_transform_edt(~on) <= radius_cells
    out = np.zeros(shape, bool)
    out[y0:y1, x0:x1] = near
    return out


def _valid(
    occupied: np.ndarray, frame: GridFrame, inflation_m: float, carve: tuple[np.ndarray, ...]
) -> np.ndarray:
    """The cells a drone centre may occupy, as the planner's grid check has them (obstacles and
    the map edge inflated, start and goal carved)."""
    padded = np.pad(occupied, 1, constant_values=True)  # the map edge is a wall
    edge = edge_distance_m(ndimage.distance_transform_edt(~padded), frame.resolution_m)
    return valid_cells(occupied, edge, frame, inflation_m, carve)


def _cell(frame: GridFrame, xy: np.ndarray) -> tuple[int, int] | None:
    ix, iy, inside = frame.cells(xy)
    return (int(iy), int(ix)) if inside else None


def _length_cells(cells: np.ndarray) -> float:
    steps = np.abs(np.diff(cells, axis=0))
    diagonal = steps.min(axis=1) > 0
    return float(np.where(diagonal, math.sqrt(2.0), 1.0).sum())


class ConsensusBelief:
    """K whole-map sample layers and the latest consensus decision over them (the provider's
    ``Belief``; :meth:`decide` sets what ``obstacles`` and ``agreement`` return)."""

    def __init__(self, shape: tuple[int, int], k: int, open_fraction: float, move_m: float):
        self.predicted = np.zeros(shape, bool)
        self.layers = np.zeros((k, *shape), bool)
        """(K, H, W) sample i's walls on the cells some window predicted."""
        self.open_fraction = float(open_fraction)
        self.move_m = float(move_m)
        self.version = 0
        self.decision: Decision | None = None
        self.n_decisions = 0
        self.decision_time_s = 0.0
        """Wall time of every decision of the flight, together."""
        self._walls = np.zeros(shape, bool)
        self._agreement = np.zeros(shape, np.float32)
        self._decided_at: tuple[int, np.ndarray] | None = None
        """(layers version, drone xy) of the latest decision."""
        self._corridor: np.ndarray | None = None
        """(H, W) bool: the chosen route's inflated corridor, less the obstacles observed when it
        was chosen (None: no route chosen)."""
        self._layers_version = 0

    def update(self, prediction: Prediction, known: np.ndarray) -> None:
        region = prediction.region
        unknown = ~known[region]
        samples = prediction.samples
        if samples.shape[0] != self.layers.shape[0]:
            raise ValueError(
                f"consensus: a prediction with {samples.shape[0]} samples for "
                f"{self.layers.shape[0]} layers"
            )
        layers = self.layers[(slice(None), *region)]
        layers[:] = np.where(unknown[None], samples, layers)
        self.predicted[region] |= unknown
        self._layers_version += 1
        self.version += 1

    def observe(self, known: np.ndarray, occupied: np.ndarray) -> None:
        pass  # observed cells come from the context; the layers keep their last prediction

    def due(self, drone_xy: np.ndarray, context_occupied: np.ndarray | None = None) -> bool:
        """Whether a new decision is due: a prediction since the last one, the drone has moved
        ``move_m`` from where it was taken, or an obstacle observed since (``context_occupied``)
        lies in the chosen route's corridor."""
        at = self._decided_at
        if at is None or at[0] != self._layers_version:
            return True
        if float(np.hypot(*(np.asarray(drone_xy, float) - at[1]))) >= self.move_m:
            return True
        corridor = self._corridor
        return (
            context_occupied is not None
            and corridor is not None
            and bool((context_occupied & corridor).any())
        )

    def decide(
        self,
        context_occupied: np.ndarray,
        usable: np.ndarray | bool,
        frame: GridFrame,
        inflation_m: float,
        drone_xy: np.ndarray,
        goal_xy: np.ndarray,
    ) -> Decision:
        """A new decision from the drone's position; ``usable`` (H, W) bool (or True): the
        unobserved cells whose predictions count (predicted, not observed, within the reach)."""
        tick = time.perf_counter()
        walls = self.layers & (self.predicted & usable)[None]
        d = decide(
            walls, context_occupied, frame, inflation_m, drone_xy, goal_xy, self.open_fraction
        )
        self.decision = d
        self.n_decisions += 1
        self.decision_time_s += time.perf_counter() - tick
        self._walls, self._agreement = d.walls, d.agreement
        self._corridor = None
        if d.chosen is not None:
            # the route's cells were valid when chosen: no obstacle within the inflation
            radius = inflation_m / frame.resolution_m
            corridor = _corridor(d.chosen.cells, context_occupied.shape, radius)
            self._corridor = corridor & ~context_occupied  # a carved start may lie near a wall
        self._decided_at = (self._layers_version, np.asarray(drone_xy, float).copy())
        self.version += 1
        return d

    def occupancy(self) -> np.ndarray:
        """The samples' mean wall vote on predicted cells (for logs and M_Acc)."""
        vote = self.layers.mean(axis=0, dtype=np.float32)
        return np.where(self.predicted, vote, 0.0).astype(np.float32)

    def obstacles(self) -> np.ndarray:
        return self.predicted & self._walls

    def agreement(self) -> np.ndarray:
        return self._agreement
