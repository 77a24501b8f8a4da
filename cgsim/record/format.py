"""The cgsim flight-log format: topic names, metadata records and plain-value encodings.

A flight log is an MCAP file whose messages use Foxglove's published protobuf schemas (so the
Foxglove app opens it directly) plus two JSON channels. One table, shared by writer and reader:

=====================  ===========================  =============================================
topic                  schema                       content
=====================  ===========================  =============================================
``/drone/pose``        ``foxglove.PoseInFrame``     drone pose in ``world`` (quaternion xyzw)
``/tf``                ``foxglove.FrameTransforms`` ``world`` -> ``drone`` transform
``/drone/setpoint``    ``foxglove.PoseInFrame``     position setpoint (identity orientation)
``/drone/telemetry``   JSON                         velocity, setpoint velocity, motor thrusts
``/scan``              ``foxglove.LaserScan``       planar scans; misses stored as +inf
``/scan/points``       ``foxglove.PointCloud``      non-planar scans (end points + range)
``/map/<name>``        ``foxglove.Grid``            ``true_map``, ``context``, ``predicted``, ...
``/plan``              ``foxglove.SceneUpdate``     mean path, weighted samples, executed, flown
``/metrics``           JSON                         ``{name: float}``
``/log``               ``foxglove.Log``             text messages
``/world/obstacles``   ``foxglove.SceneUpdate``     obstacles, boundary walls and floor as cubes
``/drone/model``       ``foxglove.SceneUpdate``     the drone drawn large, locked to ``drone``
=====================  ===========================  =============================================

The two scene topics hold one message each, at the flight's first timestamp, on channels marked
latched (``latching: 1``, the ROS convention): Foxglove shows the latest message before the
playhead, so the walls and the drone model stay visible however the log is seeked. The drone
model is frame-locked to the ``drone`` frame of ``/tf``, so it follows the pose without being
re-sent. Grids carry their value field and ``red``/``green``/``blue``/``alpha`` fields (the
palette of ``cgsim.record.grid_style``), which Foxglove's 3D panel draws as is.

MCAP metadata records: ``cgsim.run`` (the run's metadata, one JSON value per key, plus
``format``/``format_version`` and ``log_start_unix_ns``), ``cgsim.world_map`` (the map,
bit-packed, so a replay needs nothing else), ``cgsim.summary`` (written on close) and
``cgsim.recovered`` (written by ``recover``).

Log times (and message timestamps) are wall-clock nanoseconds since the Unix epoch: the flight's
simulated t = 0 is logged at ``log_start_unix_ns`` (the wall clock when the recorder started),
and simulation time is ``log time - log_start_unix_ns``; the reader gives simulation seconds.
Format 1 and 2 logs have no ``log_start_unix_ns``: their log times are simulation time.
"""

from __future__ import annotations

import base64
import dataclasses
import enum
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from cgsim.world.grid import OccupancyMap

FORMAT_NAME = "cgsim-flight-log"
FORMAT_VERSION = 3
"""3: wall-clock log times (``log_start_unix_ns``), the scene topics, coloured grids.
2: ``/plan`` may store only the heaviest samples (``sample_indices``), weights as base64
float64; 1 stored all samples and JSON weights. The reader reads all three."""

WORLD_FRAME = "world"
DRONE_FRAME = "drone"

TOPIC_POSE = "/drone/pose"
TOPIC_TF = "/tf"
TOPIC_SETPOINT = "/drone/setpoint"
TOPIC_TELEMETRY = "/drone/telemetry"
TOPIC_SCAN = "/scan"
TOPIC_SCAN_POINTS = "/scan/points"
GRID_TOPIC_PREFIX = "/map/"
TOPIC_PLAN = "/plan"
TOPIC_METRICS = "/metrics"
TOPIC_LOG = "/log"
TOPIC_WORLD_SCENE = "/world/obstacles"
TOPIC_DRONE_MODEL = "/drone/model"
LATCHED = {"latching": "1"}
"""Channel metadata of the topics written once at the first timestamp (ROS 1's convention)."""

META_RUN = "cgsim.run"
META_MAP = "cgsim.world_map"
META_SUMMARY = "cgsim.summary"
META_RECOVERED = "cgsim.recovered"
RUN_LOG_START_KEY = "log_start_unix_ns"
"""Key in ``cgsim.run``: the log time (ns since the Unix epoch) of simulated t = 0."""

# scene-entity ids inside /world/obstacles and /drone/model
ENTITY_OBSTACLES = "obstacles"
ENTITY_WALLS = "boundary_walls"
ENTITY_FLOOR = "floor"
ENTITY_DRONE = "drone_model"
# scene-entity ids inside /plan
ENTITY_MEAN = "plan_mean"
ENTITY_SAMPLES = "plan_samples"
ENTITY_EXECUTED = "executed"
ENTITY_FLOWN = "flown"
# metadata keys of the plan_samples entity: every sample's weight (base64 of little-endian float64,
# exact and ~30x faster to write than JSON; format 1 wrote a JSON list under "weights") and, when
# only the heaviest samples are stored, their indices into the weights (JSON list, ascending)
PLAN_WEIGHTS_KEY = "weights_f64_b64"
PLAN_WEIGHTS_JSON_KEY = "weights"
PLAN_SAMPLE_INDICES_KEY = "sample_indices"

# channel-metadata key on /scan and /scan/points
SCAN_MAX_RANGE_KEY = "max_range_m"

# Float grids whose values all lie in [0, 1] (probabilities) are stored as uint8 = round(255 p):
# a quarter of the bytes of float32, error <= 1/510. Other grids keep their dtype. Each cell is the
# value, then its colour as four uint8 fields (format 3; formats 1-2 stored the value alone).
GRID_FIELD_INT8 = "value"
GRID_FIELD_FLOAT32 = "value_f32"
GRID_FIELD_PROB_U8 = "probability_x255"
GRID_VALUE_FIELDS = (GRID_FIELD_INT8, GRID_FIELD_FLOAT32, GRID_FIELD_PROB_U8)
GRID_COLOUR_FIELDS = ("red", "green", "blue", "alpha")

TELEMETRY_SCHEMA = {
    "type": "object",
    "properties": {
        "vel_w": {"type": "array", "items": {"type": "number"}, "description": "m/s, world"},
        "setpoint_vel_w": {"type": "array", "items": {"type": "number"}, "description": "m/s"},
        "motor_thrust_n": {"type": "array", "items": {"type": "number"}, "description": "N"},
    },
}
TELEMETRY_SCHEMA_NAME = "cgsim.Telemetry"
METRICS_SCHEMA_NAME = "cgsim.Metrics"
METRICS_SCHEMA = {"type": "object", "additionalProperties": {"type": ["number", "null"]}}


def seconds_to_ns(t_s: float) -> int:
    """Simulation seconds -> nanoseconds of simulation time (the flight starts at 0)."""
    if not math.isfinite(t_s) or t_s < 0:
        raise ValueError(f"log time must be a finite number of seconds >= 0, got {t_s}")
    return int(round(t_s * 1e9))


def log_start_ns(run_meta: dict[str, Any] | None) -> int:
    """The log time of simulated t = 0 stated by a ``cgsim.run`` record (0 before format 3)."""
    value = (run_meta or {}).get(RUN_LOG_START_KEY, 0)
    return value if isinstance(value, int) and not isinstance(value, bool) and value >= 0 else 0


def ns_to_seconds(t_ns: int | np.ndarray) -> float | np.ndarray:
    return np.asarray(t_ns, dtype=np.float64) / 1e9 if isinstance(t_ns, np.ndarray) else t_ns / 1e9


def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """MuJoCo/viser order (w, x, y, z) -> Foxglove order (x, y, z, w)."""
    q = np.asarray(q, dtype=float)
    return q[..., [1, 2, 3, 0]]


def xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    """Foxglove order (x, y, z, w) -> MuJoCo/viser order (w, x, y, z)."""
    q = np.asarray(q, dtype=float)
    return q[..., [3, 0, 1, 2]]


# --- JSON values ---------------------------------------------------------------------------
def to_jsonable(value: Any) -> Any:
    """Plain JSON types from numpy arrays/scalars, tuples, paths, enums and dataclasses.

    Non-finite floats become None (strict JSON has no NaN).
    """
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, enum.Enum):
        return to_jsonable(value.value)
    if isinstance(value, Path):
        return str(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_jsonable(dataclasses.asdict(value))
    raise TypeError(f"cannot store a {type(value).__name__} in a flight log: {value!r}")


def encode_json_record(data: dict[str, Any]) -> dict[str, str]:
    """An MCAP metadata record (str -> str) with one JSON-encoded value per key."""
    return {str(k): json.dumps(to_jsonable(v)) for k, v in data.items()}


def encode_f64(values: np.ndarray) -> str:
    """A float array as base64 of its little-endian float64 bytes (exact, NaN and inf kept)."""
    return base64.b64encode(np.ascontiguousarray(values, dtype="<f8").tobytes()).decode("ascii")


def decode_f64(text: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), dtype="<f8").astype(float)


def decode_json_record(record: dict[str, str]) -> dict[str, Any]:
    return {k: json.loads(v) for k, v in record.items()}


# --- the world map -------------------------------------------------------------------------
def encode_map(world_map: OccupancyMap, obstacle_height_m: float) -> dict[str, str]:
    """The map as a metadata record: bit-packed occupancy, row 0 = south, base64."""
    packed = np.packbits(world_map.occupied.ravel())
    return encode_json_record(
        {
            "name": world_map.name,
            "shape": list(world_map.shape),
            "resolution_m": world_map.resolution_m,
            "origin_xy": list(world_map.origin_xy),
            "obstacle_height_m": float(obstacle_height_m),
            "occupied_packbits_b64": base64.b64encode(packed.tobytes()).decode("ascii"),
        }
    )


def decode_map(record: dict[str, str]) -> tuple[OccupancyMap, float]:
    """Inverse of ``encode_map``; raises KeyError/ValueError on a malformed record."""
    d = decode_json_record(record)
    h, w = (int(v) for v in d["shape"])
    bits = np.frombuffer(base64.b64decode(d["occupied_packbits_b64"]), dtype=np.uint8)
    occupied = np.unpackbits(bits, count=h * w).astype(bool).reshape(h, w)
    world_map = OccupancyMap(occupied, float(d["resolution_m"]), tuple(d["origin_xy"]), d["name"])
    return world_map, float(d["obstacle_height_m"])
