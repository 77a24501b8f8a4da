"""``twin``: the Bayes posterior over a family world and its open/closed twin (a reference).

The fairest upper bound for a prior of the dead-end family that decides from context alone.
Every world of the family (``cgsim/world/gen/dead_end_family.py``) has a twin that differs only
in the back of its structure: a closed structure's twin has no back wall, an open one's twin is
closed (its gap filled, or its missing back wall drawn). ``twin`` knows both maps exactly, every
arm, lip and clutter block included, and is unsure of one thing: which of the two it is in. At
each prediction it weighs them by the family's prior (``closed_fraction``) and by how well each
explains the context's observed cells where they differ (``cell_error``: the chance that one
observed cell reads wrong), and draws each sample's map from that posterior.

So its samples close the back wall at the rate P(closed | context). Where the context cannot tell
the twins apart (the back not yet in range), that rate is the prior on closed and open worlds
alike: no predictor that reads only the context can avoid closed structures more often than it
raises false alarms on open ones there. It reads the true map, like ``truth``: never a result.
"""

from __future__ import annotations

import math
import re

import numpy as np

from cgsim.errors import ConfigError
from cgsim.mapping.context import ContextMap
from cgsim.predict.base import Prediction, Region, check_k, finalize, resolve_region
from cgsim.predict.truth import require_truth
from cgsim.world.gen.dead_end_family import (
    KIND,
    DeadEndFamilyParams,
    DeadEndFamilyWorld,
    dead_end_family_layout,
    generate_dead_end_family,
)
from cgsim.world.gen.traps import Rect, rasterise
from cgsim.world.grid import OccupancyMap

CELL_ERROR = 0.05
"""Default chance that one observed cell of the back disagrees with the map that is there."""
_MAP_NAME = re.compile(rf"^{KIND}\(seed=(-?\d+)\)$")
"""How the world builder names a generated family map (``cgsim/world/generators.py``)."""


def twin_walls(facts: DeadEndFamilyWorld) -> list[Rect]:
    """The structure's walls with its back toggled: closed -> no back wall; open -> a whole one
    (structure frame, as ``facts.walls``)."""
    depth = facts.depth_m
    sides = [r for r in facts.walls if r[0] < depth - 1e-9]  # arms and lips start at the mouth
    if not facts.closed:
        v_lo = min([-facts.width_m / 2, *(r[1] for r in sides)])
        v_hi = max([facts.width_m / 2, *(r[3] for r in sides)])
        sides.append((depth, v_lo, depth + facts.wall_m, v_hi))
    return sides


class TwinPredictor:
    """The posterior over a family world and its twin (a reference: it reads the true map)."""

    name = "twin"

    def __init__(
        self,
        closed_fraction: float | None = None,
        cell_error: float = CELL_ERROR,
        truth: OccupancyMap | None = None,
    ):
        default = DeadEndFamilyParams().closed_fraction
        prior = default if closed_fraction is None else closed_fraction
        for field_name, value, upper in (
            ("closed_fraction", prior, 1.0),
            ("cell_error", cell_error, 0.5),
        ):
            number = isinstance(value, int | float) and not isinstance(value, bool)
            if not number or not 0.0 < value < upper:
                raise ConfigError(
                    f"predictor 'twin': {field_name} must lie in (0, {upper:g}), got {value!r}"
                )
        self.closed_fraction = float(prior)
        self.cell_error = float(cell_error)
        self._maps: np.ndarray | None = None  # (2, H, W) bool: the true map, its twin
        self._differ = np.zeros(0, np.intp)  # flat indices of the cells where they differ
        self._prior_true = 0.5
        self.facts: DeadEndFamilyWorld | None = None
        if truth is not None:
            self.reset(truth)

    def reset(self, truth: OccupancyMap) -> None:
        """Take ``truth``, a map of the dead-end family (default parameters), and build its twin."""
        found = _MAP_NAME.match(truth.name)
        if found is None:
            raise ConfigError(
                f"predictor 'twin': map {truth.name!r} is not a world of the {KIND!r} family "
                "(the twin reference knows only that family's worlds)"
            )
        params = DeadEndFamilyParams(resolution_m=truth.resolution_m)
        seed = int(found.group(1))
        if not np.array_equal(generate_dead_end_family(seed, params), truth.occupied):
            raise ConfigError(
                f"predictor 'twin': map {truth.name!r} is not the family's world {seed} at the "
                "default parameters (the twin reference rebuilds it from those)"
            )
        facts = dead_end_family_layout(seed, params)
        shape = truth.occupied.shape
        mouth = np.asarray(facts.mouth_xy)
        own = rasterise(list(facts.walls), mouth, facts.angle_rad, shape, truth.resolution_m)
        toggled = rasterise(twin_walls(facts), mouth, facts.angle_rad, shape, truth.resolution_m)
        twin = (truth.occupied & ~own) | toggled
        self._maps = np.stack([truth.occupied, twin])
        self._differ = np.flatnonzero(truth.occupied != twin)
        self._prior_true = self.closed_fraction if facts.closed else 1.0 - self.closed_fraction
        self.facts = facts

    def posterior_true(self, context: ContextMap) -> float:
        """P(the true map | the context's observed cells where the twins differ)."""
        true_map = require_truth("twin", None if self._maps is None else self._maps[0], context)
        seen = self._differ[context.known.ravel()[self._differ]]  # observed where they differ
        wrong_true = int(np.count_nonzero(context.occupied.ravel()[seen] != true_map.ravel()[seen]))
        wrong_twin = len(seen) - wrong_true
        log_odds = math.log(self._prior_true / (1.0 - self._prior_true))
        log_odds += (wrong_twin - wrong_true) * math.log((1.0 - self.cell_error) / self.cell_error)
        return 1.0 / (1.0 + math.exp(-max(-700.0, min(700.0, log_odds))))

    def predict(
        self,
        context: ContextMap,
        region: Region | None = None,
        k: int = 4,
        rng: np.random.Generator | None = None,
    ) -> Prediction:
        p_true = self.posterior_true(context)
        assert self._maps is not None  # posterior_true checked it
        region = resolve_region(context.shape, region)
        true_map, twin = self._maps[0][region], self._maps[1][region]
        rng = rng if rng is not None else np.random.default_rng(0)
        which = rng.random(check_k(k)) < p_true
        samples = np.where(which[:, None, None], true_map[None], twin[None])
        prob = p_true * true_map + (1.0 - p_true) * twin
        return finalize(context, region, prob.astype(np.float32), samples)
