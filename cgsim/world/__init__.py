"""Worlds: occupancy maps, their file formats, generators, the world schema and its builder,
presets and extrusion to MJCF."""

from cgsim.world.build import build_map, build_world
from cgsim.world.extrude import (
    FLOOR_GEOM_GROUP,
    FLOOR_GEOM_NAME,
    MARKER_GEOM_GROUP,
    OBSTACLE_GEOM_GROUP,
    BoxSet,
    extrude_boxes,
    world_geoms_xml,
)
from cgsim.world.formats import load_map, save_map
from cgsim.world.generators import GENERATOR_KINDS, generate
from cgsim.world.grid import OccupancyMap
from cgsim.world.presets import DEFAULT_WORLD, list_presets, load_world, world_spec
from cgsim.world.schema import MapSpec, WorldSpec
from cgsim.world.spec import World

__all__ = [
    "DEFAULT_WORLD",
    "FLOOR_GEOM_GROUP",
    "FLOOR_GEOM_NAME",
    "GENERATOR_KINDS",
    "MARKER_GEOM_GROUP",
    "OBSTACLE_GEOM_GROUP",
    "BoxSet",
    "MapSpec",
    "OccupancyMap",
    "World",
    "WorldSpec",
    "build_map",
    "build_world",
    "extrude_boxes",
    "generate",
    "list_presets",
    "load_map",
    "load_world",
    "save_map",
    "world_geoms_xml",
    "world_spec",
]
