"""Planning-map providers by name: context-ignorant (``ci``), context-neutral (``cn``), oracle.

A planner preset names its provider (``provider = "cn"``); :func:`make_provider` looks the name up
in :data:`PROVIDERS` and builds it with the preset's ``provider_options``. The context-generative
``cg`` provider lives in :mod:`cgsim.planning.cg_provider` and registers itself there (it loads
the map predictors, so it is imported only when a preset names it). A new default policy plugs in
without touching the planner: register its factory, or name it ``"package.module:factory"``.

A provider that reads its options into a config dataclass names that class with its factory
(:data:`OPTION_TABLES`): :func:`resolved_provider_options` fills in the defaults, so a planner's
config (logged with every flight, hashed by ``cgsim check``) holds every option the provider
flies with, not only those its preset states.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from cgsim.errors import ConfigError
from cgsim.mapping.context import ContextMap
from cgsim.mapping.observation import Observation
from cgsim.planning.maps import PlanningMap, PlanningMapProvider
from cgsim.registry import Registry, import_attribute
from cgsim.tables import from_table, to_table
from cgsim.world.spec import World

ProviderFactory = Callable[..., PlanningMapProvider]
PROVIDERS: Registry[ProviderFactory] = Registry(
    "provider", plugins=("cgsim.planning.cg_provider",), import_paths=True
)
"""Planning-map providers by name (``"module:factory"`` references are imported)."""

OPTION_TABLES: dict[str, type | str] = {"cg": "cgsim.planning.cg_provider:CgProviderConfig"}
"""Provider name -> the dataclass its ``provider_options`` are read into (a ``"module:attr"``
reference is imported when first asked for). A provider without one takes its options as given."""


def register_provider(name: str, factory: ProviderFactory, options: type | None = None) -> None:
    """Make ``factory(**options)`` available to presets as ``provider = name``; ``options``: the
    dataclass the factory reads its options into (:func:`resolved_provider_options`)."""
    PROVIDERS.register(name, factory)
    if options is not None:
        OPTION_TABLES[name] = options


def resolved_provider_options(
    name: str, options: dict[str, Any], where: str = ""
) -> dict[str, Any]:
    """``options`` as provider ``name`` reads them, as plain data: every field of its options
    dataclass, defaults filled in (a wrong option raises ConfigError naming ``where``); for a
    provider without one, ``options`` unchanged."""
    table = OPTION_TABLES.get(name)
    if table is None:
        return dict(options)
    if isinstance(table, str):
        table = OPTION_TABLES[name] = import_attribute(table)
    return to_table(from_table(table, options, where or "planner config", "provider_options"))


def provider_names() -> list[str]:
    return sorted(PROVIDERS.names())


def make_provider(
    name: str, options: dict[str, Any] | None = None, where: str = ""
) -> PlanningMapProvider:
    """Build the provider ``name`` (a registered name or ``"module:attr"``) with ``options``."""
    where = where or "planner config"
    options = options or {}
    factory = PROVIDERS.get(name, where)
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


PROVIDERS.register("ci", ContextIgnorantProvider)
PROVIDERS.register("cn", ContextNeutralProvider)
PROVIDERS.register("oracle", OracleProvider)
