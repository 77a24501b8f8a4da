"""3D safety checks with python-fcl: the planned motion against boxes extruded from the map.

Obstacle cells near the drone (a square window) are merged into row runs, each extruded to a box
from the floor to the obstacle height; the drone sweeping its path is a chain of spheres of its
radius. The box set is rebuilt only when the window's obstacles change, and a sweep that the
planning map's distance field already proves clear (:func:`surely_clear`) needs no fcl query.
"""

from __future__ import annotations

import fcl
import numpy as np

from cgsim.types import GridFrame

_PROBE_RADIUS_M = 1e-4  # a point as fcl measures distances: a sphere this small


def _row_runs(occ: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(row, first column, length) of every horizontal run of True cells."""
    padded = np.pad(occ.astype(np.int8), ((0, 0), (1, 1)))
    diff = np.diff(padded, axis=1)
    rows, starts = np.nonzero(diff == 1)
    _, ends = np.nonzero(diff == -1)  # same row-major order as the starts
    return rows, starts, ends - starts


class BoxWorld:
    """The obstacles near the drone as fcl boxes, with sweep queries."""

    def __init__(self, frame: GridFrame, obstacle_height_m: float, window_m: float):
        self.frame = frame
        self.height_m = obstacle_height_m
        self.window_m = window_m
        self._key: tuple | None = None
        self._manager: fcl.DynamicAABBTreeCollisionManager | None = None
        self._objects: list[fcl.CollisionObject] = []
        self.n_boxes = 0

    def update(self, occupied: np.ndarray, center_xy: np.ndarray) -> None:
        """Use the obstacles of ``occupied`` (H, W) within the window around ``center_xy``."""
        res = self.frame.resolution_m
        h, w = self.frame.shape
        half = int(np.ceil(self.window_m / res))
        # snap the window centre to a half-window lattice so a moving drone rarely rebuilds it
        snap = max(1, half // 2)
        ix, iy, _ = self.frame.cells(np.asarray(center_xy, float))
        cx, cy = int(round(int(ix) / snap)) * snap, int(round(int(iy) / snap)) * snap
        x0, x1 = max(0, cx - half), min(w, cx + half + 1)
        y0, y1 = max(0, cy - half), min(h, cy + half + 1)
        crop = np.ascontiguousarray(occupied[y0:y1, x0:x1])
        key = (x0, y0, x1, y1, crop.tobytes())
        if key == self._key:
            return
        self._key = key
        rows, starts, lengths = _row_runs(crop)
        ox, oy = self.frame.origin_xy
        self._objects = []
        for r, c, n in zip(rows.tolist(), starts.tolist(), lengths.tolist(), strict=True):
            box = fcl.Box(n * res, res, self.height_m)
            centre = np.array(
                [ox + (x0 + c + 0.5 * n) * res, oy + (y0 + r + 0.5) * res, 0.5 * self.height_m]
            )
            self._objects.append(fcl.CollisionObject(box, fcl.Transform(np.eye(3), centre)))
        self.n_boxes = len(self._objects)
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        if self._objects:
            self._manager.registerObjects(self._objects)
        self._manager.setup()

    def clearance_m(self, point_w: np.ndarray) -> float:
        """Distance from ``point_w`` (3,) to the nearest box (0 inside one; inf with none)."""
        if not self._objects:
            return float("inf")
        assert self._manager is not None
        probe = fcl.CollisionObject(
            fcl.Sphere(_PROBE_RADIUS_M), fcl.Transform(np.eye(3), np.asarray(point_w, float))
        )
        data = fcl.DistanceData(request=fcl.DistanceRequest())
        self._manager.distance(probe, data, fcl.defaultDistanceCallback)
        # fcl reports a negative distance for overlapping shapes
        return max(0.0, float(data.result.min_distance) + _PROBE_RADIUS_M)

    def path_collides(self, points_w: np.ndarray, radius_m: float) -> bool:
        """Whether a sphere of ``radius_m`` swept along polyline ``points_w`` (N, 3) hits a box."""
        return self.chain_collides(sweep_points(points_w, radius_m), radius_m)

    def chain_collides(self, centres_w: np.ndarray, radius_m: float) -> bool:
        """Whether any sphere of ``radius_m`` at ``centres_w`` (N, 3) hits a box (one call)."""
        if not self._objects:
            return False
        sphere = fcl.Sphere(radius_m)
        eye = np.eye(3)
        chain = [fcl.CollisionObject(sphere, fcl.Transform(eye, q)) for q in centres_w]
        other = fcl.DynamicAABBTreeCollisionManager()
        other.registerObjects(chain)
        other.setup()
        data = fcl.CollisionData(request=fcl.CollisionRequest())
        assert self._manager is not None
        self._manager.collide(other, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)


def sweep_points(points_w: np.ndarray, radius_m: float) -> np.ndarray:
    """Sphere centres (N, 3) along polyline ``points_w`` at most half a radius apart.

    The chain's surface sags at most 3 % of the radius between spheres.
    """
    p = np.asarray(points_w, float)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(np.ceil(s[-1] / (0.5 * radius_m))) + 1)
    s_new = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(s_new, s, p[:, k]) for k in range(3)], axis=1)


def surely_clear(
    centres_xy: np.ndarray, radius_m: float, edge_distance_m: np.ndarray, frame: GridFrame
) -> bool:
    """True when the grid proves no sphere at ``centres_xy`` (N, 2) touches an obstacle cell.

    ``edge_distance_m`` is the planning map's obstacle distance (cell centre to the nearest
    obstacle cell's edge). A point lies within half a cell diagonal of its cell's centre and an
    obstacle square within half a diagonal of its centre, so its distance to every obstacle is at
    least ``edge_distance + res / 2 - sqrt(2) res``. Obstacles of any reliability count, so a True
    also holds for the boxes of the certain ones; False only means "ask fcl". Off-grid: False.
    """
    ix, iy, inside = frame.cells(centres_xy)
    if not inside.all():
        return False
    slack_m = (np.sqrt(2.0) - 0.5) * frame.resolution_m
    return bool(edge_distance_m[iy, ix].min() - slack_m > radius_m)
