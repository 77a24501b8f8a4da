"""What a log viewer needs to draw the world and the drone: cubes for the obstacles, the boundary
walls and the floor, and a drone model drawn large enough to be seen from metres away.

The geometry here is plain numbers (world or body frame, metres) shared by the MCAP writer (as
``foxglove.SceneUpdate`` messages, below) and the viser viewers (``cgsim.viz.scene``). Written
once per flight, so the SDK's message objects are used (not the hand-packed bytes of the
high-rate topics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from foxglove import messages as fm

from cgsim.record import format as F
from cgsim.world.extrude import OBSTACLE_RGBA, boundary_walls, extrude_boxes
from cgsim.world.grid import OccupancyMap

Rgba = tuple[float, float, float, float]  # 0..1

OBSTACLE_COLOUR: Rgba = tuple(float(c) for c in OBSTACLE_RGBA.split())  # type: ignore[assignment]
WALL_COLOUR: Rgba = (*OBSTACLE_COLOUR[:3], 0.35)
"""The boundary walls are drawn see-through: opaque, they would hide the map from low cameras."""
FLOOR_COLOUR: Rgba = (0.82, 0.82, 0.80, 1.0)
FLOOR_THICKNESS_M = 0.02
FLOOR_MARGIN_M = 0.5
"""The floor reaches this far past each map edge (beyond the boundary walls)."""

DRONE_MODEL_SCALE = 5.0
"""The drone model is drawn this many times the Crazyflie's size (9 cm motor to motor): at true
size it is a few pixels from a camera that shows a 20 m world."""
FRAME_COLOUR: Rgba = (0.15, 0.15, 0.15, 1.0)
FRONT_COLOUR: Rgba = (0.84, 0.37, 0.0, 1.0)  # vermillion: the two front rotors and the arrow
REAR_COLOUR: Rgba = (0.94, 0.89, 0.26, 1.0)  # yellow: the two rear rotors


@dataclass(frozen=True)
class Boxes:
    """Axis-aligned (world) or yawed (body) boxes: centres, full sizes, yaw angles."""

    center: np.ndarray  # (N, 3) m
    size: np.ndarray  # (N, 3) full edge lengths, m
    yaw_rad: np.ndarray  # (N,) rotation about z
    colour: Rgba

    def __len__(self) -> int:
        return len(self.center)


def _axis_aligned(center: np.ndarray, size: np.ndarray, colour: Rgba) -> Boxes:
    center = np.asarray(center, dtype=float).reshape(-1, 3)
    return Boxes(
        center, np.asarray(size, dtype=float).reshape(-1, 3), np.zeros(len(center)), colour
    )


# --- the world -----------------------------------------------------------------------------
def obstacle_boxes(world_map: OccupancyMap, height_m: float) -> Boxes:
    """The obstacles as the simulator has them (the minimum rectangle partition)."""
    boxes = extrude_boxes(world_map, height_m)
    return _axis_aligned(boxes.center_w, 2 * boxes.half_size, OBSTACLE_COLOUR)


def boundary_wall_boxes(world_map: OccupancyMap, height_m: float) -> Boxes:
    """The four walls the simulator stands just outside the map edges (``world_geoms_xml``)."""
    center, half = boundary_walls(world_map, height_m)
    return _axis_aligned(center, 2 * half, WALL_COLOUR)


def floor_box(world_map: OccupancyMap) -> Boxes:
    """A thin slab whose top is z = 0, reaching ``FLOOR_MARGIN_M`` past the map."""
    x0, y0, x1, y1 = world_map.bounds_m
    m = 2 * FLOOR_MARGIN_M
    return _axis_aligned(
        np.array([(x0 + x1) / 2, (y0 + y1) / 2, -FLOOR_THICKNESS_M / 2]),
        np.array([x1 - x0 + m, y1 - y0 + m, FLOOR_THICKNESS_M]),
        FLOOR_COLOUR,
    )


# --- the drone -----------------------------------------------------------------------------
_ROTOR_XY_M = 0.0325  # rotor sites of cf2.xml at (+-0.0325, +-0.0325)


def drone_model_boxes(scale: float = DRONE_MODEL_SCALE) -> list[Boxes]:
    """The drone's frame, arms and rotors in the body frame (x forward), ``scale`` times size.

    Front rotors (+x) vermillion, rear rotors yellow, frame dark: the heading reads at a glance.
    """
    r = _ROTOR_XY_M
    arm = 2 * math.hypot(r, r) + 0.012
    frame = Boxes(
        np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]) * scale,
        np.array([[0.032, 0.032, 0.010], [arm, 0.006, 0.004], [arm, 0.006, 0.004]]) * scale,
        np.array([0.0, math.pi / 4, -math.pi / 4]),
        FRAME_COLOUR,
    )
    rotor = np.array([0.045, 0.045, 0.004]) * scale

    def rotors(xs: tuple[float, float], ys: tuple[float, float], colour: Rgba) -> Boxes:
        centers = np.array([[x, y, 0.008] for x, y in zip(xs, ys, strict=True)]) * scale
        return Boxes(centers, np.tile(rotor, (2, 1)), np.zeros(2), colour)

    return [frame, rotors((r, r), (r, -r), FRONT_COLOUR), rotors((-r, -r), (r, -r), REAR_COLOUR)]


def yaw_quat_wxyz(yaw_rad: float) -> np.ndarray:
    return np.array([math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)])


# --- as Foxglove messages ------------------------------------------------------------------
def _stamp(t_ns: int) -> fm.Timestamp:
    return fm.Timestamp(sec=t_ns // 1_000_000_000, nsec=t_ns % 1_000_000_000)


def _colour(rgba: Rgba) -> fm.Color:
    r, g, b, a = rgba
    return fm.Color(r=r, g=g, b=b, a=a)


def _cubes(boxes: Boxes) -> list[fm.CubePrimitive]:
    colour = _colour(boxes.colour)
    cubes = []
    for (x, y, z), (sx, sy, sz), yaw in zip(
        boxes.center.tolist(), boxes.size.tolist(), boxes.yaw_rad.tolist(), strict=True
    ):
        qw, _, _, qz = yaw_quat_wxyz(yaw).tolist()
        pose = fm.Pose(
            position=fm.Vector3(x=x, y=y, z=z), orientation=fm.Quaternion(x=0, y=0, z=qz, w=qw)
        )
        cubes.append(fm.CubePrimitive(pose=pose, size=fm.Vector3(x=sx, y=sy, z=sz), color=colour))
    return cubes


def world_scene(t_ns: int, world_map: OccupancyMap, height_m: float) -> fm.SceneUpdate:
    """``/world/obstacles``: obstacles, boundary walls and floor, each an entity of cubes."""
    stamp = _stamp(t_ns)
    parts = (
        (F.ENTITY_OBSTACLES, obstacle_boxes(world_map, height_m)),
        (F.ENTITY_WALLS, boundary_wall_boxes(world_map, height_m)),
        (F.ENTITY_FLOOR, floor_box(world_map)),
    )
    return fm.SceneUpdate(
        entities=[
            fm.SceneEntity(timestamp=stamp, frame_id=F.WORLD_FRAME, id=eid, cubes=_cubes(boxes))
            for eid, boxes in parts
        ]
    )


def drone_scene(t_ns: int, scale: float = DRONE_MODEL_SCALE) -> fm.SceneUpdate:
    """``/drone/model``: the drone model, frame-locked to the ``drone`` frame of ``/tf`` (it moves
    with every transform; sent once), with an arrow along the body's +x (forward)."""
    cubes = [cube for boxes in drone_model_boxes(scale) for cube in _cubes(boxes)]
    arrow = fm.ArrowPrimitive(
        pose=fm.Pose(
            position=fm.Vector3(x=0.0, y=0.0, z=0.012 * scale),
            orientation=fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
        ),
        shaft_length=0.06 * scale,
        shaft_diameter=0.006 * scale,
        head_length=0.025 * scale,
        head_diameter=0.016 * scale,
        color=_colour(FRONT_COLOUR),
    )
    entity = fm.SceneEntity(
        timestamp=_stamp(t_ns),
        frame_id=F.DRONE_FRAME,
        id=F.ENTITY_DRONE,
        frame_locked=True,
        cubes=cubes,
        arrows=[arrow],
    )
    return fm.SceneUpdate(entities=[entity])
