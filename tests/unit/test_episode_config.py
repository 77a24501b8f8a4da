"""Bad episode options are clear errors at construction, naming the field and the value."""

from __future__ import annotations

import pytest

from cgsim.commands.fly import parse_waypoints, parse_xy
from cgsim.errors import ConfigError
from cgsim.run.episode import EpisodeConfig


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"sensor": "lidar9000"}, "field 'sensor' = 'lidar9000': must be one of"),
        ({"initial_context_fraction": 1.5}, "'initial_context_fraction' = 1.5: must be <= 1"),
        ({"physics_rate_hz": 0.0}, "episode: field 'physics_rate_hz' = 0.0: must be > 0"),
        ({"goal_tolerance_m": -0.1}, "'goal_tolerance_m' = -0.1: must be > 0"),
        ({"state_log_rate_hz": float("nan")}, "'state_log_rate_hz' = nan: must be a finite"),
    ],
)
def test_bad_episode_options_raise(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        EpisodeConfig(**kwargs)


def test_waypoints_and_points_parse_or_name_the_bad_part():
    assert parse_waypoints("1,2;3,4,1.5", altitude_m=1.0).tolist() == [[1, 2, 1.0], [3, 4, 1.5]]
    with pytest.raises(ConfigError, match="waypoint 2 'x,1'"):
        parse_waypoints("1,2;x,1", altitude_m=1.0)
    with pytest.raises(ConfigError, match="needs 2 or 3 numbers"):
        parse_waypoints("1,2,3,4", altitude_m=1.0)
    assert parse_xy("2.5,-1", "start") == (2.5, -1.0)
    with pytest.raises(ConfigError, match="--goal must be 'x,y'"):
        parse_xy("2.5", "goal")
