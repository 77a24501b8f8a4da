"""The flight log's topic encoders: what each ``McapRecorder.log_*`` call writes, from plain data.

Pure functions of arrays and numbers, no file or channel: the high-rate topics (pose, transforms,
setpoint, scan, plan) come back as protobuf bytes packed by :mod:`cgsim.record.wire`, the others as
the Foxglove SDK's messages or JSON bytes. Quaternions arrive in MuJoCo order (w, x, y, z) and are
written in Foxglove's (x, y, z, w). The topics and their fields are listed in
:mod:`cgsim.record.format`.
"""

from __future__ import annotations

import json
import math

import foxglove
import numpy as np
from foxglove import messages as fm

from cgsim.record import format as F
from cgsim.record import grid_style
from cgsim.record import wire as W
from cgsim.record.scan_plane import rotation_to_quat_wxyz

LEVELS = {
    "debug": fm.LogLevel.Debug,
    "info": fm.LogLevel.Info,
    "warning": fm.LogLevel.Warning,
    "warn": fm.LogLevel.Warning,
    "error": fm.LogLevel.Error,
    "fatal": fm.LogLevel.Fatal,
}
"""The text levels ``log_text`` takes (case-insensitive) and the Foxglove level of each."""
_IDENTITY = fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
_IDENTITY_WIRE = W.doubles(0.0, 0.0, 0.0, 1.0)  # quaternion x, y, z, w
_MEAN_RGBA = (0.1, 0.8, 0.2, 1.0)
_EXECUTED_RGBA = (1.0, 0.6, 0.0, 1.0)
_FLOWN_RGBA = (0.2, 0.4, 1.0, 1.0)
_TELEMETRY_JSON = (
    '{"vel_w": [%r, %r, %r], "setpoint_vel_w": [%r, %r, %r], "motor_thrust_n": [%r, %r, %r, %r]}'
)
"""What ``json.dumps`` writes for the telemetry of a quadrotor (``repr`` is how json writes a
finite float), in one string format instead of an encoder pass."""


def json_schema(name: str, schema: dict) -> foxglove.Schema:
    """A JSON-schema channel schema."""
    return foxglove.Schema(name=name, encoding="jsonschema", data=json.dumps(schema).encode())


def stamp(t_ns: int) -> fm.Timestamp:
    """A Foxglove timestamp of ``t_ns`` (ns since the Unix epoch)."""
    return fm.Timestamp(sec=t_ns // 1_000_000_000, nsec=t_ns % 1_000_000_000)


def floats(values) -> list[float]:
    """Plain floats of an array or a sequence (``tolist`` of a float array costs least)."""
    if isinstance(values, np.ndarray) and values.dtype == np.float64:
        return values.ravel().tolist()
    return np.asarray(values, dtype=float).ravel().tolist()


def quantised(pts: np.ndarray, quantum_m: float) -> np.ndarray:
    """Points rounded to ``quantum_m`` (a power of two, so the doubles' low bits are zero and
    zstd packs them tighter)."""
    return np.rint(np.asarray(pts, dtype=float) * (1.0 / quantum_m)) * quantum_m


def weight_colours(weights: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """(len(keep), 4) RGBA of the samples ``keep``: low weight faint blue, high weight opaque red
    (relative to the largest of all ``weights``)."""
    w = np.asarray(weights, dtype=float)
    top = float(w.max()) if w.size and np.isfinite(w).all() and w.max() > 0 else 1.0
    s = np.clip(w[keep] / top, 0.0, 1.0)
    rgba = np.empty((len(s), 4))
    rgba[:, 0], rgba[:, 1], rgba[:, 2], rgba[:, 3] = s, 0.2, 1.0 - s, 0.15 + 0.85 * s
    return rgba


def heaviest(weights: np.ndarray, k: int) -> np.ndarray:
    """Indices (ascending) of the ``k`` largest weights; non-finite weights count as lightest.
    ``k`` = 0 or >= L: all of them."""
    w = np.asarray(weights, dtype=float)
    if k <= 0 or k >= len(w):
        return np.arange(len(w))
    order = np.argsort(np.where(np.isfinite(w), -w, np.inf), kind="stable")
    return np.sort(order[:k])


def thin_path(path_w: np.ndarray, max_points: int) -> np.ndarray:
    """At most ``max_points`` evenly strided points of a path, always keeping the last one."""
    path_w = np.asarray(path_w, dtype=float).reshape(-1, 3)
    n = len(path_w)
    if n <= max_points:
        return path_w
    idx = np.linspace(0, n - 1, max_points).round().astype(int)
    return path_w[np.unique(idx)]


# --- /pose, /tf, /setpoint, /telemetry ----------------------------------------------------------
def state_messages(
    t_ns: int, xyz: list[float], quat_wxyz: list[float], setpoint_xyz: list[float]
) -> tuple[bytes, bytes, bytes]:
    """(pose, frame transforms, setpoint pose) of one state, protobuf bytes."""
    x, y, z = xyz
    qw, qx, qy, qz = quat_wxyz
    ts = W.timestamp(t_ns)
    position = W.doubles(x, y, z)
    rotation = W.doubles(qx, qy, qz, qw)  # Foxglove order: x, y, z, w
    pose = W.pose_in_frame(ts, F.WORLD_FRAME, W.pose(position, rotation))
    tf = W.frame_transforms(ts, F.WORLD_FRAME, F.DRONE_FRAME, position, rotation)
    setpoint = W.doubles(*setpoint_xyz)
    setpoint_pose = W.pose_in_frame(ts, F.WORLD_FRAME, W.pose(setpoint, _IDENTITY_WIRE))
    return pose, tf, setpoint_pose


def telemetry_json(vel: list[float], setpoint_vel: list[float], thrust: list[float]) -> bytes:
    """The telemetry message: velocity, setpoint velocity, rotor thrusts (JSON)."""
    values = vel + setpoint_vel + thrust
    if len(vel) == len(setpoint_vel) == 3 and len(thrust) == 4 and all(map(math.isfinite, values)):
        return (_TELEMETRY_JSON % tuple(values)).encode()
    telemetry = {"vel_w": vel, "setpoint_vel_w": setpoint_vel, "motor_thrust_n": thrust}
    return json.dumps(telemetry).encode()


# --- /scan, /scan_points ------------------------------------------------------------------------
def laser_scan(
    t_ns: int,
    origin_w: np.ndarray,
    plane: tuple[np.ndarray, np.ndarray],
    ranges: np.ndarray,
    max_range_m: float,
) -> bytes:
    """A planar scan as a LaserScan (protobuf bytes): ``plane`` is ``fit_scan_plane``'s (rotation,
    bearings); a range at ``max_range_m`` or beyond is a miss and draws no point."""
    rot, angles = plane
    x, y, z, w = F.wxyz_to_xyzw(rotation_to_quat_wxyz(rot)).tolist()
    pose = W.pose(W.doubles(*origin_w.tolist()), W.doubles(x, y, z, w))
    stored = np.where(ranges >= max_range_m, np.inf, ranges)  # a miss draws no point
    return W.laser_scan(
        W.timestamp(t_ns), F.WORLD_FRAME, pose, float(angles[0]), float(angles[-1]), stored
    )


def scan_points(
    t_ns: int, origin_w: np.ndarray, dirs_w: np.ndarray, ranges: np.ndarray
) -> fm.PointCloud:
    """A scan that is not planar as a point cloud (x, y, z from the origin, range; float32)."""
    ends = (dirs_w * ranges[:, None]).astype(np.float32)  # relative to the pose origin
    data = np.column_stack([ends, ranges.astype(np.float32)]).astype("<f4")
    fields = [
        fm.PackedElementField(name=n, offset=4 * i, type=fm.PackedElementFieldNumericType.Float32)
        for i, n in enumerate(("x", "y", "z", "range"))
    ]
    x, y, z = origin_w.tolist()
    return fm.PointCloud(
        timestamp=stamp(t_ns),
        frame_id=F.WORLD_FRAME,
        pose=fm.Pose(position=fm.Vector3(x=x, y=y, z=z), orientation=_IDENTITY),
        point_stride=16,
        fields=fields,
        data=data.tobytes(),
    )


# --- /grid/<name> -------------------------------------------------------------------------------
def grid(
    t_ns: int, name: str, values: np.ndarray, resolution_m: float, origin_xy: tuple[float, float]
) -> fm.Grid:
    """A map layer as a Grid: each cell its value (probabilities in [0, 1] as uint8, other floats
    as float32, integers as int8), then its colour; raises ValueError for a bad name or shape."""
    if not name or not all(c.isalnum() or c == "_" for c in name):
        raise ValueError(f"log_grid: grid name must be letters, digits or _, got {name!r}")
    values = np.asarray(values)
    if values.ndim != 2:
        raise ValueError(f"log_grid {name!r}: values must be (H, W), got shape {values.shape}")
    nt = fm.PackedElementFieldNumericType
    if np.issubdtype(values.dtype, np.floating):
        finite = np.isfinite(values).all()
        if finite and values.size and values.min() >= 0.0 and values.max() <= 1.0:
            field, dtype, data = (
                F.GRID_FIELD_PROB_U8,
                nt.Uint8,
                np.rint(values * 255.0).astype(np.uint8),
            )
        else:
            field, dtype, data = F.GRID_FIELD_FLOAT32, nt.Float32, values.astype("<f4")
    else:
        field, dtype, data = F.GRID_FIELD_INT8, nt.Int8, values.astype(np.int8)
    h, w = values.shape
    # each cell: its value, then its colour (Foxglove draws red/green/blue/alpha fields as is)
    cells = np.empty((h, w), dtype=[("value", data.dtype), ("rgba", np.uint8, (4,))])
    cells["value"] = data
    cells["rgba"] = grid_style.grid_rgba(name, values)
    cell = cells.dtype.itemsize
    fields = [fm.PackedElementField(name=field, offset=0, type=dtype)] + [
        fm.PackedElementField(name=colour, offset=data.itemsize + i, type=nt.Uint8)
        for i, colour in enumerate(F.GRID_COLOUR_FIELDS)
    ]
    z_m = grid_style.layer_height_m(name)  # layers stacked just above the floor
    return fm.Grid(
        timestamp=stamp(t_ns),
        frame_id=F.WORLD_FRAME,
        pose=fm.Pose(
            position=fm.Vector3(x=float(origin_xy[0]), y=float(origin_xy[1]), z=z_m),
            orientation=_IDENTITY,
        ),
        column_count=w,
        cell_size=fm.Vector2(x=float(resolution_m), y=float(resolution_m)),
        row_stride=w * cell,
        cell_stride=cell,
        fields=fields,
        data=cells.tobytes(),
    )


# --- /plan --------------------------------------------------------------------------------------
def plan_update(
    t_ns: int,
    mean_path_w: np.ndarray,
    samples_w: np.ndarray,
    weights: np.ndarray,
    executed_w: np.ndarray,
    flown_w: np.ndarray | None,
    *,
    path_quantum_m: float,
    sample_quantum_m: float,
    max_samples: int,
) -> bytes:
    """One replan as a SceneUpdate (protobuf bytes: its repeated entities field): the mean path,
    the ``max_samples`` heaviest samples (every weight in the metadata), the executed plan and,
    unless ``flown_w`` is None, the flown path. Raises ValueError for mismatched shapes."""
    mean = np.asarray(mean_path_w, dtype=float).reshape(-1, 3)
    samples = np.asarray(samples_w, dtype=float)
    samples = samples.reshape(0, 0, 3) if samples.size == 0 else samples
    if samples.ndim != 3 or samples.shape[2] != 3:
        raise ValueError(f"log_plan: samples_w must be (L, H, 3), got shape {samples.shape}")
    weights = np.asarray(weights, dtype=float).ravel()
    if len(weights) != len(samples):
        raise ValueError(f"log_plan: {len(samples)} samples but {len(weights)} weights")
    executed = np.asarray(executed_w, dtype=float).reshape(-1, 3)
    ts = W.timestamp(t_ns)

    def entity(entity_id: str, lines: bytes, metadata: bytes = b"") -> bytes:
        return W.scene_entity(ts, F.WORLD_FRAME, entity_id, lines, metadata)

    def one_line(path_w: np.ndarray, thickness_m: float, rgba: tuple) -> bytes:
        return W.line_strip(quantised(path_w, path_quantum_m), thickness_m, rgba)

    keep = heaviest(weights, max_samples)
    sample_meta = W.key_value(6, F.PLAN_WEIGHTS_KEY, F.encode_f64(weights))
    if len(keep) < len(samples):
        sample_meta += W.key_value(6, F.PLAN_SAMPLE_INDICES_KEY, json.dumps(keep.tolist()))
    sample_lines = W.line_strips(
        quantised(samples[keep], sample_quantum_m), 0.01, weight_colours(weights, keep)
    )
    entities = [
        entity(F.ENTITY_MEAN, one_line(mean, 0.04, _MEAN_RGBA)),
        entity(F.ENTITY_SAMPLES, sample_lines, sample_meta),
        entity(F.ENTITY_EXECUTED, one_line(executed, 0.03, _EXECUTED_RGBA)),
    ]
    if flown_w is not None:
        entities.append(entity(F.ENTITY_FLOWN, one_line(flown_w, 0.02, _FLOWN_RGBA)))
    return b"".join(entities)


# --- /metrics, /log -----------------------------------------------------------------------------
def metrics_json(metrics: dict[str, float]) -> bytes:
    """Scalar metrics as strict JSON (a non-finite value is null)."""
    values = {str(k): float(v) for k, v in metrics.items()}
    if not all(map(math.isfinite, values.values())):
        values = F.to_jsonable(values)  # strict JSON: a non-finite value is null
    return json.dumps(values).encode()


def log_message(t_ns: int, level: str, msg: str) -> fm.Log:
    """A text message at ``level`` (one of ``LEVELS``; ValueError otherwise)."""
    lvl = LEVELS.get(str(level).lower())
    if lvl is None:
        raise ValueError(f"log_text: level must be one of {sorted(LEVELS)}, got {level!r}")
    return fm.Log(timestamp=stamp(t_ns), level=lvl, message=str(msg), name="cgsim")
