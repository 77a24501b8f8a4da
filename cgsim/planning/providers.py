"""Planning-map providers by name: context-ignorant, context-neutral and oracle.

A preset names its provider; :func:`make_provider` finds it in the registry, or imports a
``"package.module:factory"`` path, so a new default policy (e.g. the context-generative ``cg``
provider in ``cgsim.predict``) plugs in without touching the planner: call
:func:`register_provider` or name its factory in the preset.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

import numpy as np

from cgsim.errors import ConfigError
from cgsim.mapping.context import ContextMap
from cgsim.mapping.observation import Observation
from cgsim.planning.maps import PlanningMap, PlanningMapProvider
from cgsim.world.spec import World

ProviderFactory = Callable[..., PlanningMapProvider]
_REGISTRY: dict[str, ProviderFactory] = {}


def register_provider(name: str, factory: ProviderFactory) -> None:
    """Make ``factory(**options)`` available to presets as ``provider = name``."""
    _REGISTRY[name] = factory


def provider_names() -> list[str]:
    return sorted(_REGISTRY)


def make_provider(
    name: str, options: dict[str, Any] | None = None, where: str = ""
) -> PlanningMapProvider:
    """Build the provider ``name`` (a registered name or ``"module:attr"``) with ``options``."""
    where = where or "planner config"
    options = options or {}
    if name in _REGISTRY:
        factory = _REGISTRY[name]
    elif ":" in name:
        module_name, _, attr = name.partition(":")
        try:
            factory = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError) as exc:
            raise ConfigError(f"{where}: provider {name!r} cannot be imported ({exc})") from exc
    else:
        raise ConfigError(
            f"{where}: unknown provider {name!r}; known: {provider_names()} (or 'module:factory')"
        )
    try:
        return factory(**options)
    except ConfigError as exc:
        # the factory names the field and value; add the planner file they came from
        raise ConfigError(f"{where}: {exc}") from exc
    except TypeError as exc:
        raise ConfigError(
            f"{where}: provider_options {options} do not fit provider {name!r} ({exc})"
        ) from exc


def _frame(world: World) -> tuple[tuple[int, int], float, tuple[float, float]]:
    m = world.map
    return m.shape, m.resolution_m, m.origin_xy


class ContextIgnorantProvider:
    """``ci``: plans on the latest scan alone; everything it did not just see is free."""

    name = "ci"

    def reset(self, world: World) -> None:
        pass

    def planning_map(self, observation: Observation, world: World) -> PlanningMap:
        shape, res, origin = _frame(world)
        scan = ContextMap(shape, res, origin)
        beams = observation.last_scan
        if len(beams.hit):
            scan.integrate_beams(beams.origin_xy, beams.end_xy, beams.hit)
        return PlanningMap(scan.as_occupancy(unknown_as=False), scan.known, res, origin, self.name)


class ContextNeutralProvider:
    """``cn``: plans on the accumulated context; unknown cells are free."""

    name = "cn"

    def reset(self, world: World) -> None:
        pass

    def planning_map(self, observation: Observation, world: World) -> PlanningMap:
        ctx = observation.context
        # copies: the episode keeps mutating its context map in place
        return PlanningMap(
            ctx.as_occupancy(unknown_as=False),
            ctx.known.copy(),
            ctx.resolution_m,
            ctx.origin_xy,
            self.name,
        )


class OracleProvider:
    """``oracle``: plans on the true world map (an upper bound, not a fair competitor)."""

    name = "oracle"

    def __init__(self) -> None:
        self._map: PlanningMap | None = None

    def reset(self, world: World) -> None:
        m = world.map
        self._map = PlanningMap(
            m.occupied, np.ones(m.shape, np.float32), m.resolution_m, m.origin_xy, self.name
        )

    def planning_map(self, observation: Observation, world: World) -> PlanningMap:
        if self._map is None or self._map.shape != world.map.shape:
            self.reset(world)
        assert self._map is not None
        return self._map


register_provider("ci", ContextIgnorantProvider)
register_provider("cn", ContextNeutralProvider)
register_provider("oracle", OracleProvider)
