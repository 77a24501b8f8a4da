"""The Python API without flying: a cheap `import cgsim`, world choices, argument errors."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import cgsim
from cgsim.errors import CgsimError, ConfigError, WorldError
from cgsim.world.formats import save_map
from cgsim.world.grid import OccupancyMap

HEAVY = ("mujoco", "torch", "ompl", "fcl", "foxglove", "viser", "matplotlib")


def test_import_is_cheap_and_lazy():
    script = (
        "import sys, cgsim\n"
        f"heavy = {HEAVY!r}\n"
        "before = [m for m in heavy if m in sys.modules]\n"
        "f = cgsim.fly  # resolves the API, still imports nothing heavy\n"
        "after = [m for m in heavy if m in sys.modules]\n"
        "print(before, after, f.__module__)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=True
    ).stdout.strip()
    assert out == "[] [] cgsim.api"
    assert {"fly", "load_world", "read_log", "sweep", "FlightResult"} <= set(dir(cgsim))
    with pytest.raises(AttributeError, match="no_such_thing"):
        cgsim.no_such_thing  # noqa: B018


def _map_files(tmp_path) -> dict[str, object]:
    occ = np.zeros((40, 50), dtype=bool)
    occ[10:30, 25] = True  # a wall in the middle
    m = OccupancyMap(occ, 0.25, (-2.0, -1.0), "wall")
    save_map(m, tmp_path / "wall.yaml")  # writes wall.pgm beside it, resolution 0.25
    save_map(m, tmp_path / "wall.npy")
    return {"yaml": tmp_path / "wall.yaml", "npy": tmp_path / "wall.npy", "map": m}


def test_load_world_from_a_preset_and_replaced_endpoints():
    world = cgsim.load_world("dead_end")
    assert world.name == "dead_end" and world.map.resolution_m == 0.2
    moved = cgsim.load_world("dead_end", start=(4, 12), goal=np.array([5.0, 12.0]))
    assert moved.start_xy == (4.0, 12.0) and moved.goal_xy == (5.0, 12.0)
    assert cgsim.load_world(moved) is moved  # a World is taken as it is
    with pytest.raises(WorldError, match="outside the map"):
        cgsim.load_world("dead_end", goal=(-3.0, 1.5))
    with pytest.raises(ConfigError, match="resolution applies to a map file only"):
        cgsim.load_world("dead_end", resolution=0.1)


def test_load_world_from_map_files(tmp_path):
    files = _map_files(tmp_path)
    # a ROS YAML's own resolution and origin are used when none is given
    world = cgsim.load_world(files["yaml"], start=(-1.0, 1.0), goal=(8.0, 1.0))
    assert world.map.resolution_m == 0.25 and world.map.origin_xy == (-2.0, -1.0)
    assert world.name == "wall" and world.family == "file"
    np.testing.assert_array_equal(world.map.occupied, files["map"].occupied)
    relabelled = cgsim.load_world(files["yaml"], resolution=0.5, start=(1, 1), goal=(20, 1))
    assert relabelled.map.resolution_m == 0.5  # --resolution relabels the cell size
    # a format without a scale needs one, and every map file needs start and goal
    with pytest.raises(ConfigError, match="--resolution"):
        cgsim.load_world(files["npy"], start=(1, 1), goal=(8, 1))
    with pytest.raises(ConfigError, match="--start, --goal"):
        cgsim.load_world(files["npy"], resolution=0.25)
    npy = cgsim.load_world(files["npy"], resolution=0.25, start=(1, 1), goal=(11, 1))
    assert npy.map.shape == (40, 50) and npy.map.resolution_m == 0.25


@pytest.mark.parametrize("bad", ["3,1", (1.0,), (1.0, 2.0, 3.0), (np.nan, 1.0), 12.0])
def test_bad_endpoints_are_errors(bad):
    with pytest.raises(ConfigError, match="start="):
        cgsim.load_world("dead_end", start=bad)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"planner": "cn", "waypoints": [(5.0, 12.0)]}, "contradict"),
        ({"seed": True}, "seed="),
        ({"seed": 1.5}, "seed="),
        ({"log": 3}, "log="),
        ({"waypoints": [(1.0, 2.0), (3.0,)]}, "waypoints"),
        ({"sensor": "lidar"}, "sensor"),
        ({"planner": "no_such_planner"}, "no_such_planner"),
        ({"resolution": 0.1}, "resolution"),
    ],
)
def test_fly_argument_errors_come_before_any_flight(kwargs, match, tmp_path):
    kwargs = {"log": tmp_path / "never.mcap", **kwargs}
    with pytest.raises(CgsimError, match=match):
        cgsim.fly("dead_end", **kwargs)
    assert not list(tmp_path.iterdir())  # nothing was flown or written


def test_sweep_argument_errors(tmp_path):
    with pytest.raises(ConfigError, match="seeds="):
        cgsim.sweep("smoke", seeds=0, out=tmp_path / "r.jsonl")
    with pytest.raises(ConfigError, match="planners="):
        cgsim.sweep("smoke", planners="cn", out=tmp_path / "r.jsonl")
    with pytest.raises(ConfigError, match="no_such_study"):
        cgsim.sweep("no_such_study", out=tmp_path / "r.jsonl")
    assert not (tmp_path / "r.jsonl").exists()
