"""From a :class:`~cgsim.world.schema.WorldSpec` to a :class:`~cgsim.world.spec.World`: the one
builder of worlds (presets, studies, ``cgsim fly`` on a map file, the predictor's map files)."""

from __future__ import annotations

import functools
from pathlib import Path

from cgsim.errors import ConfigError, MapFormatError
from cgsim.paths import shared_maps_dir
from cgsim.world.formats import load_map
from cgsim.world.generators import generate
from cgsim.world.grid import OccupancyMap
from cgsim.world.ops import crop, default_time_limit_s, resample
from cgsim.world.schema import SHARED_PREFIX, MapSpec, WorldSpec
from cgsim.world.spec import World


def resolve_map_file(ref: str, source: str = "") -> Path:
    """``shared:REL`` -> the shared maps folder; a relative path -> beside ``source`` (a file)."""
    if ref.startswith(SHARED_PREFIX):
        base = shared_maps_dir()
        if not base.is_dir():
            raise ConfigError(
                f"field 'map.file' = {ref!r} needs the shared maps folder {base}, which is "
                f"missing (set CGSIM_SHARED_MAPS)"
            )
        return base / ref[len(SHARED_PREFIX) :]
    path = Path(ref)
    return path if path.is_absolute() or not source else Path(source).parent / path


@functools.lru_cache(maxsize=8)
def _read_file(path: str, resolution_m: float | None, fmt: str) -> OccupancyMap:
    # a sweep worker builds the same real map for every episode: read it once per process
    return load_map(path, resolution_m, fmt)  # type: ignore[arg-type]


def read_map(spec: MapSpec, source: str = "") -> OccupancyMap:
    """The map ``spec`` names at its native cell size (generated, or read and cropped)."""
    where = f"{source}: " if source else ""
    if spec.generator is not None:
        params = dict(spec.params)
        if spec.resolution_m is not None:
            params["resolution_m"] = spec.resolution_m
        try:
            return generate(spec.generator, spec.seed, **params)
        except ConfigError as exc:
            raise ConfigError(f"{where}[map.params]: {exc}") from None
    assert spec.file is not None
    try:
        path = resolve_map_file(spec.file, source)
        m = _read_file(str(path), spec.resolution_m, spec.format)
        return m if spec.crop is None else crop(m, *spec.crop)
    except MapFormatError as exc:
        raise ConfigError(f"{where}field 'map.file': {exc}") from None
    except ConfigError as exc:
        raise ConfigError(f"{where}{exc}") from None


def build_map(spec: MapSpec, source: str = "") -> OccupancyMap:
    """The map ``spec`` describes: :func:`read_map`, then resampled if ``resample_m`` says so."""
    m = read_map(spec, source)
    return m if spec.resample_m is None else resample(m, spec.resample_m)


def build_world(spec: WorldSpec) -> World:
    """The World ``spec`` describes (its map file, if any, is found beside ``spec.source``)."""
    start = (float(spec.start[0]), float(spec.start[1]))
    goal = (float(spec.goal[0]), float(spec.goal[1]))
    limit = spec.time_limit_s or default_time_limit_s(start, goal)
    source = spec.source
    if spec.map.file is not None and not source:
        source = spec.map.file
    return World(
        name=spec.name,
        map=build_map(spec.map, spec.source),
        start_xy=start,
        goal_xy=goal,
        obstacle_height_m=spec.obstacle_height_m,
        altitude_m=spec.altitude_m,
        time_limit_s=limit,
        source=source,
        family=spec.family,
    )


__all__ = ["build_map", "build_world", "read_map", "resolve_map_file"]
