"""Pure world/log -> scene-primitive conversions (no server)."""

from __future__ import annotations

import numpy as np
import pytest

from cgsim.record import McapRecorder, read_log
from cgsim.record.synthetic import SyntheticFlightConfig, replay_events, synthetic_events
from cgsim.viz import scene as S
from cgsim.viz.primitives import Image, Lines, Mesh, Sphere
from cgsim.world.extrude import extrude_boxes
from cgsim.world.grid import OccupancyMap


def _l_map() -> OccupancyMap:
    occ = np.zeros((10, 12), dtype=bool)
    occ[2:8, 3] = True  # a wall
    occ[7, 3:9] = True  # and its arm: an L of 11 cells
    occ[0, 11] = True  # a corner cell
    return OccupancyMap(occ, 0.5, (-1.0, 2.0), "l_map")


def test_obstacle_mesh_is_the_extruded_boxes():
    m = _l_map()
    boxes = extrude_boxes(m, 2.0)
    prims = {p.name: p for p in S.world_primitives(m, 2.0, (0.0, 3.0), (4.0, 6.0))}
    mesh = prims["/world/obstacles"]
    assert isinstance(mesh, Mesh)
    assert mesh.faces.shape == (12 * len(boxes), 3) and mesh.faces.max() == 8 * len(boxes) - 1
    corners = mesh.vertices.reshape(len(boxes), 8, 3)
    np.testing.assert_allclose(corners.min(axis=1), boxes.center_w - boxes.half_size, atol=1e-6)
    np.testing.assert_allclose(corners.max(axis=1), boxes.center_w + boxes.half_size, atol=1e-6)
    # the boxes' footprint is exactly the occupied area, 2 m tall
    footprint = np.prod(2 * boxes.half_size[:, :2], axis=1).sum()
    assert footprint == pytest.approx(m.occupied.sum() * 0.25)
    assert corners[..., 2].min() == pytest.approx(0.0) and corners[..., 2].max() == pytest.approx(
        2.0
    )
    # every triangle faces outwards: its normal points away from its box centre
    tri = mesh.vertices[mesh.faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = np.repeat(boxes.center_w, 12, axis=0)
    assert np.all(np.sum(normal * (tri.mean(axis=1) - centre), axis=1) > 0)


def test_world_markers_floor_and_map_image():
    m = _l_map()
    prims = {p.name: p for p in S.world_primitives(m, 2.0, (0.0, 3.0), (4.0, 6.0), altitude_m=1.2)}
    assert set(prims) == {
        "/world/floor",
        "/world/map",
        "/world/obstacles",
        "/world/walls",
        "/world/start",
        "/world/goal",
    }
    start = prims["/world/start"]
    assert isinstance(start, Sphere) and np.allclose(start.center, [0.0, 3.0, 1.2])
    img = prims["/world/map"]
    assert isinstance(img, Image) and img.rgba.shape == (10, 12, 3)
    assert (img.width_m, img.height_m) == (6.0, 5.0)
    np.testing.assert_allclose(img.center[:2], [-1.0 + 3.0, 2.0 + 2.5])
    # no flip: row 0 of the picture is the map's southern row (the viewer shows row 0 at -y)
    dark = img.rgba[..., 0] < 128
    np.testing.assert_array_equal(dark, m.occupied)


def test_grid_colours():
    ctx = np.array([[-1, 0, 1]], dtype=np.int8)
    rgba = S.grid_rgba("context", ctx)
    assert rgba[0, 0, 3] == 0  # unknown: transparent
    assert rgba[0, 1, 3] > 0 and rgba[0, 2, 0] > rgba[0, 2, 2]  # free faint, occupied red
    p = S.grid_rgba("predicted", np.array([[0.0, 1.0]], dtype=np.float32))
    assert p[0, 0, 2] == 255 and p[0, 1, 0] == 255 and p[0, 1, 3] > p[0, 0, 3]


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = tmp_path_factory.mktemp("viz") / "flight.mcap"
    cfg = SyntheticFlightConfig(duration_s=2.0, n_samples=8, horizon=6)
    replay_events(McapRecorder(path), synthetic_events(cfg))
    return read_log(path)


def test_plan_samples_coloured_by_weight(log):
    plan = log.plans[5]
    prims = {p.name: p for p in S.plan_primitives(plan)}
    samples = prims["/plan/samples"]
    assert isinstance(samples, Lines) and samples.segments.shape == (8 * 5, 2, 3)
    best, worst = int(np.argmax(plan.weights)), int(np.argmin(plan.weights))
    colours = samples.colors[::5, 0]  # first segment of each sample
    assert tuple(colours[best]) == (255, 50, 0)
    assert colours[worst][2] > colours[worst][0]  # low weight: blue
    np.testing.assert_allclose(prims["/plan/mean"].segments[0, 0], plan.mean_path_w[0])


def test_frames_follow_the_log(log):
    early = {p.name: p for p in S.frame_primitives(log, 0.5)}
    late = {p.name: p for p in S.frame_primitives(log, 1.5)}
    i = log.states.index_at(1.5)
    np.testing.assert_allclose(late["/drone"].position, log.states.pos_w[i])
    np.testing.assert_allclose(late["/drone"].wxyz, log.states.quat_wxyz[i])
    moved = np.linalg.norm(late["/drone"].position - early["/drone"].position)
    assert moved > 0.3  # measured 0.82 m between 0.5 s and 1.5 s
    assert len(late["/flown"].segments) > len(early["/flown"].segments)
    assert "/scan/hits" in late and "/plan/samples" in late and "/grids/context" in late
    key_a, _ = S.LAYERS["plan"](log, 1.01)
    key_b, _ = S.LAYERS["plan"](log, 1.05)
    assert key_a == key_b  # same replan: a viewer need not resend it
