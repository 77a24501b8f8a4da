"""Seeded procedural maps: ``generate(kind, seed, **params) -> OccupancyMap``.

Kinds (parameters are the fields of each kind's params dataclass; every kind takes
``resolution_m`` (default 0.2 m/cell) and ``size_m`` (and optionally ``size_y_m``)):

- ``dead_end``: a U-shaped barrier between a west start and an east goal, mouth towards the start
  (:class:`~cgsim.world.gen.dead_end.DeadEndParams`, :func:`dead_end_endpoints`).
- ``street_blocks``: a street grid with solid, split and courtyard buildings.
- ``rooms``: a floor plan of rooms joined by doors.
- ``forest``: scattered pillars.
- ``traps``: varied dead ends and courtyards (depth, width, walls, lips, rotation drawn per
  trap) among clutter; training data for the map predictor (:mod:`cgsim.world.gen.traps`).
- ``dead_end_family``: one U, L or courtyard per world, closed or open-backed (a share
  ``closed_fraction`` closed), across the way from its own start to its goal
  (:mod:`cgsim.world.gen.dead_end_family`; seed splits in :mod:`cgsim.world.families`).

All kinds leave corridors, gaps and doors at least 1.2 m wide. The same (kind, seed, params)
always gives the same map; different seeds give different layouts.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from cgsim.errors import ConfigError
from cgsim.registry import Registry
from cgsim.tables import from_table
from cgsim.world.gen.common import MIN_GAP_M
from cgsim.world.gen.dead_end import DeadEndParams, dead_end_endpoints, generate_dead_end
from cgsim.world.gen.dead_end_family import DeadEndFamilyParams, generate_dead_end_family
from cgsim.world.gen.forest import ForestParams, generate_forest
from cgsim.world.gen.rooms import RoomsParams, generate_rooms
from cgsim.world.gen.street_blocks import StreetBlocksParams, generate_street_blocks
from cgsim.world.gen.traps import TrapsParams, generate_traps
from cgsim.world.grid import OccupancyMap

Generator = tuple[Callable[[int, Any], np.ndarray], type]
"""A generator kind: ``fn(seed, params) -> (H, W) bool occupancy`` and its params dataclass."""

GENERATORS: Registry[Generator] = Registry("generator kind")
GENERATORS.register("dead_end", (generate_dead_end, DeadEndParams))
GENERATORS.register("street_blocks", (generate_street_blocks, StreetBlocksParams))
GENERATORS.register("rooms", (generate_rooms, RoomsParams))
GENERATORS.register("forest", (generate_forest, ForestParams))
GENERATORS.register("traps", (generate_traps, TrapsParams))
GENERATORS.register("dead_end_family", (generate_dead_end_family, DeadEndFamilyParams))

GENERATOR_KINDS: tuple[str, ...] = tuple(GENERATORS.names())
"""Names accepted by :func:`generate`."""

PARAMS_BY_KIND: dict[str, type] = {k: GENERATORS.get(k)[1] for k in GENERATOR_KINDS}
"""Each kind's params dataclass (its fields are the accepted keyword parameters)."""


def generate(kind: str, seed: int, **params: object) -> OccupancyMap:
    """A seeded map of ``kind``, origin (0, 0); unknown kinds or parameters raise ConfigError.

    ``params`` are read like a TOML table (:func:`cgsim.tables.from_table`): an unknown key, a
    wrong type or an out-of-range value names the field.
    """
    fn, cls = GENERATORS.get(kind)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise ConfigError(f"generator {kind!r}: seed must be an integer, got {seed!r}")
    p: Any = from_table(cls, params, where=f"generator {kind!r}")
    _check_lengths_fit(kind, p, params)
    occ = fn(int(seed), p)
    return OccupancyMap(occ, p.resolution_m, (0.0, 0.0), name=f"{kind}(seed={seed})")


_EXTENT_FIELDS = ("resolution_m", "size_m", "size_y_m")


def _check_lengths_fit(kind: str, p: Any, given: dict[str, object]) -> None:
    """A length given in metres (a ``*_m`` field) must fit in the map: a wall or a gap longer than
    the map's larger side means nothing, and a huge one (1e308 m) overflows the cell count."""
    extent = max(p.size_m, p.size_y_m if p.size_y_m is not None else p.size_m)
    for name in given:
        value = getattr(p, name)
        if name.endswith("_m") and name not in _EXTENT_FIELDS and abs(value) > extent:
            raise ConfigError(
                f"generator {kind!r}: field {name!r} = {value!r}: longer than the map "
                f"({extent:g} m, its size_m / size_y_m)"
            )


__all__ = [
    "GENERATORS",
    "GENERATOR_KINDS",
    "MIN_GAP_M",
    "PARAMS_BY_KIND",
    "dead_end_endpoints",
    "generate",
]
