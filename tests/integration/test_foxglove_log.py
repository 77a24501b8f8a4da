"""A real flight's log stands alone in Foxglove: decoded with the official schemas it carries, it
holds the obstacles, walls and floor as cubes, a drone model locked to the drone's frame, grids
with their colours, and wall-clock log times; the repo's Foxglove layout names its topics."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from foxglove import messages as fm
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

import cgsim
from cgsim.record import format as F
from cgsim.record import grid_style, log_info
from cgsim.world.extrude import extrude_boxes
from cgsim.world.presets import load_world

pytestmark = pytest.mark.slow

LAYOUT = Path(__file__).resolve().parents[2] / "docs" / "foxglove-layout.json"
GOAL = (5.0, 12.0)  # 2 m east of dead_end's start: a 1.5 s oracle flight
FLIGHT = dict(world="dead_end", goal=GOAL, planner="oracle")  # `flight` (conftest): cgsim.fly


@pytest.fixture(scope="module")
def decoded(flight):
    """The log's (summary, messages by topic, run record), decoded with the schemas it carries."""
    factory = DecoderFactory()  # decodes protobuf with the schema each channel carries
    with flight.path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages: dict[str, list] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.message_encoding == "json":
                decoded = json.loads(message.data)
            else:
                decoded = factory.decoder_for(channel.message_encoding, schema)(message.data)
            messages.setdefault(channel.topic, []).append((schema, channel, message, decoded))
        run = F.decode_json_record(
            next(dict(m.metadata) for m in reader.iter_metadata() if m.name == F.META_RUN)
        )
    return summary, messages, run


def _only(messages, topic):
    (entry,) = messages[topic]
    return entry


def test_schemas_are_foxgloves_own(decoded):
    summary, messages, _ = decoded
    for topic in (F.TOPIC_WORLD_SCENE, F.TOPIC_DRONE_MODEL, F.TOPIC_PLAN):
        schema, channel, _, _ = messages[topic][0]
        official = fm.SceneUpdate.get_schema()
        assert (schema.name, schema.encoding, schema.data) == (
            official.name,
            "protobuf",
            official.data,
        ), topic
    grid_schema = messages["/map/context"][0][0]
    assert grid_schema.data == fm.Grid.get_schema().data


def test_obstacles_walls_and_floor_are_cubes_at_the_first_time(decoded):
    _, messages, run = decoded
    world = load_world("dead_end")
    schema, channel, message, update = _only(messages, F.TOPIC_WORLD_SCENE)
    assert channel.metadata == F.LATCHED  # latched: Foxglove keeps it whatever the playhead
    first = min(m.log_time for entries in messages.values() for _, _, m, _ in entries)
    assert message.log_time == first == run[F.RUN_LOG_START_KEY]
    entities = {e.id: e for e in update.entities}
    assert set(entities) == {F.ENTITY_OBSTACLES, F.ENTITY_WALLS, F.ENTITY_FLOOR}
    assert all(
        e.frame_id == F.WORLD_FRAME and e.lifetime.ToNanoseconds() == 0 for e in entities.values()
    )

    cubes = entities[F.ENTITY_OBSTACLES].cubes
    boxes = extrude_boxes(world.map, world.obstacle_height_m)
    assert len(cubes) == len(boxes) == 13  # the simulator's boxes of dead_end
    size = np.array([(c.size.x, c.size.y, c.size.z) for c in cubes])
    centre = np.array([(c.pose.position.x, c.pose.position.y, c.pose.position.z) for c in cubes])
    np.testing.assert_allclose(centre, boxes.center_w, atol=1e-9)
    footprint = float(np.prod(size[:, :2], axis=1).sum())
    assert footprint == pytest.approx(world.map.occupied.sum() * world.map.resolution_m**2)
    np.testing.assert_allclose(size[:, 2], world.obstacle_height_m)

    walls = entities[F.ENTITY_WALLS].cubes
    x0, y0, x1, y1 = world.map.bounds_m
    lo = np.min(
        [(c.pose.position.x - c.size.x / 2, c.pose.position.y - c.size.y / 2) for c in walls],
        axis=0,
    )
    hi = np.max(
        [(c.pose.position.x + c.size.x / 2, c.pose.position.y + c.size.y / 2) for c in walls],
        axis=0,
    )
    assert len(walls) == 4 and lo[0] < x0 and lo[1] < y0 and hi[0] > x1 and hi[1] > y1
    (floor,) = entities[F.ENTITY_FLOOR].cubes
    assert floor.pose.position.z + floor.size.z / 2 == pytest.approx(0.0)
    assert floor.size.x > x1 - x0 and floor.size.y > y1 - y0


def test_drone_model_follows_the_drone_frame(decoded):
    _, messages, run = decoded
    _, channel, message, update = _only(messages, F.TOPIC_DRONE_MODEL)
    assert channel.metadata == F.LATCHED and message.log_time == run[F.RUN_LOG_START_KEY]
    (drone,) = update.entities
    assert drone.id == F.ENTITY_DRONE and drone.frame_id == F.DRONE_FRAME and drone.frame_locked
    assert len(drone.cubes) == 7 and len(drone.arrows) == 1  # frame, 2 arms, 4 rotors; heading
    extent = max(abs(c.pose.position.x) + c.size.x / 2 for c in drone.cubes)
    assert extent > 0.2  # drawn 5x: ~0.27 m from the centre, not the Crazyflie's 5 cm
    # the frame it is locked to moves: /tf carries world -> drone at every logged state
    transforms = [d.transforms[0] for _, _, _, d in messages[F.TOPIC_TF]]
    assert {(t.parent_frame_id, t.child_frame_id) for t in transforms} == {("world", "drone")}
    xs = [t.translation.x for t in transforms]
    assert max(xs) - min(xs) > 1.5  # the 2 m flight east


def test_log_times_are_the_flights_wall_clock(flight, decoded):
    path, result, (before_ns, after_ns) = flight.path, flight.result, flight.wall_ns
    _, messages, run = decoded
    start = run[F.RUN_LOG_START_KEY]
    assert before_ns <= start <= after_ns  # the real start, not 1970
    poses = messages[F.TOPIC_POSE]
    for _, _, message, pose in poses[:: max(1, len(poses) // 20)]:
        stamp = pose.timestamp.seconds * 1_000_000_000 + pose.timestamp.nanos
        assert stamp == message.log_time  # header stamps are the same clock
    last = max(m.log_time for _, _, m, _ in poses)
    assert (last - start) / 1e9 == pytest.approx(result.flight_time_s, abs=0.03)
    # the reader and `cgsim log info` give simulation time from 0
    log = cgsim.read_log(path)
    assert log.states.t_s[0] == 0.0 and log.states.t_s[-1] == pytest.approx(
        result.flight_time_s, abs=0.03
    )
    info = log_info(path)
    assert info["start_time_s"] == 0.0 and info["log_start_unix_ns"] == start
    assert info["end_time_s"] == pytest.approx(info["duration_s"])


def test_grids_carry_their_colours(decoded):
    _, messages, _ = decoded
    _, _, _, grid = messages["/map/context"][-1]
    names = [f.name for f in grid.fields]
    assert names == [F.GRID_FIELD_INT8, *F.GRID_COLOUR_FIELDS]
    cells = np.frombuffer(grid.data, dtype=[("value", "i1"), ("rgba", "u1", (4,))])
    assert grid.cell_stride == 5 and grid.row_stride == 5 * grid.column_count
    for value, rgba in (
        (-1, grid_style.TRANSPARENT),
        (0, grid_style.FREE_RGBA),
        (1, grid_style.OCCUPIED_RGBA),
    ):
        picked = cells["rgba"][cells["value"] == value]
        assert len(picked) > 0 and (picked == rgba).all(), value
    assert grid.pose.position.z == grid_style.layer_height_m("context")  # above the floor


def test_layout_names_topics_the_log_has(decoded):
    summary, _, _ = decoded
    layout = json.loads(LAYOUT.read_text())
    panels = layout["configById"]
    three_d = [v for k, v in panels.items() if k.startswith("3D!")]
    plots = [v for k, v in panels.items() if k.startswith("Plot!")]
    assert len(three_d) == 1 and len(plots) >= 3
    topics = {c.topic for c in summary.channels.values()}
    shown = {t for t, cfg in three_d[0]["topics"].items() if cfg.get("visible")}
    assert {F.TOPIC_WORLD_SCENE, F.TOPIC_DRONE_MODEL, "/plan", "/scan"} <= shown
    assert shown - {"/map/predicted"} <= topics  # predicted: cg flights only
    for plot in plots:
        for path in plot["paths"]:
            assert path["value"].split(".")[0] in topics, path["value"]
