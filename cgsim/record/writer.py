"""``McapRecorder``: writes a flight to an MCAP file with Foxglove's typed channels.

The file is written to ``<path>.part`` and renamed to ``<path>`` on ``close``, so a file without
the suffix is always complete. One writer per path: ``claim`` (called by ``start`` if not before)
takes ``<path>.lock`` (``cgsim.locks``; a second writer fails at once) and moves an unfinished
``.part`` of an earlier run aside instead of overwriting it. The writer flushes (finishes the
current chunk and writes it out) at least every ``flush_period_s`` of log time *and* of wall
time, which bounds what a crash loses; ``cgsim log recover`` salvages a ``.part`` file. See
``cgsim.record.format`` for the topic table.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import foxglove
import numpy as np
from foxglove import channels as fc
from foxglove import messages as fm
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from cgsim.errors import ConfigError
from cgsim.locks import WriterLock
from cgsim.record import format as F
from cgsim.record import grid_style
from cgsim.record import wire as W
from cgsim.record.provenance import provenance
from cgsim.record.scan_plane import fit_scan_plane, rotation_to_quat_wxyz
from cgsim.record.scene_entities import drone_scene, world_scene
from cgsim.tables import Checked, setting
from cgsim.world.grid import OccupancyMap

if TYPE_CHECKING:
    from foxglove._foxglove_py import BaseChannel  # foxglove.BaseChannel at run time

_LEVELS = {
    "debug": fm.LogLevel.Debug,
    "info": fm.LogLevel.Info,
    "warning": fm.LogLevel.Warning,
    "warn": fm.LogLevel.Warning,
    "error": fm.LogLevel.Error,
    "fatal": fm.LogLevel.Fatal,
}
_COMPRESSION = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, "none": None}
_IDENTITY = fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
_IDENTITY_WIRE = W.doubles(0.0, 0.0, 0.0, 1.0)  # quaternion x, y, z, w
_MEAN_RGBA = (0.1, 0.8, 0.2, 1.0)
_EXECUTED_RGBA = (1.0, 0.6, 0.0, 1.0)
_FLOWN_RGBA = (0.2, 0.4, 1.0, 1.0)


@dataclass
class RecorderConfig(Checked):
    """How an MCAP flight log is written (periods may be infinite: "never again")."""

    where = "recorder"

    state_period_s: float = setting(0.01, ge=0, allow_inf=True)
    """Keep at most one state per this many seconds of log time (0: every call). 0.01 = 100 Hz."""
    scan_period_s: float = setting(0.2, ge=0, allow_inf=True)
    """Keep at most one range scan per this many seconds (0: every scan). 0.2 s = 5 Hz, half the
    sensor's 10 Hz: the scans were the recorder's costliest stream after the plans, the context
    grid logs what they added, and a seeded flight reproduces every scan."""
    flush_period_s: float = setting(0.5, gt=0, allow_inf=True)
    """Flush at least this often, in log time and in wall time; a crash loses at most this much."""
    chunk_size_bytes: int = setting(1 << 20, ge=1024)
    """Target uncompressed MCAP chunk size."""
    compression: str = setting("zstd", choices=tuple(_COMPRESSION))
    """Chunk compression: zstd, lz4 or none."""
    max_flown_points: int = setting(500, ge=2)
    """The flown path drawn with the plans is thinned to at most this many points."""
    flown_period_s: float = setting(1.0, ge=0, allow_inf=True)
    """The flown path (cumulative) goes with a plan at most this often; the plans between carry
    none (Foxglove keeps showing the last one; the viewers draw the flown path from the poses).
    0: with every plan. Re-sending up to 500 points ten times a second was a third of the
    recorder's cost."""
    flown_spacing_m: float = setting(0.05, gt=0)
    """The flown path keeps a state's position once the drone moved this far from the last one."""
    path_quantum_m: float = setting(2.0**-10, gt=0)
    """Mean, executed and flown paths are rounded to this (~1 mm)."""
    sample_quantum_m: float = setting(2.0**-8, gt=0)
    """Sampled trajectories are rounded to this (~4 mm): they dominate the file size."""
    max_plan_samples: int = setting(16, ge=0)
    """Sampled trajectories stored per plan: the heaviest ones (all the weights are stored).
    0 keeps every sample. The samples are most of a log's bytes and of the recorder's time."""
    overwrite: bool = False
    """Replace an existing log at the target path."""
    log_start_unix_ns: int | None = setting(None, ge=0)
    """The log time of simulated t = 0, ns since the Unix epoch (``cgsim.record.format``).
    None: the wall clock when the flight starts; a fixed value makes a log reproducible."""


def _keep_aside(part: Path) -> Path:
    """Rename an unfinished ``x.mcap.part`` to ``x.unfinished-<its mtime>.mcap.part`` (a free
    name), so recovering it gives ``x.unfinished-<time>.mcap``."""
    stamp = _dt.datetime.fromtimestamp(part.stat().st_mtime).strftime("%Y%m%d-%H%M%S")
    base = part.name[: -len(".part")]
    stem, dot, suffix = base.rpartition(".")
    stem, suffix = (stem, dot + suffix) if dot and stem else (base, "")
    for n in range(1, 1000):
        tag = stamp if n == 1 else f"{stamp}-{n}"
        target = part.with_name(f"{stem}.unfinished-{tag}{suffix}.part")
        if not target.exists():
            os.replace(part, target)
            return target
    raise ConfigError(f"log file {part}: no free name to keep it aside; move it away by hand")


def _json_schema(name: str, schema: dict) -> foxglove.Schema:
    return foxglove.Schema(name=name, encoding="jsonschema", data=json.dumps(schema).encode())


def _stamp(t_ns: int) -> fm.Timestamp:
    return fm.Timestamp(sec=t_ns // 1_000_000_000, nsec=t_ns % 1_000_000_000)


def _quantised(pts: np.ndarray, quantum_m: float) -> np.ndarray:
    """Points rounded to ``quantum_m`` (a power of two, so the doubles' low bits are zero and
    zstd packs them ~3x tighter)."""
    return np.rint(np.asarray(pts, dtype=float) * (1.0 / quantum_m)) * quantum_m


def _weight_colours(weights: np.ndarray, keep: np.ndarray) -> np.ndarray:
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


def _floats(values) -> list[float]:
    """Plain floats of an array or a sequence (``tolist`` of a float array costs least)."""
    if isinstance(values, np.ndarray) and values.dtype == np.float64:
        return values.ravel().tolist()
    return np.asarray(values, dtype=float).ravel().tolist()


_TELEMETRY_JSON = (
    '{"vel_w": [%r, %r, %r], "setpoint_vel_w": [%r, %r, %r], "motor_thrust_n": [%r, %r, %r, %r]}'
)
"""What ``json.dumps`` writes for the telemetry of a quadrotor (``repr`` is how json writes a
finite float), in one string format instead of an encoder pass."""


def _telemetry_json(vel: list[float], setpoint_vel: list[float], thrust: list[float]) -> bytes:
    """The telemetry message: velocity, setpoint velocity, rotor thrusts (JSON)."""
    values = vel + setpoint_vel + thrust
    if len(vel) == len(setpoint_vel) == 3 and len(thrust) == 4 and all(map(math.isfinite, values)):
        return (_TELEMETRY_JSON % tuple(values)).encode()
    telemetry = {"vel_w": vel, "setpoint_vel_w": setpoint_vel, "motor_thrust_n": thrust}
    return json.dumps(telemetry).encode()


class _FlownPath:
    """The flown path, a point kept once the drone moved ``spacing_m`` from the last one."""

    def __init__(self, spacing_m: float):
        self._spacing_sq = spacing_m**2
        self._buf = np.empty((256, 3))
        self._n = 0

        self._last = (math.inf, math.inf, math.inf)

    def add(self, x: float, y: float, z: float) -> None:
        lx, ly, lz = self._last  # plain floats: this runs at the state-log rate
        if (x - lx) ** 2 + (y - ly) ** 2 + (z - lz) ** 2 < self._spacing_sq:
            return
        if self._n == len(self._buf):
            self._buf = np.concatenate([self._buf, np.empty_like(self._buf)])
        self._buf[self._n] = self._last = (x, y, z)
        self._n += 1

    @property
    def points_w(self) -> np.ndarray:
        return self._buf[: self._n]


class McapRecorder:
    """A ``Recorder`` that writes ``path`` (an MCAP file with Foxglove schemas)."""

    def __init__(self, path: str | os.PathLike, config: RecorderConfig | None = None):
        self.path = Path(path)
        self.part_path = self.path.with_name(self.path.name + ".part")
        self.config = config or RecorderConfig()
        self._writer: foxglove.mcap.MCAPWriter | None = None
        self._closed = False
        self._lock = WriterLock(self.path, "log file")
        self.kept_part: Path | None = None
        """Where ``claim`` moved an earlier run's unfinished ``.part`` (None: there was none)."""
        self._grid_channels: dict[str, fc.GridChannel] = {}
        self._scan_channel: BaseChannel | None = None  # protobuf bytes (cgsim.record.wire)
        self._points_channel: fc.PointCloudChannel | None = None
        self._last_state_ns: int | None = None
        self._last_flown_ns: int | None = None
        self._last_scan_ns: int | None = None
        self._last_flush_ns = 0
        self._last_flush_wall = 0.0
        self._t0_ns = 0  # log time of simulated t = 0 (set by start)
        self._end_ns = 0  # latest simulation time logged, ns
        self._flown = _FlownPath(self.config.flown_spacing_m)
        self.message_count = 0

    # --- lifecycle -------------------------------------------------------------------------
    def start(self, meta: dict, world_map: OccupancyMap, obstacle_height_m: float) -> None:
        if self._writer is not None or self._closed:
            raise RuntimeError(f"{self.path}: recorder already started")
        self.claim()
        cfg = self.config
        self._ctx = foxglove.Context()
        options = MCAPWriteOptions(
            compression=_COMPRESSION[cfg.compression],
            chunk_size=cfg.chunk_size_bytes,
            compression_threads=0,  # no extra threads: the loop shares few cores with the physics
        )
        self._writer = foxglove.open_mcap(
            self.part_path, allow_overwrite=True, context=self._ctx, writer_options=options
        )
        ctx = self._ctx

        def protobuf(topic: str, message_type) -> BaseChannel:
            # high-rate channels take bytes packed by cgsim.record.wire (the SDK's own schema)
            return foxglove.Channel(
                topic, schema=message_type.get_schema(), message_encoding="protobuf", context=ctx
            ).base

        def json_channel(topic: str, name: str, schema: dict) -> BaseChannel:
            return foxglove.Channel(
                topic, message_encoding="json", schema=_json_schema(name, schema), context=ctx
            ).base

        self._pose = protobuf(F.TOPIC_POSE, fm.PoseInFrame)
        self._tf = protobuf(F.TOPIC_TF, fm.FrameTransforms)
        self._setpoint = protobuf(F.TOPIC_SETPOINT, fm.PoseInFrame)
        self._telemetry = json_channel(
            F.TOPIC_TELEMETRY, F.TELEMETRY_SCHEMA_NAME, F.TELEMETRY_SCHEMA
        )
        self._plan = protobuf(F.TOPIC_PLAN, fm.SceneUpdate)
        self._metrics = json_channel(F.TOPIC_METRICS, F.METRICS_SCHEMA_NAME, F.METRICS_SCHEMA)
        self._log = fc.LogChannel(F.TOPIC_LOG, context=ctx)

        # log times are wall clock from the flight's real start (Foxglove shows dates, not 1970)
        t0 = time.time_ns() if cfg.log_start_unix_ns is None else cfg.log_start_unix_ns
        self._t0_ns = self._last_flush_ns = t0
        run = {
            **provenance(),
            **meta,
            "format": F.FORMAT_NAME,
            "format_version": F.FORMAT_VERSION,
            F.RUN_LOG_START_KEY: t0,
        }
        self._writer.write_metadata(F.META_RUN, F.encode_json_record(run))
        self._writer.write_metadata(F.META_MAP, F.encode_map(world_map, obstacle_height_m))
        self._last_flush_wall = time.monotonic()
        self.log_grid(
            0.0,
            "true_map",
            world_map.occupied.astype(np.int8),
            world_map.resolution_m,
            world_map.origin_xy,
        )
        # what Foxglove needs to draw the flight without cgsim: walls and a drone, sent once
        for topic, update in (
            (F.TOPIC_WORLD_SCENE, world_scene(t0, world_map, obstacle_height_m)),
            (F.TOPIC_DRONE_MODEL, drone_scene(t0)),
        ):
            fc.SceneUpdateChannel(topic, metadata=F.LATCHED, context=ctx).log(update, log_time=t0)
        self._after_write(t0, 2)

    def close(self, summary: dict) -> None:
        if self._closed or self._writer is None:
            self._closed = True
            self._lock.release()
            return
        record = {**summary, "log_end_time_s": self._end_ns / 1e9, "messages": self.message_count}
        self._writer.write_metadata(F.META_SUMMARY, F.encode_json_record(record))
        self._writer.close()
        self._writer = None
        self._closed = True
        os.replace(self.part_path, self.path)
        self._lock.release()

    def claim(self) -> None:
        """Become the one writer of ``path`` before the flight starts: lock it (FileBusyError if
        another process writes it), refuse an existing log unless ``overwrite``, and keep an
        earlier run's unfinished ``.part`` under a new name (said on stderr)."""
        if self._lock.held:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock.acquire()
        try:
            if self.path.exists() and not self.config.overwrite:
                raise ConfigError(
                    f"log file {self.path} exists (choose another path or overwrite it)"
                )
            if self.part_path.exists():
                self.kept_part = _keep_aside(self.part_path)
                print(
                    f"log: {self.part_path} was left unfinished by an earlier run; kept as "
                    f"{self.kept_part} (salvage it with `cgsim log recover {self.kept_part}`)",
                    file=sys.stderr,
                    flush=True,
                )
        except BaseException:
            self._lock.release()
            raise

    def release(self) -> None:
        """Give up the path without finishing (a flight that raised): the lock goes, a ``.part``
        already written stays for ``cgsim log recover``. ``close`` does this itself."""
        self._lock.release()

    # --- bookkeeping -----------------------------------------------------------------------
    def _time(self, t_s: float) -> int:
        """The log time (ns, wall clock) of simulation time ``t_s``."""
        if self._writer is None:
            raise RuntimeError(f"{self.path}: recorder is not started (or already closed)")
        t_ns = F.seconds_to_ns(t_s)
        self._end_ns = max(self._end_ns, t_ns)
        return self._t0_ns + t_ns

    def _after_write(self, t_ns: int, n_messages: int) -> None:
        self.message_count += n_messages
        period = self.config.flush_period_s
        now = time.monotonic()
        if t_ns - self._last_flush_ns >= period * 1e9 or now - self._last_flush_wall >= period:
            assert self._writer is not None  # _time() raised otherwise
            self._writer.flush()
            self._last_flush_ns = t_ns
            self._last_flush_wall = now

    # --- data ------------------------------------------------------------------------------
    def log_state(
        self, t_s, pos_w, quat_wxyz, vel_w, setpoint_pos_w, setpoint_vel_w, motor_thrust_n
    ) -> None:
        t_ns = self._time(t_s)
        period_ns = self.config.state_period_s * 1e9
        if self._last_state_ns is not None and t_ns < self._last_state_ns + period_ns - 1000:
            return  # faster than state_period_s (1 us slack for float jitter)
        self._last_state_ns = t_ns
        x, y, z = _floats(pos_w)
        self._flown.add(x, y, z)
        qw, qx, qy, qz = _floats(quat_wxyz)
        stamp = W.timestamp(t_ns)
        position = W.doubles(x, y, z)
        rotation = W.doubles(qx, qy, qz, qw)  # Foxglove order: x, y, z, w
        self._pose.log(W.pose_in_frame(stamp, F.WORLD_FRAME, W.pose(position, rotation)), t_ns)
        self._tf.log(
            W.frame_transforms(stamp, F.WORLD_FRAME, F.DRONE_FRAME, position, rotation), t_ns
        )
        setpoint = W.doubles(*_floats(setpoint_pos_w))
        self._setpoint.log(
            W.pose_in_frame(stamp, F.WORLD_FRAME, W.pose(setpoint, _IDENTITY_WIRE)), t_ns
        )
        self._telemetry.log(
            _telemetry_json(_floats(vel_w), _floats(setpoint_vel_w), _floats(motor_thrust_n)),
            t_ns,
        )
        self._after_write(t_ns, 4)

    def log_scan(self, t_s, origin_w, dirs_w, ranges_m, max_range_m) -> None:
        t_ns = self._time(t_s)
        period_ns = self.config.scan_period_s * 1e9
        if self._last_scan_ns is not None and t_ns < self._last_scan_ns + period_ns - 1e6:
            return  # faster than scan_period_s (1 ms slack for float jitter)
        self._last_scan_ns = t_ns
        origin_w = np.asarray(origin_w, dtype=float)
        dirs_w = np.asarray(dirs_w, dtype=float).reshape(-1, 3)
        ranges = np.asarray(ranges_m, dtype=float).ravel()
        if len(ranges) != len(dirs_w):
            raise ValueError(f"log_scan: {len(dirs_w)} directions but {len(ranges)} ranges")
        meta = {F.SCAN_MAX_RANGE_KEY: repr(float(max_range_m))}
        plane = fit_scan_plane(dirs_w)
        if plane is not None:
            if self._scan_channel is None:
                self._scan_channel = foxglove.Channel(
                    F.TOPIC_SCAN,
                    schema=fm.LaserScan.get_schema(),
                    message_encoding="protobuf",
                    metadata=meta,
                    context=self._ctx,
                ).base
            rot, angles = plane
            x, y, z, w = F.wxyz_to_xyzw(rotation_to_quat_wxyz(rot)).tolist()
            pose = W.pose(W.doubles(*origin_w.tolist()), W.doubles(x, y, z, w))
            stored = np.where(ranges >= max_range_m, np.inf, ranges)  # a miss draws no point
            msg = W.laser_scan(
                W.timestamp(t_ns),
                F.WORLD_FRAME,
                pose,
                float(angles[0]),
                float(angles[-1]),
                stored,
            )
            self._scan_channel.log(msg, t_ns)
        else:  # rare (non-planar sensors): the SDK's message objects
            if self._points_channel is None:
                self._points_channel = fc.PointCloudChannel(
                    F.TOPIC_SCAN_POINTS, metadata=meta, context=self._ctx
                )
            ends = (dirs_w * ranges[:, None]).astype(np.float32)  # relative to the pose origin
            data = np.column_stack([ends, ranges.astype(np.float32)]).astype("<f4")
            fields = [
                fm.PackedElementField(
                    name=n, offset=4 * i, type=fm.PackedElementFieldNumericType.Float32
                )
                for i, n in enumerate(("x", "y", "z", "range"))
            ]
            x, y, z = origin_w.tolist()
            cloud = fm.PointCloud(
                timestamp=_stamp(t_ns),
                frame_id=F.WORLD_FRAME,
                pose=fm.Pose(position=fm.Vector3(x=x, y=y, z=z), orientation=_IDENTITY),
                point_stride=16,
                fields=fields,
                data=data.tobytes(),
            )
            self._points_channel.log(cloud, log_time=t_ns)
        self._after_write(t_ns, 1)

    def log_grid(self, t_s, name, values, resolution_m, origin_xy) -> None:
        t_ns = self._time(t_s)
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
        channel = self._grid_channels.get(name)
        if channel is None:
            channel = fc.GridChannel(F.GRID_TOPIC_PREFIX + name, context=self._ctx)
            self._grid_channels[name] = channel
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
        msg = fm.Grid(
            timestamp=_stamp(t_ns),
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
        channel.log(msg, log_time=t_ns)
        self._after_write(t_ns, 1)

    def log_plan(self, t_s, mean_path_w, samples_w, weights, executed_w) -> None:
        t_ns = self._time(t_s)
        cfg = self.config
        mean = np.asarray(mean_path_w, dtype=float).reshape(-1, 3)
        samples = np.asarray(samples_w, dtype=float)
        samples = samples.reshape(0, 0, 3) if samples.size == 0 else samples
        if samples.ndim != 3 or samples.shape[2] != 3:
            raise ValueError(f"log_plan: samples_w must be (L, H, 3), got shape {samples.shape}")
        weights = np.asarray(weights, dtype=float).ravel()
        if len(weights) != len(samples):
            raise ValueError(f"log_plan: {len(samples)} samples but {len(weights)} weights")
        executed = np.asarray(executed_w, dtype=float).reshape(-1, 3)
        with_flown = self._last_flown_ns is None or (
            t_ns >= self._last_flown_ns + cfg.flown_period_s * 1e9 - 1e6  # 1 ms slack
        )
        q_path, q_samples = cfg.path_quantum_m, cfg.sample_quantum_m
        stamp = W.timestamp(t_ns)

        def entity(entity_id: str, lines: bytes, metadata: bytes = b"") -> bytes:
            return W.scene_entity(stamp, F.WORLD_FRAME, entity_id, lines, metadata)

        def one_line(path_w: np.ndarray, thickness_m: float, rgba: tuple) -> bytes:
            return W.line_strip(_quantised(path_w, q_path), thickness_m, rgba)

        keep = heaviest(weights, cfg.max_plan_samples)
        sample_meta = W.key_value(6, F.PLAN_WEIGHTS_KEY, F.encode_f64(weights))
        if len(keep) < len(samples):
            sample_meta += W.key_value(6, F.PLAN_SAMPLE_INDICES_KEY, json.dumps(keep.tolist()))
        sample_lines = W.line_strips(
            _quantised(samples[keep], q_samples), 0.01, _weight_colours(weights, keep)
        )
        entities = [
            entity(F.ENTITY_MEAN, one_line(mean, 0.04, _MEAN_RGBA)),
            entity(F.ENTITY_SAMPLES, sample_lines, sample_meta),
            entity(F.ENTITY_EXECUTED, one_line(executed, 0.03, _EXECUTED_RGBA)),
        ]
        if with_flown:
            flown = thin_path(self._flown.points_w, cfg.max_flown_points)
            entities.append(entity(F.ENTITY_FLOWN, one_line(flown, 0.02, _FLOWN_RGBA)))
            self._last_flown_ns = t_ns
        update = b"".join(entities)
        self._plan.log(update, t_ns)  # a foxglove.SceneUpdate: its repeated entities field
        self._after_write(t_ns, 1)

    def log_metrics(self, t_s: float, metrics: dict[str, float]) -> None:
        t_ns = self._time(t_s)
        values = {str(k): float(v) for k, v in metrics.items()}
        if not all(map(math.isfinite, values.values())):
            values = F.to_jsonable(values)  # strict JSON: a non-finite value is null
        self._metrics.log(json.dumps(values).encode(), t_ns)
        self._after_write(t_ns, 1)

    def log_text(self, t_s: float, level: str, msg: str) -> None:
        t_ns = self._time(t_s)
        lvl = _LEVELS.get(str(level).lower())
        if lvl is None:
            raise ValueError(f"log_text: level must be one of {sorted(_LEVELS)}, got {level!r}")
        self._log.log(
            fm.Log(timestamp=_stamp(t_ns), level=lvl, message=str(msg), name="cgsim"), log_time=t_ns
        )
        self._after_write(t_ns, 1)
