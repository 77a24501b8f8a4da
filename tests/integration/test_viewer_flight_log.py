"""A real closed-loop flight (MuJoCo) recorded to MCAP and shown live at the same time."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cgsim.control.reference import ScriptedGuidance, WaypointTrajectory
from cgsim.record import McapRecorder, read_log
from cgsim.run.episode import EpisodeConfig, run_episode
from cgsim.run.recorder import TeeRecorder
from cgsim.viz.live import LiveViewer
from cgsim.viz.server import ViewerConfig

pytestmark = pytest.mark.slow


def test_real_flight_round_trip(tmp_path):
    from cgsim.world.presets import load_world

    world = load_world("dead_end")
    sx, sy = world.start_xy
    world = dataclasses.replace(world, goal_xy=(sx + 2.0, sy), time_limit_s=10.0)
    waypoints = np.array([world.start_w, world.goal_w])
    guidance = ScriptedGuidance(WaypointTrajectory(waypoints, max_speed_m_s=1.0))
    path = tmp_path / "flight.mcap"
    live = LiveViewer(ViewerConfig(port=0))
    try:
        cfg = EpisodeConfig(seed=4)
        recorder = TeeRecorder(McapRecorder(path), live)
        result = run_episode(world, guidance, cfg, recorder, "scripted", {"note": "test"})
        for name in ("/world/obstacles", "/drone", "/scan/hits", "/grids/context"):
            assert live.scene.server.scene.get_handle_by_name(name) is not None, name
    finally:
        live.stop()
    log = read_log(path)
    assert log.summary["outcome"] == result.outcome.value == "goal"
    assert log.meta["world"] == "dead_end" and log.meta["seed"] == 4 and log.meta["note"] == "test"
    assert log.meta["episode"]["physics_rate_hz"] == cfg.physics_rate_hz
    np.testing.assert_array_equal(log.world_map.occupied, world.map.occupied)
    # states at the loop's state-log rate
    rate_hz = 1.0 / np.median(np.diff(log.states.t_s))
    assert rate_hz == pytest.approx(cfg.state_log_rate_hz, rel=0.01)
    assert live.counts["log_state"] == len(log.states)
    # the loop's own flown path is sampled one physics step (2 ms) after each logged state
    flown = result.flown_path_w
    assert len(flown) == len(log.states) + 1
    assert np.abs(log.states.pos_w - flown[1:]).max() < 0.005  # measured 0.0020 m at 1 m/s
    quat_norm = np.linalg.norm(log.states.quat_wxyz, axis=1)
    np.testing.assert_allclose(quat_norm, 1.0, atol=1e-9)
    assert np.all(log.states.motor_thrust_n > 0)  # hovering Crazyflie: ~0.066 N a motor
    assert len(log.scans) >= 10 and sum(int(s.hit.sum()) for s in log.scans) > 0
    assert np.linalg.norm(log.states.pos_w[-1, :2] - world.goal_xy) < 0.25  # goal tolerance 0.2 m
