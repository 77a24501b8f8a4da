"""The hand-packed protobuf messages equal the Foxglove SDK's own encoding, byte for byte."""

from __future__ import annotations

import numpy as np
import pytest
from foxglove import messages as fm
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from cgsim.record import wire as W
from cgsim.record.encoders import heaviest

T_NS = 12_345_678_901


def _stamp() -> fm.Timestamp:
    return fm.Timestamp(sec=12, nsec=345_678_901)


def _decoder(message_type):
    """A protobuf class for a Foxglove message, from the schema the SDK registers."""
    schema = message_type.get_schema()
    pool = descriptor_pool.DescriptorPool()
    for proto in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(proto)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def _pose(p, q) -> fm.Pose:
    return fm.Pose(
        position=fm.Vector3(x=p[0], y=p[1], z=p[2]),
        orientation=fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
    )


def test_varint():
    assert W.varint(0) == b"\x00" and W.varint(127) == b"\x7f"
    assert W.varint(300) == b"\xac\x02" and W.varint(2**35) == b"\x80\x80\x80\x80\x80\x01"


def test_pose_messages_equal_the_sdk(rng):
    for _ in range(20):
        p, q = rng.uniform(-9, 9, 3), rng.normal(size=4)
        pose = W.pose(W.doubles(*p), W.doubles(*q))
        stamp = W.timestamp(T_NS)
        sdk = fm.PoseInFrame(timestamp=_stamp(), frame_id="world", pose=_pose(p, q)).encode()
        assert W.pose_in_frame(stamp, "world", pose) == sdk
        transform = fm.FrameTransform(
            timestamp=_stamp(),
            parent_frame_id="world",
            child_frame_id="drone",
            translation=fm.Vector3(x=p[0], y=p[1], z=p[2]),
            rotation=fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
        )
        sdk = fm.FrameTransforms(transforms=[transform]).encode()
        assert W.frame_transforms(stamp, "world", "drone", W.doubles(*p), W.doubles(*q)) == sdk


def test_zero_fields_are_left_out_like_the_sdk():
    zero = fm.PoseInFrame(
        timestamp=fm.Timestamp(sec=0, nsec=0),
        frame_id="world",
        pose=_pose((0.0, 2.0, 0.0), (0.0, 0.0, 0.0, 1.0)),
    )
    mine = W.pose_in_frame(
        W.timestamp(0), "world", W.pose(W.doubles(0.0, 2.0, 0.0), W.doubles(0.0, 0.0, 0.0, 1.0))
    )
    assert mine == zero.encode()


def test_laser_scan_equals_the_sdk(rng):
    p, q = rng.uniform(-9, 9, 3), rng.normal(size=4)
    ranges = rng.uniform(0.1, 4.0, 360)
    ranges[::7] = np.inf  # misses
    sdk = fm.LaserScan(
        timestamp=_stamp(),
        frame_id="world",
        pose=_pose(p, q),
        start_angle=0.25,
        end_angle=6.2,
        ranges=ranges.tolist(),
        intensities=[],
    ).encode()
    pose = W.pose(W.doubles(*p), W.doubles(*q))
    assert W.laser_scan(W.timestamp(T_NS), "world", pose, 0.25, 6.2, ranges) == sdk


def test_scene_update_equals_the_sdk(rng):
    paths = rng.uniform(0.1, 9.0, (5, 30, 3))
    colours = rng.uniform(0.1, 0.9, (5, 4))
    single = rng.uniform(0.1, 9.0, (12, 3))

    def line(points, rgba, thickness):
        return fm.LinePrimitive(
            type=fm.LinePrimitiveLineType.LineStrip,
            thickness=thickness,
            points=[fm.Point3(x=x, y=y, z=z) for x, y, z in points],
            color=fm.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]),
        )

    entities = [
        fm.SceneEntity(
            timestamp=_stamp(),
            frame_id="world",
            id="plan_samples",
            lines=[line(pts, c, 0.01) for pts, c in zip(paths, colours, strict=True)],
            metadata=[fm.KeyValuePair(key="weights", value="[0.5, 0.5]")],
        ),
        fm.SceneEntity(
            timestamp=_stamp(),
            frame_id="world",
            id="plan_mean",
            lines=[line(single, (0.1, 0.8, 0.2, 1.0), 0.04)],
        ),
    ]
    sdk = fm.SceneUpdate(entities=entities).encode()
    stamp = W.timestamp(T_NS)
    mine = W.scene_entity(
        stamp,
        "world",
        "plan_samples",
        W.line_strips(paths, 0.01, colours),
        W.key_value(6, "weights", "[0.5, 0.5]"),
    ) + W.scene_entity(
        stamp, "world", "plan_mean", W.line_strip(single, 0.04, (0.1, 0.8, 0.2, 1.0)), b""
    )
    assert mine == sdk


def test_explicit_zeros_in_packed_points_decode_like_absent_ones():
    """Packed Point3/Color records always carry every component; a decoder reads 0.0 for both."""
    paths = np.array([[[0.0, 1.0, 0.0], [2.0, 0.0, 0.0]]])
    colours = np.array([[1.0, 0.0, 0.0, 1.0]])
    update = _decoder(fm.SceneUpdate).FromString(
        W.scene_entity(W.timestamp(0), "world", "x", W.line_strips(paths, 0.01, colours), b"")
    )
    (line,) = update.entities[0].lines
    np.testing.assert_array_equal([(p.x, p.y, p.z) for p in line.points], paths[0])
    assert (line.color.r, line.color.g, line.color.b, line.color.a) == (1.0, 0.0, 0.0, 1.0)
    assert line.thickness == 0.01 and update.entities[0].id == "x"


def test_heaviest_keeps_the_largest_weights_in_order():
    w = np.array([0.1, 0.4, np.nan, 0.3, 0.2])
    np.testing.assert_array_equal(heaviest(w, 2), [1, 3])
    np.testing.assert_array_equal(heaviest(w, 4), [0, 1, 3, 4])  # nan counts as lightest
    np.testing.assert_array_equal(heaviest(w, 0), np.arange(5))
    np.testing.assert_array_equal(heaviest(w, 9), np.arange(5))


@pytest.mark.parametrize("n_points", [0, 1, 5, 600])  # 600 points: a 3-byte length varint
@pytest.mark.parametrize("thickness", [0.0, 0.03])
def test_line_strips_of_any_length_equal_the_sdk(rng, n_points, thickness):
    """The template rows (lengths and keys written once per shape) hold for every shape; a
    single line's colour leaves out its 0.0 components as the SDK does."""
    path = rng.uniform(0.1, 9.0, (n_points, 3))
    paths = rng.uniform(0.1, 9.0, (3, n_points, 3))
    colours = rng.uniform(0.1, 0.9, (3, 4))

    def line(points, rgba):
        return fm.LinePrimitive(
            type=fm.LinePrimitiveLineType.LineStrip,
            thickness=thickness,
            points=[fm.Point3(x=x, y=y, z=z) for x, y, z in points],
            color=fm.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]),
        )

    def update(lines):
        entity = fm.SceneEntity(timestamp=_stamp(), frame_id="world", id="x", lines=lines)
        return fm.SceneUpdate(entities=[entity]).encode()

    stamp = W.timestamp(T_NS)
    single = W.line_strip(path, thickness, (0.0, 0.5, 0.0, 1.0))
    assert W.scene_entity(stamp, "world", "x", single, b"") == update(
        [line(path, (0.0, 0.5, 0.0, 1.0))]
    )
    many = W.line_strips(paths, thickness, colours)
    assert W.scene_entity(stamp, "world", "x", many, b"") == update(
        [line(p, c) for p, c in zip(paths, colours, strict=True)]
    )
