"""Pure conversions of worlds and flight-log frames into scene primitives (no server needed).

Obstacles are the same boxes the MJCF gets (``cgsim.world.extrude.extrude_boxes``), merged into
one mesh so that thousands of boxes cost one scene node; the boundary walls the simulator stands
around the map are drawn see-through. Map layers lie flat just above the floor (the heights and
colours of ``cgsim.record.grid_style``, shared with the logs). The drone is drawn five times its
size (the model of ``cgsim.record.scene_entities``, as in the logs) under a beacon that rises
above the obstacles, so that walls never hide where it is.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cgsim.record import scene_entities as E
from cgsim.record.flight_log import FlightLog, PlanFrame, ScanFrame, index_at
from cgsim.record.grid_style import grid_rgba, layer_height_m
from cgsim.viz.primitives import Box, Frame, Image, Lines, Mesh, Points, Primitive, Rgb, Sphere
from cgsim.world.extrude import OBSTACLE_RGBA, BoxSet, extrude_boxes
from cgsim.world.grid import OccupancyMap
from cgsim.world.spec import World


def _rgb255(rgba: str) -> Rgb:
    """An MJCF ``"r g b a"`` colour (0..1) as RGB uint8."""
    r, g, b = (int(round(255 * float(c))) for c in rgba.split()[:3])
    return r, g, b


OBSTACLE_RGB = _rgb255(OBSTACLE_RGBA)
FLOOR_RGB = (209, 209, 204)
START_RGB = (51, 204, 51)
GOAL_RGB = (230, 51, 51)
MEAN_RGB = (26, 204, 51)
EXECUTED_RGB = (255, 153, 0)
FLOWN_RGB = (51, 102, 255)
HIT_RGB = (255, 40, 40)
SETPOINT_RGB = (255, 0, 255)
BEACON_RGB = (240, 228, 66)  # the drone's rear rotors' yellow: nothing else in a scene is yellow
BEACON_ABOVE_M = 0.6
"""The beacon's top stands this far above the obstacles."""
BEACON_RADIUS_M = 0.3

# a unit cube's 8 corners (x, y, z signs) and its 12 outward-facing triangles
_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
_CUBE_FACES = np.array(
    [
        [0, 1, 3],
        [0, 3, 2],
        [4, 6, 7],
        [4, 7, 5],
        [0, 4, 5],
        [0, 5, 1],
        [2, 3, 7],
        [2, 7, 6],
        [0, 2, 6],
        [0, 6, 4],
        [1, 5, 7],
        [1, 7, 3],
    ],
    dtype=np.int32,
)


# --- the world -----------------------------------------------------------------------------
def boxes_mesh(boxes: BoxSet) -> tuple[np.ndarray, np.ndarray]:
    """One triangle mesh of all boxes: vertices (8N, 3) float32, faces (12N, 3) int32."""
    n = len(boxes)
    verts = boxes.center_w[:, None, :] + boxes.half_size[:, None, :] * _CORNERS[None]
    faces = _CUBE_FACES[None] + 8 * np.arange(n, dtype=np.int32)[:, None, None]
    return verts.reshape(-1, 3).astype(np.float32), faces.reshape(-1, 3)


def oriented_boxes_mesh(
    center: np.ndarray, size: np.ndarray, yaw_rad: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One triangle mesh of boxes turned about z: vertices (8N, 3) float32, faces (12N, 3)."""
    center, half = np.asarray(center, float), np.asarray(size, float) / 2
    c, s = np.cos(yaw_rad)[:, None], np.sin(yaw_rad)[:, None]
    local = half[:, None, :] * _CORNERS[None]  # (N, 8, 3)
    x, y = local[..., 0], local[..., 1]
    rotated = np.stack([c * x - s * y, s * x + c * y, local[..., 2]], axis=-1)
    verts = center[:, None, :] + rotated
    faces = _CUBE_FACES[None] + 8 * np.arange(len(center), dtype=np.int32)[:, None, None]
    return verts.reshape(-1, 3).astype(np.float32), faces.reshape(-1, 3)


def _rgb_of(rgba: E.Rgba) -> Rgb:
    r, g, b = (int(round(255 * v)) for v in rgba[:3])
    return r, g, b


def boxes_primitive(name: str, boxes: E.Boxes) -> Mesh:
    verts, faces = oriented_boxes_mesh(boxes.center, boxes.size, boxes.yaw_rad)
    return Mesh(name, verts, faces, _rgb_of(boxes.colour), opacity=boxes.colour[3])


def map_rgb(occupied: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 picture of a map: free light, occupied a dark shade of the obstacles."""
    dark = np.array(OBSTACLE_RGB, dtype=np.uint8) // 2
    out = np.full((*occupied.shape, 3), 242, dtype=np.uint8)
    out[occupied] = dark
    return out


def flat_image(name: str, rgba: np.ndarray, resolution_m: float, origin_xy, z_m: float) -> Image:
    h, w = rgba.shape[:2]
    centre = np.array(
        [origin_xy[0] + w * resolution_m / 2, origin_xy[1] + h * resolution_m / 2, z_m]
    )
    return Image(name, rgba, centre, w * resolution_m, h * resolution_m)


def world_primitives(
    world_map: OccupancyMap,
    obstacle_height_m: float,
    start_xy: tuple[float, float] | None = None,
    goal_xy: tuple[float, float] | None = None,
    altitude_m: float = 1.0,
    boxes: BoxSet | None = None,
) -> list[Primitive]:
    """Obstacles (one mesh), boundary walls, floor, the 2D map on the floor, start and goal."""
    boxes = boxes if boxes is not None else extrude_boxes(world_map, obstacle_height_m)
    x0, y0, x1, y1 = world_map.bounds_m
    prims: list[Primitive] = [
        Box(
            "/world/floor",
            np.array([(x0 + x1) / 2, (y0 + y1) / 2, -0.01]),
            np.array([x1 - x0 + 1.0, y1 - y0 + 1.0, 0.02]),
            FLOOR_RGB,
        ),
        flat_image(
            "/world/map",
            map_rgb(world_map.occupied),
            world_map.resolution_m,
            world_map.origin_xy,
            layer_height_m("true_map"),
        ),
    ]
    if len(boxes):
        verts, faces = boxes_mesh(boxes)
        prims.append(Mesh("/world/obstacles", verts, faces, OBSTACLE_RGB))
    prims.append(
        boxes_primitive("/world/walls", E.boundary_wall_boxes(world_map, obstacle_height_m))
    )
    for name, xy, rgb in (("start", start_xy, START_RGB), ("goal", goal_xy, GOAL_RGB)):
        if xy is not None:
            prims.append(Sphere(f"/world/{name}", np.array([xy[0], xy[1], altitude_m]), 0.15, rgb))
    return prims


def world_primitives_for(world: World) -> list[Primitive]:
    return world_primitives(
        world.map, world.obstacle_height_m, world.start_xy, world.goal_xy, world.altitude_m
    )


def log_world_primitives(log: FlightLog) -> list[Primitive]:
    """The world of a flight log, from its map record and the start/goal in its metadata."""
    meta = log.meta
    return world_primitives(
        log.world_map,
        log.obstacle_height_m,
        meta.get("start_xy"),
        meta.get("goal_xy"),
        float(meta.get("altitude_m", 1.0)),
    )


# --- flight data ---------------------------------------------------------------------------
def path_segments(path_w: np.ndarray) -> np.ndarray:
    """A polyline (N, 3) as N-1 segments (N-1, 2, 3)."""
    path_w = np.asarray(path_w, dtype=float).reshape(-1, 3)
    if len(path_w) < 2:
        return np.zeros((0, 2, 3))
    return np.stack([path_w[:-1], path_w[1:]], axis=1)


def weight_rgb(weights: np.ndarray) -> np.ndarray:
    """(L, 3) uint8: blue for the lowest relative weight to red for the highest."""
    w = np.nan_to_num(np.asarray(weights, dtype=float), nan=0.0)
    s = np.clip(w / w.max(), 0.0, 1.0) if w.size and w.max() > 0 else np.zeros_like(w)
    return np.column_stack([255 * s, np.full_like(s, 50), 255 * (1 - s)]).astype(np.uint8)


def plan_primitives(plan: PlanFrame, prefix: str = "/plan") -> list[Primitive]:
    """Sampled trajectories coloured by weight, the mean path and the executed segment."""
    prims: list[Primitive] = []
    samples = plan.samples_w
    if samples.size and samples.shape[1] >= 2:
        segs = np.concatenate([path_segments(s) for s in samples])  # (L*(H-1), 2, 3)
        seg_rgb = np.repeat(weight_rgb(plan.sample_weights), samples.shape[1] - 1, axis=0)
        seg_colors = np.repeat(seg_rgb[:, None], 2, axis=1)
        prims.append(Lines(f"{prefix}/samples", segs, seg_colors, 0.008))
    for name, path, rgb, thick in (
        ("mean", plan.mean_path_w, MEAN_RGB, 0.03),
        ("executed", plan.executed_w, EXECUTED_RGB, 0.025),
    ):
        segs = path_segments(path)
        if len(segs):
            prims.append(Lines(f"{prefix}/{name}", segs, rgb, thick))
    return prims


def scan_primitives(scan: ScanFrame, name: str = "/scan") -> list[Primitive]:
    """The scan's hit points."""
    return [Points(f"{name}/hits", scan.end_points_w[scan.hit], HIT_RGB, 0.06)]


_DRONE_PARTS = ("frame", "front", "rear")  # the boxes of E.drone_model_boxes, by colour


def drone_model_primitives(scale: float = E.DRONE_MODEL_SCALE) -> list[Primitive]:
    """The drone model (the logs' model) in the body frame, placed under the ``/drone`` frame."""
    parts = E.drone_model_boxes(scale)
    return [
        boxes_primitive(f"/drone/{name}", boxes)
        for name, boxes in zip(_DRONE_PARTS, parts, strict=True)
    ]


def drone_primitives(
    pos_w: np.ndarray, quat_wxyz: np.ndarray, beacon_top_m: float | None = None
) -> list[Primitive]:
    """The drone at its pose: body axes (``/drone``), the model relative to them and, with
    ``beacon_top_m``, a vertical beacon from the drone up to that height (world frame)."""
    pos = np.asarray(pos_w, float)
    prims: list[Primitive] = [Frame("/drone", pos, np.asarray(quat_wxyz, float), 0.25)]
    prims += drone_model_primitives()
    if beacon_top_m is not None and beacon_top_m > pos[2]:
        # in a frame of its own at the drone (upright whatever the drone's attitude)
        up = np.array([0.0, 0.0, beacon_top_m - pos[2]])
        prims.append(Frame("/beacon", pos, np.array([1.0, 0.0, 0.0, 0.0]), 0.001))
        prims.append(Lines("/beacon/pole", np.array([[np.zeros(3), up]]), BEACON_RGB, 0.04))
        prims.append(Sphere("/beacon/top", up, BEACON_RADIUS_M, BEACON_RGB))
    return prims


def beacon_top_m(obstacle_height_m: float) -> float:
    return obstacle_height_m + BEACON_ABOVE_M


def thin_points(path_w: np.ndarray, max_points: int = 1000) -> np.ndarray:
    if len(path_w) <= max_points:
        return path_w
    return path_w[np.unique(np.linspace(0, len(path_w) - 1, max_points).round().astype(int))]


# --- one replay frame, by layer ------------------------------------------------------------
# each layer function returns (key, primitives); the key changes only when the content does,
# so a viewer can skip resending an unchanged layer
LayerFn = Callable[[FlightLog, float], tuple[object, list[Primitive]]]


def _drone_layer(log: FlightLog, t_s: float):
    i = log.states.index_at(t_s)
    if i < 0:
        return None, []
    s = log.states
    prims = drone_primitives(s.pos_w[i], s.quat_wxyz[i], beacon_top_m(log.obstacle_height_m))
    if np.all(np.isfinite(s.setpoint_pos_w[i])):
        prims.append(Sphere("/setpoint", s.setpoint_pos_w[i], 0.04, SETPOINT_RGB))
    return i, prims


def _flown_layer(log: FlightLog, t_s: float):
    i = log.states.index_at(t_s)
    segs = path_segments(thin_points(log.states.pos_w[: i + 1])) if i >= 0 else np.zeros((0, 2, 3))
    return i, [Lines("/flown", segs, FLOWN_RGB, 0.02)] if len(segs) else []


def _scan_layer(log: FlightLog, t_s: float):
    i = index_at(log.scan_times(), t_s)
    return i, scan_primitives(log.scans[i]) if i >= 0 else []


def _plan_layer(log: FlightLog, t_s: float):
    i = index_at(log.plan_times(), t_s)
    return i, plan_primitives(log.plans[i]) if i >= 0 else []


def _grid_layer(name: str) -> LayerFn:
    def layer(log: FlightLog, t_s: float):
        frames = log.grids.get(name, [])
        i = index_at(np.array([g.t_s for g in frames]), t_s)
        if i < 0:
            return None, []
        g = frames[i]
        z = layer_height_m(name)
        return i, [
            flat_image(f"/grids/{name}", grid_rgba(name, g.values), g.resolution_m, g.origin_xy, z)
        ]

    return layer


LAYERS: dict[str, LayerFn] = {
    "drone": _drone_layer,
    "flown": _flown_layer,
    "scan": _scan_layer,
    "plan": _plan_layer,
    "context": _grid_layer("context"),
    "predicted": _grid_layer("predicted"),
}
DEFAULT_LAYERS = ("drone", "flown", "scan", "plan", "context")


def frame_primitives(log: FlightLog, t_s: float, layers=DEFAULT_LAYERS) -> list[Primitive]:
    """Everything of ``layers`` at time ``t_s`` of a flight (the latest sample of each)."""
    out: list[Primitive] = []
    for name in layers:
        out += LAYERS[name](log, t_s)[1]
    return out
