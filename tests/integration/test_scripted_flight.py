"""Scripted headless flights (`cgsim fly WORLD --waypoints ...`): outcomes, summary, sensing."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy import ndimage

from cgsim.paths import shared_maps_dir
from cgsim.run.flight import FlightRequest, fly

# around the north arm of the default world's U, then down to the goal (clearance >= 1 m),
# at flight altitude
AROUND_THE_U = np.array([[4, 16.3], [12, 16.3], [18, 16], [21, 12]])


@pytest.fixture(scope="module")
def around_the_u():
    result, _ = fly(FlightRequest(world="dead_end", waypoints=AROUND_THE_U, log_path=""))
    return result


def test_waypoint_flight_reaches_the_goal_with_clearance(around_the_u):
    r = around_the_u
    assert r.outcome == "goal" and r.planner == "scripted"
    assert r.final_dist_to_goal_m <= 0.2
    # polyline through the waypoints is 23.2 m; the curve rounds its corners: measured 23.6 m
    assert 22.5 <= r.path_length_m <= 24.5
    assert r.min_clearance_m >= 0.25  # measured 0.30 m
    assert r.explored_area_m2 >= 150.0  # measured 216 m^2


def test_context_from_a_real_flight_matches_the_truth(around_the_u):
    """Cells marked occupied are obstacles within one cell; >= 99 % of free marks are free."""
    from cgsim.world.presets import load_world

    truth = load_world("dead_end").map.occupied
    ctx = around_the_u.context
    near_obstacle = ndimage.binary_dilation(truth, structure=np.ones((3, 3), bool))
    occupied_marks = ctx.occupied
    assert occupied_marks.sum() >= 80  # measured 142 cells
    assert near_obstacle[occupied_marks].all()
    free_marks = ctx.free
    assert (~truth[free_marks]).mean() >= 0.99  # measured 1.0


def test_waypoint_into_an_obstacle_ends_in_collision():
    # straight east from the start into the U's bottom wall
    into_the_wall = np.array([[16.0, 12.0]])
    result, _ = fly(FlightRequest(world="dead_end", waypoints=into_the_wall, log_path=""))
    assert result.outcome == "collision"
    assert 10.0 <= result.path_length_m <= 13.5  # the wall is ~12 m east: measured 12.5 m


def test_cli_json_line_for_a_map_file_flight():
    path = shared_maps_dir() / "movingai" / "room-64-64-8.map"
    if not path.exists():
        pytest.skip(f"shared maps absent ({path})")
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "cgsim.cli",
            "fly",
            str(path),
            "--resolution",
            "0.4",
            "--start",
            "1,1",
            "--goal",
            "3,1",
            "--waypoints",
            "3,1",
            "--no-log",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 1
    summary = json.loads(lines[0])
    for key in (
        "outcome",
        "path_length_m",
        "flight_time_s",
        "explored_area_m2",
        "min_clearance_m",
        "wall_time_s",
    ):
        assert key in summary
    assert summary["outcome"] == "goal"
