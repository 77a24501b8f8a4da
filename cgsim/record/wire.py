"""Protobuf wire encoding of the Foxglove messages that the recorder writes at high rates.

The SDK's message objects cost one Python object per field: a plan with 100 x 30 sampled points
is 3,000 ``Point3`` objects. Here each message is packed straight into bytes, and repeated points
and colours are packed by numpy in one go. The bytes follow Foxglove's published
schemas (the writer registers ``foxglove.messages.X.get_schema()``), so any protobuf reader decodes
them exactly like the SDK's own output.

Encoding follows proto3 as the SDK does: fields in field-number order, scalars equal to their
default (0, 0.0, "") left out. The numpy-packed ``Point3`` and ``Color`` blocks are the exception:
they always carry every component (a decoder reads an explicit 0.0 exactly like an absent one),
so that every record has the same length.
"""

from __future__ import annotations

import functools
import struct

import numpy as np

_F64 = struct.Struct("<d")
_DOUBLE_KEYS = tuple(bytes([(i + 1) << 3 | 1]) for i in range(8))  # fields 1.., wire type 1

LINE_STRIP = 0
"""``foxglove.LinePrimitive.Type.LINE_STRIP``."""


_SMALL = tuple(bytes((i,)) for i in range(0x80))


def varint(n: int) -> bytes:
    """A non-negative integer as a protobuf base-128 varint."""
    if n < 0x80:
        return _SMALL[n]
    out = bytearray()
    while n > 0x7F:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


_SHORT_HEADS = {f: tuple(bytes((f << 3 | 2, n)) for n in range(0x80)) for f in range(1, 16)}
"""Key and length of a short (< 128 bytes) length-delimited field 1..15, precomputed."""


def _ld(field: int, payload: bytes) -> bytes:
    """A length-delimited field (sub-message, string, bytes, packed repeated scalars)."""
    n = len(payload)
    if n < 0x80 and field < 16:
        return _SHORT_HEADS[field][n] + payload
    return bytes((field << 3 | 2,)) + varint(n) + payload


@functools.lru_cache(maxsize=256)  # frame and entity ids: a handful of constants
def _string(field: int, text: str) -> bytes:
    return _ld(field, text.encode()) if text else b""


_THREE = struct.Struct("<BdBdBd")
_FOUR = struct.Struct("<BdBdBdBd")


def doubles(*values: float) -> bytes:
    """A message whose fields 1, 2, ... are the doubles ``values`` (Vector3, Quaternion, Color)."""
    if all(values):  # the common case: no component 0.0 to leave out, one pack, the same bytes
        if len(values) == 3:
            return _THREE.pack(0x09, values[0], 0x11, values[1], 0x19, values[2])
        if len(values) == 4:
            return _FOUR.pack(0x09, values[0], 0x11, values[1], 0x19, values[2], 0x21, values[3])
    return b"".join(_DOUBLE_KEYS[i] + _F64.pack(v) for i, v in enumerate(values) if v != 0.0)


def timestamp(t_ns: int) -> bytes:
    """``google.protobuf.Timestamp`` (seconds, nanos) of a non-negative time in nanoseconds."""
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return (b"\x08" + varint(sec) if sec else b"") + (b"\x10" + varint(nsec) if nsec else b"")


# The message builders below take their sub-messages already encoded (``timestamp``, ``doubles``,
# ``pose``), so a caller that puts the same stamp or position into several messages encodes it once.
def pose(position: bytes, orientation: bytes) -> bytes:
    """``foxglove.Pose`` from ``doubles(x, y, z)`` and ``doubles(qx, qy, qz, qw)`` (xyzw order)."""
    return _ld(1, position) + _ld(2, orientation)


def pose_in_frame(stamp: bytes, frame_id: str, pose_msg: bytes) -> bytes:
    """``foxglove.PoseInFrame``."""
    return _ld(1, stamp) + _string(2, frame_id) + _ld(3, pose_msg)


def frame_transforms(
    stamp: bytes, parent: str, child: str, translation: bytes, rotation: bytes
) -> bytes:
    """``foxglove.FrameTransforms`` holding one ``FrameTransform``."""
    transform = (
        _ld(1, stamp)
        + _string(2, parent)
        + _string(3, child)
        + _ld(4, translation)
        + _ld(5, rotation)
    )
    return _ld(1, transform)


def laser_scan(
    stamp: bytes,
    frame_id: str,
    pose_msg: bytes,
    start_angle: float,
    end_angle: float,
    ranges: np.ndarray,
) -> bytes:
    """``foxglove.LaserScan`` without intensities; ``ranges`` as packed doubles."""
    r = np.ascontiguousarray(ranges, dtype="<f8").tobytes()
    return (
        _ld(1, stamp)
        + _string(2, frame_id)
        + _ld(3, pose_msg)
        + doubles_field(4, start_angle)
        + doubles_field(5, end_angle)
        + (_ld(6, r) if r else b"")
    )


def doubles_field(field: int, value: float) -> bytes:
    """One double field (omitted when 0.0)."""
    return bytes((field << 3 | 1,)) + _F64.pack(value) if value != 0.0 else b""


# --- numpy-packed repeated sub-messages ------------------------------------------------------
_POINT_BYTES = 29  # a Point3 record: key, length, then 3 x (key, double)
_KEY_STEP = 9  # from one keyed double to the next inside a record


def _keyed_doubles(field: int, n: int) -> bytes:
    """A record of ``n`` doubles (fields 1..n, all present) as field ``field``, values 0.0."""
    body = b"".join(_DOUBLE_KEYS[i] + bytes(8) for i in range(n))
    return bytes((field << 3 | 2, len(body))) + body


@functools.lru_cache(maxsize=64)  # a handful of shapes: the plans' horizon, the path lengths
def _strip_row(n_points: int, thickness_m: float, colour: bytes | None) -> tuple[bytes, int, int]:
    """One LINE_STRIP element of ``SceneEntity.lines`` (field 11) with every double 0.0:
    (its bytes, the offset of the first point's x, the offset of the colour's r or -1).

    ``colour``: the encoded ``Color`` field when it is the same for every line; None leaves a
    record of four explicit doubles to fill in."""
    thickness = doubles_field(3, thickness_m)  # type LINE_STRIP = 0 is the default: omitted
    points = _keyed_doubles(5, 3) * n_points  # LinePrimitive.points (field 5)
    colour_field = _keyed_doubles(6, 4) if colour is None else colour  # LinePrimitive.color
    payload = thickness + points + colour_field
    head = b"\x5a" + varint(len(payload))
    first_x = len(head) + len(thickness) + 3  # past the record's key and length, and x's key
    colour_r = -1 if colour is not None else len(head) + len(thickness) + len(points) + 3
    return head + payload, first_x, colour_r


def _strips(
    paths_w: np.ndarray, thickness_m: float, colours_rgba: np.ndarray | None, colour: bytes | None
) -> bytes:
    """L LINE_STRIPs of H points each: the template row repeated, then the doubles written
    through strided views into it (one copy for all the points, one for the colours).

    ``colours_rgba`` (L, 4) when each line has its own colour; else ``colour``, one encoded
    ``Color`` field for all."""
    n_lines, n_points = paths_w.shape[:2]
    row, first_x, colour_r = _strip_row(n_points, thickness_m, colour)
    buf = bytearray(row * n_lines)
    strides = (len(row), _POINT_BYTES, _KEY_STEP)
    np.ndarray((n_lines, n_points, 3), "<f8", buf, first_x, strides)[...] = paths_w
    if colours_rgba is not None:
        np.ndarray((n_lines, 4), "<f8", buf, colour_r, (len(row), _KEY_STEP))[...] = colours_rgba
    return bytes(buf)


def line_strip(path_w: np.ndarray, thickness_m: float, rgba: tuple[float, ...]) -> bytes:
    """One LINE_STRIP as an element of ``SceneEntity.lines`` (field 11); ``path_w`` (N, 3) m."""
    path = np.asarray(path_w, dtype=float).reshape(1, -1, 3)
    return _strips(path, thickness_m, None, _ld(6, doubles(*rgba)))


def line_strips(paths_w: np.ndarray, thickness_m: float, colours_rgba: np.ndarray) -> bytes:
    """The repeated ``SceneEntity.lines`` field (11): one LINE_STRIP per path.

    ``paths_w`` (L, H, 3) m, ``colours_rgba`` (L, 4) in [0, 1]. Every line has the same length
    and its Point3 and Color records carry every component (see the module docstring).
    """
    paths = np.asarray(paths_w, dtype=float)
    if paths.shape[0] == 0:
        return b""
    colours = np.asarray(colours_rgba, dtype=float).reshape(paths.shape[0], 4)
    return _strips(paths, thickness_m, colours, None)


def key_value(field: int, key: str, value: str) -> bytes:
    """A ``foxglove.KeyValuePair`` as field ``field`` of its parent."""
    return _ld(field, _string(1, key) + (_ld(2, value.encode()) if value else b""))


def scene_entity(
    stamp: bytes, frame_id: str, entity_id: str, lines: bytes, metadata: bytes
) -> bytes:
    """A ``foxglove.SceneEntity`` as an element of ``SceneUpdate.entities`` (field 2); the
    concatenated entities are a ``foxglove.SceneUpdate``.

    ``lines``: from ``line_strips``; ``metadata``: ``key_value(6, ...)`` fields.
    """
    body = _ld(1, stamp) + _string(2, frame_id) + _string(3, entity_id) + metadata + lines
    return _ld(2, body)
