"""The MuJoCo range sensor on extruded worlds: ranges, self-exclusion, yaw, noise, and the context
map it builds along a path (checked against the true map)."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace

import mujoco
import numpy as np
import pytest
from scipy.ndimage import binary_dilation, distance_transform_edt

from cgsim.errors import ConfigError
from cgsim.mapping.context import ContextMap
from cgsim.mapping.raycast import raycast_grid
from cgsim.sim import constants as C
from cgsim.sim.range_sensor import (
    MULTIRANGER,
    PLANAR_360,
    PLANAR_360_8M,
    SENSOR_PRESETS,
    RangeSensor,
)
from cgsim.sim.scene import build_model
from cgsim.world.generators import generate
from cgsim.world.grid import OccupancyMap
from cgsim.world.spec import World

RES = 0.2


def _set_pose(model, data, pos_w, yaw_rad=0.0, roll_rad=0.0, pitch_rad=0.0) -> None:
    """Place the drone's free joint (quaternion wxyz, ZYX Euler) and update kinematics."""
    qadr = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, C.DRONE_FREEJOINT)]
    quat = np.zeros(4)
    mujoco.mju_euler2Quat(quat, np.array([roll_rad, pitch_rad, yaw_rad]), "XYZ")
    data.qpos[qadr : qadr + 3] = pos_w
    data.qpos[qadr + 3 : qadr + 7] = quat
    mujoco.mj_forward(model, data)


def _walls_world() -> World:
    """12 m square: a wall 1 m east, 2 m north and 3 m west of (6, 6); south is open for 6 m."""
    occ = np.zeros((60, 60), bool)
    occ[:, 35] = True  # x in [7.0, 7.2)
    occ[40, :] = True  # y in [8.0, 8.2)
    occ[:, 14] = True  # x in [2.8, 3.0)
    return World("walls", OccupancyMap(occ, RES, name="walls"), (6.0, 6.0), (5.0, 5.0))


@pytest.fixture(scope="module")
def walls():
    world = _walls_world()
    model = build_model(world)
    return world, model, mujoco.MjData(model)


def test_planar_range_to_a_wall_at_known_distance(walls):
    world, model, data = walls
    sensor = RangeSensor(model, PLANAR_360)
    assert sensor.z_band_m == pytest.approx((0.0, world.obstacle_height_m))
    _set_pose(model, data, [6.0, 6.0, 1.0])
    dirs = PLANAR_360.beam_dirs_b()
    east = int(np.argmin(np.linalg.norm(dirs - [1, 0, 0], axis=1)))
    west = int(np.argmin(np.linalg.norm(dirs - [-1, 0, 0], axis=1)))
    exact = sensor.scan(data, None)
    assert exact.hit[east] and exact.ranges_m[east] == pytest.approx(1.0, abs=1e-6)
    assert exact.ranges_m[west] == pytest.approx(3.0, abs=1e-6)
    noisy = sensor.scan(data, np.random.default_rng(1))
    assert abs(noisy.ranges_m[east] - 1.0) < 4 * PLANAR_360.noise_std_m
    # a plane at distance d along x seen at beam angle a: d / cos(a), for beams within 40 deg
    ang = np.arctan2(dirs[:, 1], dirs[:, 0])
    fan = np.abs(ang) < math.radians(40)
    assert np.allclose(exact.ranges_m[fan], 1.0 / np.cos(ang[fan]), atol=1e-6)


def test_multiranger_directions_rotate_with_yaw(walls):
    _, model, data = walls
    sensor = RangeSensor(model, MULTIRANGER)
    # beams: front, back, left, right, up; 4.0 = no hit within range
    _set_pose(model, data, [6.0, 6.0, 1.0], yaw_rad=0.0)
    s0 = sensor.scan(data, None)
    assert np.allclose(s0.ranges_m, [1.0, 3.0, 2.0, 4.0, 4.0], atol=1e-6)
    assert s0.hit.tolist() == [True, True, True, False, False]
    _set_pose(model, data, [6.0, 6.0, 1.0], yaw_rad=math.pi / 2)  # nose north
    s1 = sensor.scan(data, None)
    assert np.allclose(s1.ranges_m, [2.0, 4.0, 3.0, 1.0, 4.0], atol=1e-6)
    assert np.allclose(s1.dirs_w[0], [0, 1, 0], atol=1e-9)
    assert len(s1.to_beams2d().end_xy) == 4  # the up beam is not projected


def test_noise_is_seeded_and_has_the_configured_spread(walls):
    _, model, data = walls
    sensor = RangeSensor(model, PLANAR_360)
    _set_pose(model, data, [6.0, 6.0, 1.0], yaw_rad=0.3)
    a = sensor.scan(data, np.random.default_rng(7)).ranges_m
    b = sensor.scan(data, np.random.default_rng(7)).ranges_m
    c = sensor.scan(data, np.random.default_rng(8)).ranges_m
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    exact = sensor.scan(data, None)
    rng = np.random.default_rng(0)
    err = np.concatenate(
        [sensor.scan(data, rng).ranges_m[exact.hit] - exact.ranges_m[exact.hit] for _ in range(10)]
    )
    assert abs(err.std() / PLANAR_360.noise_std_m - 1.0) < 0.1  # measured ratio ~1.0 (n ~ 2500)
    assert abs(err.mean()) < 0.1 * PLANAR_360.noise_std_m


_SELF_XML = """
<mujoco>
  <worldbody>
    <body name="{name}" pos="0 0 1"><freejoint/>
      <geom type="box" size="0.1 0.1 0.02" group="1" mass="0.03"/>
      {child}
    </body>
    <body name="other" pos="1 0 1"><freejoint/>
      <geom type="box" size="0.1 0.1 0.1" group="1" mass="0.03"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_beams_exclude_the_drone_itself_even_in_the_obstacle_group():
    model = mujoco.MjModel.from_xml_string(_SELF_XML.format(name=C.DRONE_BODY, child=""))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    scan = RangeSensor(model, PLANAR_360).scan(data, None)
    # only the other body, 0.9 m east, is seen (1 deg beams: about 2 * atan(0.1 / 0.9) wide)
    assert 10 <= scan.hit.sum() <= 14  # measured 13
    seen = np.flatnonzero(scan.hit)
    assert np.all(np.abs(scan.dirs_w[seen, 1]) < 0.12)
    assert scan.ranges_m[seen].min() == pytest.approx(0.9, abs=1e-6)


def test_a_child_body_in_the_obstacle_group_is_refused():
    child = '<body name="prop" pos="0.05 0 0"><geom type="sphere" size="0.01" group="1"/></body>'
    model = mujoco.MjModel.from_xml_string(_SELF_XML.format(name=C.DRONE_BODY, child=child))
    with pytest.raises(ConfigError, match="obstacle geom group"):
        RangeSensor(model, PLANAR_360)
    with pytest.raises(ConfigError, match="no body 'nope'"):
        RangeSensor(model, PLANAR_360, body_name="nope")


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("n_beams", 0),
        ("fov_rad", 7.0),
        ("max_range_m", -1.0),
        ("noise_std_m", -0.1),
        ("rate_hz", 0.0),
        ("mount", "sideways"),
    ],
)
def test_bad_config_values_raise_config_error(field, value):
    with pytest.raises(ConfigError, match=field):
        replace(PLANAR_360, **{field: value})
    with pytest.raises(ConfigError, match="directions_b"):
        replace(MULTIRANGER, n_beams=4)


# --- a path through a generated street world ----------------------------------------------------


def _grid_path(free: np.ndarray, start: tuple[int, int]) -> list[tuple[int, int]]:
    """BFS over 8-connected free cells from ``start`` (iy, ix) to the farthest reachable cell."""
    h, w = free.shape
    parent = {start: start}
    q = deque([start])
    last = start
    while q:
        last = c = q.popleft()
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                n = (c[0] + dy, c[1] + dx)
                if 0 <= n[0] < h and 0 <= n[1] < w and free[n] and n not in parent:
                    parent[n] = c
                    q.append(n)
    path = [last]
    while path[-1] != start:
        path.append(parent[path[-1]])
    return path[::-1]


@pytest.fixture(scope="module")
def street():
    m = generate("street_blocks", 3)
    clear = distance_transform_edt(~m.occupied) * m.resolution_m > 0.5
    start = tuple(int(v) for v in np.argwhere(clear)[0])
    path = _grid_path(clear, start)
    path_xy = m.cell_to_world(np.array(path)[:, ::-1])
    world = World("street", m, tuple(path_xy[0]), tuple(path_xy[-1]))
    model = build_model(world)
    return world, model, mujoco.MjData(model), path_xy


def test_context_along_a_path_matches_the_true_map(street):
    world, model, data, path_xy = street
    truth = world.map.occupied
    sensor = RangeSensor(model, PLANAR_360)
    ctx = ContextMap.like(world.map)
    rng = np.random.default_rng(3)
    poses = path_xy[::3]  # ~0.6-0.85 m apart
    for i, xy in enumerate(poses):
        # a flying body tilts: +-8 deg roll/pitch, yaw along the path
        _set_pose(
            model,
            data,
            [*xy, world.altitude_m],
            yaw_rad=0.1 * i,
            roll_rad=math.radians(8) * math.sin(0.7 * i),
            pitch_rad=math.radians(8) * math.cos(0.5 * i),
        )
        ctx.integrate(sensor.scan(data, rng).to_beams2d())
    assert len(poses) > 40  # measured 69 poses over a 47 m path
    assert ctx.explored_area_m2 > 150.0  # measured 225 m^2 of the 784 m^2 map
    occ = ctx.occupied
    assert occ.sum() > 250  # measured 347
    near_truth = binary_dilation(truth, structure=np.ones((3, 3), bool))
    assert np.all(near_truth[occ])  # every occupied mark within one cell of a true obstacle
    assert truth[occ].mean() > 0.95  # measured 0.986 exactly on an obstacle cell (1.0 noise-free)
    free = ctx.free
    assert free.sum() > 4000  # measured 5286
    assert (~truth[free]).mean() >= 0.99  # measured 1.0 (no free mark on an obstacle)


def test_grid_raycast_agrees_with_the_mujoco_sensor(street):
    world, model, data, path_xy = street
    sensor = RangeSensor(model, PLANAR_360)
    diffs, hit_agree = [], []
    for i, xy in enumerate(path_xy[::10]):
        yaw = 0.37 * i
        _set_pose(model, data, [*xy, world.altitude_m], yaw_rad=yaw)
        scan = sensor.scan(data, None)
        angles = np.arctan2(scan.dirs_w[:, 1], scan.dirs_w[:, 0])
        ranges, hit = raycast_grid(world.map, scan.origin_w[:2], angles, PLANAR_360.max_range_m)
        diffs.append(np.abs(ranges - scan.ranges_m))
        hit_agree.append(hit == scan.hit)
    d = np.concatenate(diffs)
    assert len(d) >= 360 * 20
    assert (d <= RES).mean() >= 0.99  # measured 1.0
    assert np.median(d) < 1e-6  # measured 4e-16 (max 4e-14): the same faces, float error only
    assert np.concatenate(hit_agree).mean() >= 0.99  # measured 1.0


def test_the_long_range_lidar_sees_the_wall_the_standard_one_cannot(walls):
    _, model, data = walls
    _set_pose(model, data, [6.0, 6.0, 1.0])
    dirs = PLANAR_360.beam_dirs_b()
    south = int(np.argmin(np.linalg.norm(dirs - [0, -1, 0], axis=1)))
    standard = RangeSensor(model, PLANAR_360).scan(data, None)
    long_range = RangeSensor(model, PLANAR_360_8M).scan(data, None)
    assert not standard.hit[south] and standard.ranges_m[south] == PLANAR_360.max_range_m
    assert long_range.hit[south]  # the map's south boundary, 6 m away
    assert long_range.ranges_m[south] == pytest.approx(6.0, abs=0.05)
    east = int(np.argmin(np.linalg.norm(dirs - [1, 0, 0], axis=1)))
    assert long_range.ranges_m[east] == pytest.approx(standard.ranges_m[east], abs=1e-9)
    assert SENSOR_PRESETS["planar_360_8m"] == replace(
        PLANAR_360, name="planar_360_8m", max_range_m=8.0
    )
